// Predictive controllers: the box QP against KKT and the unconstrained closed form, the condensed
// MPC against a Riccati recursion, the UKF against a Kalman filter, Sage-Husa convergence, the
// unicycle NMPC Jacobians against finite differences, parameter descriptions, numerical
// failure handling and the no-allocation contract of compute().
#include "controllers/predictive.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>

#include "controllers/box_qp.hpp"
#include "controllers/controller.hpp"
#include "controllers/ukf.hpp"
#include "plant/model.hpp"

// The counting operator new of this executable is defined by runtime_test.cpp
// (tests/support/counting_new.hpp).
#include "../support/allocation_counter.hpp"

namespace {

using namespace controllers;

constexpr double kClosedFormTol = 1e-10;  // relative, QP vs -H^-1 f and MPC vs Riccati
constexpr double kKktTol = 1e-9;          // relative stationarity / multiplier sign
constexpr double kKalmanTol = 1e-10;      // relative, UKF vs KF on a linear model
constexpr double kJacobianTol = 1e-6;     // relative, analytic vs central differences
constexpr double kSageHusaRelTol = 0.15;  // adapted variance within 15 % of the truth

MatQp random_spd(int n, std::mt19937& rng, double cond = 100.0) {
  std::normal_distribution<double> g;
  MatQp A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = g(rng);
  MatQp H = A * A.transpose() / n;
  H += (H.diagonal().mean() / cond) * MatQp::Identity(n, n);
  return H;
}

TEST(BoxQpTest, WideBoundsGiveTheUnconstrainedMinimiser) {
  std::mt19937 rng(1);
  std::normal_distribution<double> g;
  for (int n : {1, 2, 7, 20, kMaxQpVars}) {
    const MatQp H = random_spd(n, rng);
    VecQp f(n), lb(n), ub(n), x = VecQp::Zero(n);
    for (int i = 0; i < n; ++i) f(i) = g(rng), lb(i) = -1e6, ub(i) = 1e6;
    WorkingSet set{};
    BoxQpWorkspace ws;
    const BoxQpResult r = solve_box_qp(H, f, lb, ub, 100, x, set, ws);
    ASSERT_EQ(r.status, BoxQpStatus::kSolved) << n;
    const Eigen::VectorXd exact = -Eigen::MatrixXd(H).llt().solve(Eigen::VectorXd(f));
    EXPECT_LT((Eigen::VectorXd(x) - exact).norm(), kClosedFormTol * (1 + exact.norm())) << n;
    EXPECT_EQ(r.factorisations, 1) << n;
  }
}

TEST(BoxQpTest, ActiveBoundsSatisfyKkt) {
  std::mt19937 rng(2);
  std::normal_distribution<double> g;
  int active_total = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + trial % 30;
    const MatQp H = random_spd(n, rng, 1e3);
    VecQp f(n), lb(n), ub(n), x = VecQp::Zero(n);
    for (int i = 0; i < n; ++i) {
      f(i) = 3.0 * g(rng);
      lb(i) = -std::abs(g(rng));
      ub(i) = std::abs(g(rng));
      if (trial % 7 == 0 && i == 0) lb(i) = ub(i);  // a fixed variable
    }
    WorkingSet set{};
    BoxQpWorkspace ws;
    const BoxQpResult r = solve_box_qp(H, f, lb, ub, 200, x, set, ws);
    ASSERT_EQ(r.status, BoxQpStatus::kSolved) << trial;
    const VecQp grad = H * x + f;
    const double scale = 1.0 + f.cwiseAbs().maxCoeff() + H.cwiseAbs().maxCoeff();
    for (int i = 0; i < n; ++i) {
      ASSERT_GE(x(i), lb(i)) << trial;
      ASSERT_LE(x(i), ub(i)) << trial;
      const bool at_lb = x(i) == lb(i), at_ub = x(i) == ub(i);
      if (lb(i) == ub(i)) continue;  // fixed: any multiplier sign
      if (at_lb) {
        EXPECT_GE(grad(i), -kKktTol * scale) << trial;  // lambda = g >= 0
        ++active_total;
      } else if (at_ub) {
        EXPECT_LE(grad(i), kKktTol * scale) << trial;  // lambda = -g >= 0
        ++active_total;
      } else {
        EXPECT_LT(std::abs(grad(i)), kKktTol * scale) << trial;  // stationarity
      }
    }
    // Warm start from the solution: no new factorisation beyond the check.
    VecQp x2 = x;
    WorkingSet set2 = set;
    const BoxQpResult r2 = solve_box_qp(H, f, lb, ub, 200, x2, set2, ws);
    EXPECT_EQ(r2.status, BoxQpStatus::kSolved);
    EXPECT_LE(r2.factorisations, 1);
    EXPECT_LT((x2 - x).cwiseAbs().maxCoeff(), 1e-12 * (1 + x.cwiseAbs().maxCoeff()));
  }
  EXPECT_GT(active_total, 100);  // the trials really exercise the bounds
}

TEST(BoxQpTest, BadInputIsAStatusNotACrash) {
  MatQp H = MatQp::Identity(2, 2);
  VecQp f(2), lb(2), ub(2), x = VecQp::Zero(2);
  f << 1, 1;
  lb << -1, 1;
  ub << 1, 0;  // lb > ub
  WorkingSet set{};
  BoxQpWorkspace ws;
  EXPECT_EQ(solve_box_qp(H, f, lb, ub, 10, x, set, ws).status, BoxQpStatus::kInvalidInput);
  ub << 1, 2;
  f(0) = std::nan("");
  EXPECT_EQ(solve_box_qp(H, f, lb, ub, 10, x, set, ws).status, BoxQpStatus::kInvalidInput);
  f << 1, 1;
  H(1, 1) = -1.0;  // indefinite
  const BoxQpResult r = solve_box_qp(H, f, lb, ub, 10, x, set, ws);
  EXPECT_EQ(r.status, BoxQpStatus::kNotPositiveDefinite);
  EXPECT_FALSE(r.ok());
}

// Finite-horizon LQ by the backward Riccati recursion (independent of the condensed QP):
// P_N = Q; K_k = (R + B'P_{k+1}B)^-1 B'P_{k+1}A; P_k = Q + A'P_{k+1}(A - B K_k); u_0 = -K_0 x0.
Eigen::VectorXd riccati_first_input(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                    const Eigen::VectorXd& q, const Eigen::VectorXd& r, int N,
                                    const Eigen::VectorXd& x0) {
  Eigen::MatrixXd P = q.asDiagonal();
  Eigen::MatrixXd K;
  for (int k = N - 1; k >= 0; --k) {
    const Eigen::MatrixXd S = Eigen::MatrixXd(r.asDiagonal()) + B.transpose() * P * B;
    K = S.ldlt().solve(B.transpose() * P * A);
    P = Eigen::MatrixXd(q.asDiagonal()) + A.transpose() * P * (A - B * K);
  }
  return -K * x0;
}

TEST(LinearMpcTest, UnconstrainedFirstInputEqualsRiccati) {
  // Base posture-error model at v_r = 0.5, w_r = 0.4 and the joint double integrator.
  const double h = 0.04;
  Eigen::MatrixXd Ac = Eigen::MatrixXd::Zero(3, 3), Bc = Eigen::MatrixXd::Zero(3, 2);
  Ac(0, 1) = 0.4, Ac(1, 0) = -0.4, Ac(1, 2) = 0.5;
  Bc(0, 0) = -1, Bc(2, 1) = -1;
  const Eigen::MatrixXd A = Eigen::MatrixXd::Identity(3, 3) + h * Ac + 0.5 * h * h * Ac * Ac;
  const Eigen::MatrixXd B = h * Bc + 0.5 * h * h * Ac * Bc;
  const Eigen::Vector3d q(1.0, 2.0, 0.1);
  const Eigen::Vector2d r(0.02, 0.01);
  for (int N : {1, 5, 10, kMaxMpcHorizon}) {
    LinearMpc mpc;
    mpc.build(A, B, q, r, N);
    const Eigen::Vector3d x0(0.05, -0.02, 0.03);
    MpcWarmStart warm;
    BoxQpWorkspace ws;
    const VecMpcU big = VecMpcU::Constant(2, 1e9);
    ASSERT_EQ(mpc.solve(x0, -big, big, 100, warm, ws).status, BoxQpStatus::kSolved);
    const Eigen::VectorXd u0 = riccati_first_input(A, B, q, r, N, x0);
    EXPECT_LT((warm.inputs.head(2) - u0).norm(), kClosedFormTol * (1 + u0.norm())) << N;
  }
  LinearMpc joint;
  build_joint_mpc(1e-3, 1e-5, 10, h, joint);
  Eigen::MatrixXd Aj(2, 2), Bj(2, 1);
  Aj << 1, h, 0, 1;
  Bj << -0.5 * h * h, -h;
  const Eigen::Vector2d x0(0.01, -0.1);
  MpcWarmStart warm;
  BoxQpWorkspace ws;
  const VecMpcU big = VecMpcU::Constant(1, 1e9);
  ASSERT_TRUE(joint.solve(x0, -big, big, 100, warm, ws).ok());
  const Eigen::VectorXd u0 = riccati_first_input(Aj, Bj, Eigen::Vector2d(1, 1e-3),
                                                 Eigen::VectorXd::Constant(1, 1e-5), 10, x0);
  EXPECT_LT(std::abs(warm.inputs(0) - u0(0)), kClosedFormTol * (1 + std::abs(u0(0))));
  // With a bound that binds, the first input sits on it (the error calls for a large push).
  const VecMpcU small = VecMpcU::Constant(1, 0.1 * std::abs(u0(0)));
  MpcWarmStart w2;
  ASSERT_TRUE(joint.solve(x0, -small, small, 100, w2, ws).ok());
  EXPECT_DOUBLE_EQ(std::abs(w2.inputs(0)), small(0));
}

// ---------------------------------------------------------------------------- UKF ----------

// Linear Kalman filter with the same (optional) Sage-Husa diagonal R adaptation.
struct Kalman {
  Eigen::Matrix3d A, P, Q;
  Eigen::Matrix<double, 2, 3> C;
  Eigen::Vector3d x;
  Eigen::Matrix2d R;
  Eigen::Vector2d floor;
  bool adaptive;
  double b, bk = 1.0;
  void step(const Eigen::Vector3d& Bu, const Eigen::Vector2d& z) {
    x = A * x + Bu;
    P = A * P * A.transpose() + Q;
    const Eigen::Vector2d eps = z - C * x;
    const Eigen::Matrix2d CPC = C * P * C.transpose();
    if (adaptive) {
      bk *= b;
      const double d = (1 - b) / (1 - bk);
      for (int j = 0; j < 2; ++j) {
        R(j, j) = std::max((1 - d) * R(j, j) + d * (eps(j) * eps(j) - CPC(j, j)), floor(j));
      }
    }
    const Eigen::Matrix2d S = CPC + R;
    const Eigen::Matrix<double, 3, 2> K = P * C.transpose() * S.inverse();
    x += K * eps;
    P = P - K * S * K.transpose();
  }
};

TEST(UkfTest, EqualsKalmanFilterOnALinearSystem) {
  for (bool adaptive : {false, true}) {
    std::mt19937 rng(3);
    std::normal_distribution<double> g;
    const double T = 1e-2;
    Kalman kf;
    kf.A << 1, T, 0.5 * T * T, 0, 1, T, 0.1, -0.2, 0.95;  // coupled, not triangular
    kf.C << 1, 0, 0, 0.3, 1, 0;
    kf.Q = Eigen::Vector3d(1e-6, 1e-4, 1e-2).asDiagonal();
    kf.P = Eigen::Vector3d(0.1, 0.2, 1.0).asDiagonal();
    kf.x = Eigen::Vector3d(0.1, -0.2, 0.0);
    kf.R = Eigen::Vector2d(1e-4, 1e-2).asDiagonal();
    kf.floor = Eigen::Vector2d(1e-8, 1e-6);
    kf.adaptive = adaptive;
    kf.b = 0.97;
    AdaptiveUkf<3, 2> ukf;
    UkfOptions opt;
    opt.adaptive = adaptive;
    opt.forgetting = kf.b;
    opt.alpha = 0.7;  // any valid scaling gives the KF on a linear model
    opt.kappa = 1.0;
    ukf.init(kf.x, kf.P, kf.Q, kf.R, kf.floor, opt);
    Eigen::Vector3d truth(0.0, 0.0, 0.3);
    for (int k = 0; k < 300; ++k) {
      const Eigen::Vector3d Bu(0.0, T * std::sin(0.1 * k), 0.0);
      truth = kf.A * truth + Bu;
      const Eigen::Vector2d z = kf.C * truth + Eigen::Vector2d(0.01 * g(rng), 0.1 * g(rng));
      kf.step(Bu, z);
      ASSERT_TRUE(
          ukf.predict([&](const Eigen::Vector3d& x, Eigen::Vector3d& y) { y = kf.A * x + Bu; }));
      ASSERT_TRUE(ukf.update(
          z, [&](const Eigen::Vector3d& x, Eigen::Vector2d& zz) { zz = kf.C * x; },
          [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, Eigen::Vector2d& e) {
            e = a - b;
          }));
      ASSERT_LT((ukf.state() - kf.x).norm(), kKalmanTol * (1 + kf.x.norm())) << k;
      ASSERT_LT((ukf.covariance() - kf.P).norm(), kKalmanTol * kf.P.norm()) << k;
      ASSERT_LT((ukf.measurement_noise() - kf.R).norm(), kKalmanTol * kf.R.norm()) << k;
    }
  }
}

TEST(UkfTest, SageHusaConvergesToTheTrueMeasurementNoise) {
  // Joint model of aukf_nmpc (q, q_dot, d; q_ddot = a + d) measured with known noise; the
  // adapted R starts 100x too large or 100x too small.
  const double T = 1e-3, sigma_q = 2e-3, sigma_qd = 5e-2;
  for (double start : {100.0, 0.01}) {
    std::mt19937 rng(4);
    std::normal_distribution<double> g;
    AdaptiveUkf<3, 2> f;
    UkfOptions opt;
    opt.forgetting = 0.998;
    const Eigen::Vector2d truth_r(sigma_q * sigma_q, sigma_qd * sigma_qd);
    f.init(Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-4, 1e-2, 1.0).asDiagonal(),
           Eigen::Vector3d(1e-12, 1e-8, 1e-4).asDiagonal(), (start * truth_r).asDiagonal(),
           1e-6 * truth_r, opt);
    Eigen::Vector3d x(0.2, 0.0, 1.5);  // constant disturbance 1.5 rad/s^2
    Eigen::Vector2d mean_r = Eigen::Vector2d::Zero();
    const int steps = 20000, averaged = 5000;
    for (int k = 0; k < steps; ++k) {
      const double a = -x(2) - 10.0 * x(1) - 25.0 * (x(0) - 0.2 - 0.1 * std::sin(k * T));
      x << x(0) + T * x(1) + 0.5 * T * T * (a + x(2)), x(1) + T * (a + x(2)), x(2);
      const Eigen::Vector2d z(x(0) + sigma_q * g(rng), x(1) + sigma_qd * g(rng));
      ASSERT_TRUE(f.predict([&](const Eigen::Vector3d& s, Eigen::Vector3d& y) {
        const double acc = a + s(2);
        y << s(0) + T * s(1) + 0.5 * T * T * acc, s(1) + T * acc, s(2);
      }));
      ASSERT_TRUE(f.update(
          z, [](const Eigen::Vector3d& s, Eigen::Vector2d& zz) { zz = s.head<2>(); },
          [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, Eigen::Vector2d& e) {
            e = p - q;
          }));
      if (k >= steps - averaged) mean_r += f.measurement_noise().diagonal() / averaged;
    }
    std::printf("Sage-Husa from %gx: R/R_true = %.3f, %.3f\n", start, mean_r(0) / truth_r(0),
                mean_r(1) / truth_r(1));
    EXPECT_NEAR(mean_r(0) / truth_r(0), 1.0, kSageHusaRelTol) << start;
    EXPECT_NEAR(mean_r(1) / truth_r(1), 1.0, kSageHusaRelTol) << start;
  }
}

// ----------------------------------------------------------------------- unicycle NMPC -----

TEST(UnicycleNmpcTest, StepJacobiansMatchFiniteDifferences) {
  UnicycleState s;
  s << 0.3, -0.2, 0.7, 0.5, 0.4;
  const Eigen::Vector2d a(0.8, -1.2), d(0.1, 0.2);
  const double h = 0.04, eps = 1e-6;
  Eigen::Matrix<double, 5, 5> A;
  Eigen::Matrix<double, 5, 2> B;
  unicycle_step(s, a, d, h, &A, &B);
  for (int j = 0; j < 5; ++j) {
    UnicycleState p = s, m = s;
    p(j) += eps, m(j) -= eps;
    const UnicycleState col = (unicycle_step(p, a, d, h) - unicycle_step(m, a, d, h)) / (2 * eps);
    EXPECT_LT((col - A.col(j)).norm(), kJacobianTol * (1 + A.col(j).norm())) << j;
  }
  for (int j = 0; j < 2; ++j) {
    Eigen::Vector2d p = a, m = a;
    p(j) += eps, m(j) -= eps;
    const UnicycleState col = (unicycle_step(s, p, d, h) - unicycle_step(s, m, d, h)) / (2 * eps);
    EXPECT_LT((col - B.col(j)).norm(), kJacobianTol * (1 + B.col(j).norm())) << j;
  }
}

TEST(UnicycleNmpcTest, ZeroErrorGivesTheReferenceInputsAndIterationsReduceTheCost) {
  UnicycleNmpc nmpc;
  nmpc.configure({}, 10, 0.04, 3.0, 20.0);
  plant::BaseReference circle;
  circle.kind = plant::BaseReference::Kind::kCircle;
  circle.speed = 0.5;
  circle.radius = 1.0;
  const plant::BaseReferenceSample ref = circle.sample(0.3);
  UnicycleState s0;
  s0 << ref.p.x(), ref.p.y(), ref.heading, ref.speed, ref.yaw_rate;
  const auto r0 = nmpc.solve(s0, Eigen::Vector2d::Zero(), ref, 2, 50);
  ASSERT_TRUE(r0.ok);
  EXPECT_LT(r0.cost, 1e-20);
  EXPECT_LT(std::abs(r0.first_input(0) - ref.speed_dot), 1e-9);
  EXPECT_LT(std::abs(r0.first_input(1) - ref.yaw_rate_dot), 1e-9);
  // Perturbed start and an unknown disturbance: each Gauss-Newton iteration lowers the cost.
  nmpc.reset();
  s0(1) += 0.05;
  s0(2) -= 0.1;
  s0(3) -= 0.3;
  double previous = 0.0;
  for (int iterations = 1; iterations <= 4; ++iterations) {
    nmpc.reset();
    const auto r = nmpc.solve(s0, Eigen::Vector2d(0.5, -0.5), ref, iterations, 50);
    ASSERT_TRUE(r.ok);
    EXPECT_LT(r.cost, r.initial_cost);
    if (iterations > 1) {
      EXPECT_LE(r.cost, previous * (1 + 1e-12));
    }
    previous = r.cost;
  }
}

// ------------------------------------------------------------------ the two controllers ----

class PredictiveControllerTest : public ::testing::TestWithParam<std::string> {};

TEST_P(PredictiveControllerTest, ParametersAreWellFormedAndHorizonsAreSettings) {
  for (const auto& desc : {plant::default_description(), plant::fixed_arm_description()}) {
    const plant::Model m(desc);
    const auto c = make_controller(GetParam(), m);
    ASSERT_FALSE(c->parameters().empty());
    for (const auto& p : c->parameters()) {
      EXPECT_LT(p.lower, p.upper) << p.name;
      EXPECT_GE(p.default_value, p.lower) << p.name;
      EXPECT_LE(p.default_value, p.upper) << p.name;
      if (p.log_scale) {
        EXPECT_GT(p.lower, 0.0) << p.name;
      }
      EXPECT_FALSE(p.unit.empty()) << p.name;
      EXPECT_EQ(p.name.find("horizon"), std::string::npos) << p.name;
    }
  }
  ControllerSettings bad;
  bad.mpc.horizon = kMaxMpcHorizon + 1;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("mpc.horizon"), std::string::npos) << why;
  bad = {};
  bad.aukf.forgetting = 1.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("aukf.forgetting"), std::string::npos) << why;
}

ControlInput hold_input(const plant::Model& m) {
  ControlInput in = ControlInput::zeros(m);
  in.q(5) = 0.3, in.q(6) = 0.6, in.q(7) = -0.5;
  in.q_ref(2) = 0.31, in.q_ref(3) = 0.6, in.q_ref(4) = -0.5;
  return in;
}

TEST_P(PredictiveControllerTest, NonFiniteMeasurementFallsBackAndIsCounted) {
  const plant::Model m(plant::default_description());
  const auto c = make_controller(GetParam(), m);
  auto s = c->make_state(c->default_params());
  ControlInput in = hold_input(m);
  plant::BaseReference base;
  base.speed = 0.5;
  plant::VecV tau;
  for (int k = 0; k < 50; ++k) {
    in.t = k * 1e-3;
    in.base = base.sample(in.t);
    c->compute(*s, in, tau);
    ASSERT_TRUE(tau.allFinite());
  }
  EXPECT_EQ(s->numerical_fallbacks, 0);
  in.q(6) = std::nan("");
  in.eta(0) = std::numeric_limits<double>::infinity();
  c->compute(*s, in, tau);
  EXPECT_TRUE(tau.allFinite());
  EXPECT_GT(s->numerical_fallbacks, 0);
  in.q(6) = 0.6;
  in.eta(0) = 0.0;
  for (int k = 0; k < 5; ++k) c->compute(*s, in, tau);
  EXPECT_TRUE(tau.allFinite());
}

TEST_P(PredictiveControllerTest, ComputeDoesNotAllocate) {
  const plant::Model m(plant::default_description());
  const auto c = make_controller(GetParam(), m);
  auto s = c->make_state(c->default_params());
  ControlInput in = hold_input(m);
  plant::BaseReference circle;
  circle.kind = plant::BaseReference::Kind::kFigureEight;
  circle.speed = 0.5;
  plant::VecV tau;
  in.base = circle.sample(0.0);
  c->compute(*s, in, tau);
  const long before = test_support::allocation_count();
  for (int k = 1; k < 200; ++k) {
    in.t = k * 1e-3;
    in.base = circle.sample(in.t);  // the base MPC model changes with the reference
    in.q(0) += 1e-4;
    c->compute(*s, in, tau);
  }
  EXPECT_EQ(test_support::allocation_count() - before, 0);
}

INSTANTIATE_TEST_SUITE_P(Predictive, PredictiveControllerTest,
                         ::testing::Values("mpc_smc", "aukf_nmpc"));

}  // namespace
