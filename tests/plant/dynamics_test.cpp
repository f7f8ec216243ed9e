// Dynamics of the mobile manipulator: cross-checks between the Lagrangian (Christoffel) path
// and the recursive path, closed forms (Dhaouadi & Hatab's differential drive, the textbook
// double pendulum), structural properties (SPD, skew-symmetry) and energy conservation.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>
#include <limits>

#include "common/random.hpp"
#include "plant/dynamics.hpp"
#include "plant/integrator.hpp"
#include "plant/kinematics.hpp"
#include "plant/model.hpp"

namespace plant {
namespace {

constexpr double kCrossCheckTol = 1e-12;  // relative, two exact algorithms in double
constexpr double kSkewTol = 1e-9;
constexpr double kEnergyDriftTol = 1e-8;

double rel_err(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

// A random spatial arm with n links: random DH, masses, CoMs and physical inertia tensors.
ModelDescription random_spatial_arm(int n, std::uint64_t seed, bool fixed_base) {
  common::Rng rng(seed);
  ModelDescription d = default_description();
  d.name = "random";
  d.fixed_base = fixed_base;
  d.links.clear();
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.translation() = Eigen::Vector3d(rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1), 0.3);
  mount.linear() =
      Eigen::AngleAxisd(rng.uniform(-1, 1),
                        Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), 1).normalized())
          .toRotationMatrix();
  d.mount = mount;
  for (int i = 0; i < n; ++i) {
    Link l;
    l.a = rng.uniform(0.05, 0.4);
    l.alpha = rng.uniform(-M_PI, M_PI);
    l.d = rng.uniform(-0.2, 0.2);
    l.theta_offset = rng.uniform(-1, 1);
    l.mass = rng.uniform(0.2, 3.0);
    l.com =
        Eigen::Vector3d(rng.uniform(-0.2, 0.1), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05));
    // Principal moments of a body: (b + c, a + c, a + b) with a, b, c >= 0 (second moments).
    const double a = rng.uniform(0.001, 0.02), b = rng.uniform(0.001, 0.02),
                 c = rng.uniform(0.001, 0.02);
    const Eigen::Matrix3d Q =
        Eigen::AngleAxisd(
            rng.uniform(-3, 3),
            Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))
                .normalized())
            .toRotationMatrix();
    l.inertia = Q * Eigen::Vector3d(b + c, a + c, a + b).asDiagonal() * Q.transpose();
    l.inertia = 0.5 * (l.inertia + l.inertia.transpose()).eval();
    l.torque_limit = 50;
    d.links.push_back(l);
  }
  return d;
}

// The random spatial arm with general joint frames: random origins, axes and fixed tails, a
// prismatic third joint and drive armatures on the second and third
// (tests/plant/joint_frames_test.cpp checks these frames against an independent spatial-vector
// implementation).
ModelDescription random_general_arm(std::uint64_t seed, bool fixed_base) {
  ModelDescription d = random_spatial_arm(5, seed, fixed_base);
  d.name = "random_general";
  common::Rng rng(seed + 1000);
  for (size_t i = 0; i < d.links.size(); ++i) {
    Link& l = d.links[i];
    l.origin.translation() = Eigen::Vector3d(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 0.05);
    l.origin.linear() = rotation_from_rpy(
        Eigen::Vector3d(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)));
    l.axis =
        Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized();
    if (i == 2) l.type = JointType::prismatic;
    if (i == 1 || i == 2) l.armature = 0.05 * static_cast<double>(i);  // kg m^2, kg
    if (i == 3) l.after = l.origin.inverse();
  }
  return d;
}

void random_state(const Model& m, common::Rng& rng, VecQ& q, VecV& eta) {
  q.resize(m.nq());
  eta.resize(m.nv());
  for (int i = 0; i < m.nq(); ++i) q(i) = rng.uniform(-3, 3);
  for (int i = 0; i < m.nv(); ++i) eta(i) = rng.uniform(-4, 4);
}

std::vector<Model> test_models() {
  std::vector<Model> ms;
  ms.emplace_back(default_description());
  ms.emplace_back(random_spatial_arm(5, 11, false));
  ms.emplace_back(random_spatial_arm(5, 12, true));
  ms.emplace_back(base_only_description());
  ms.emplace_back(random_general_arm(13, false));
  ms.emplace_back(random_general_arm(14, true));
  return ms;
}

TEST(Dynamics, ReducedMassMatrixIsSymmetricPositiveDefinite) {
  common::Rng rng(1);
  for (const Model& m : test_models()) {
    Data data(m);
    for (int trial = 0; trial < 20; ++trial) {
      VecQ q;
      VecV eta;
      random_state(m, rng, q, eta);
      const MatV M = reduced_mass_matrix(m, data, q);
      EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-14) << m.description().name;
      const Eigen::MatrixXd Md = M;
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Md);
      EXPECT_GT(es.eigenvalues().minCoeff(), 0.0) << m.description().name;
    }
  }
}

TEST(Dynamics, RecursiveAndLagrangianPathsAgree) {
  common::Rng rng(2);
  for (const Model& m : test_models()) {
    Data data(m);
    for (int trial = 0; trial < 20; ++trial) {
      VecQ q;
      VecV eta;
      random_state(m, rng, q, eta);
      const ReducedTerms L = reduced_terms_lagrangian(m, q, eta);
      const MatV M = reduced_mass_matrix(m, data, q);
      EXPECT_LT(rel_err(M, L.Mbar), kCrossCheckTol) << m.description().name;
      const VecV h = nonlinear_effects(m, data, q, eta);
      const VecV h_lag = L.Cbar * eta + L.Gbar;
      EXPECT_LT(rel_err(h, h_lag), kCrossCheckTol) << m.description().name;
    }
  }
}

TEST(Dynamics, InverseDynamicsColumnsAreMassMatrix) {
  common::Rng rng(3);
  for (const Model& m : test_models()) {
    Data data(m);
    VecQ q;
    VecV eta;
    random_state(m, rng, q, eta);
    const MatV M = reduced_mass_matrix(m, data, q);
    VecV zero = VecV::Zero(m.nv());
    for (int k = 0; k < m.nv(); ++k) {
      VecV e = VecV::Zero(m.nv());
      e(k) = 1.0;
      const VecV col = inverse_dynamics(m, data, q, zero, e, false);
      EXPECT_LT(rel_err(col, M.col(k)), kCrossCheckTol);
    }
  }
}

TEST(Dynamics, MbarDotMinusTwoCbarIsSkewSymmetric) {
  common::Rng rng(4);
  for (const Model& m : test_models()) {
    for (int trial = 0; trial < 20; ++trial) {
      VecQ q;
      VecV eta;
      random_state(m, rng, q, eta);
      const ReducedTerms L = reduced_terms_lagrangian(m, q, eta);
      const MatV N = L.Mbar_dot - 2.0 * L.Cbar;
      EXPECT_LT((N + N.transpose()).cwiseAbs().maxCoeff(), kSkewTol) << m.description().name;
    }
  }
}

// Mbar_dot is checked independently of automatic differentiation: a central difference of the
// recursive Mbar along the motion (tolerance set by the difference step).
TEST(Dynamics, MbarDotMatchesDifferenceOfRecursiveMbar) {
  common::Rng rng(5);
  const Model m(random_spatial_arm(5, 21, false));
  Data data(m);
  VecQ q;
  VecV eta;
  random_state(m, rng, q, eta);
  VecQ qd;
  coordinate_rates(m, q, eta, qd);
  const double h = 1e-6;
  const MatV Mp = reduced_mass_matrix(m, data, VecQ(q + h * qd));
  const MatV Mm = reduced_mass_matrix(m, data, VecQ(q - h * qd));
  const ReducedTerms L = reduced_terms_lagrangian(m, q, eta);
  EXPECT_LT(rel_err((Mp - Mm) / (2 * h), L.Mbar_dot), 1e-7);
}

// Dhaouadi & Hatab (2013), Lagrange derivation for a differential-drive robot:
//   Mbar = [[r^2/(4b^2)(m b^2 + I) + Iw, r^2/(4b^2)(m b^2 - I)], [sym, same]],
//   Vbar = [[0, r^2/(2b) mc d phi_dot], [-r^2/(2b) mc d phi_dot, 0]],
// with m = mc + 2 mw, I = Ic + mc d^2 + 2 mw b^2 + 2 Im.
TEST(Dynamics, BaseOnlyMatchesDhaouadiHatabClosedForm) {
  const Model m(base_only_description());
  const BaseParams& b = m.base();
  const double r = b.wheel_radius, L = b.half_track, d = b.com_offset;
  const double mt = b.chassis_mass + 2 * b.wheel_mass;
  const double I = b.chassis_yaw_inertia + b.chassis_mass * d * d + 2 * b.wheel_mass * L * L +
                   2 * b.motor_inertia;
  Eigen::Matrix2d M_ref;
  M_ref(0, 0) = M_ref(1, 1) = r * r / (4 * L * L) * (mt * L * L + I) + b.wheel_spin_inertia;
  M_ref(0, 1) = M_ref(1, 0) = r * r / (4 * L * L) * (mt * L * L - I);
  common::Rng rng(6);
  Data data(m);
  for (int trial = 0; trial < 10; ++trial) {
    VecQ q;
    VecV eta;
    random_state(m, rng, q, eta);
    const double phi_dot = r / (2 * L) * (eta(0) - eta(1));
    Eigen::Matrix2d V_ref;
    V_ref << 0, r * r / (2 * L) * b.chassis_mass * d * phi_dot,
        -r * r / (2 * L) * b.chassis_mass * d * phi_dot, 0;
    EXPECT_LT(rel_err(reduced_mass_matrix(m, data, q), M_ref), kCrossCheckTol);
    const ReducedTerms T = reduced_terms_lagrangian(m, q, eta);
    EXPECT_LT(rel_err(T.Mbar, M_ref), kCrossCheckTol);
    EXPECT_LT(rel_err(T.Cbar, V_ref), kCrossCheckTol);
    EXPECT_LT(rel_err(nonlinear_effects(m, data, q, eta), V_ref * eta.head<2>()), kCrossCheckTol);
    EXPECT_LT(T.Gbar.cwiseAbs().maxCoeff(), 1e-12);
  }
}

// Fixed base + 2 links in a vertical plane equals the textbook double pendulum (Spong,
// Hutchinson & Vidyasagar, Robot Modeling and Control, sec. 6.4): angles from the horizontal.
TEST(Dynamics, FixedTwoLinkMatchesTextbookDoublePendulum) {
  ModelDescription d = fixed_arm_description();
  d.links.resize(2);
  const Model m(d);
  const double l1 = d.links[0].a, m1 = d.links[0].mass, m2 = d.links[1].mass;
  const double lc1 = l1 / 2, lc2 = d.links[1].a / 2;
  const double I1 = d.links[0].inertia(2, 2), I2 = d.links[1].inertia(2, 2), g = m.gravity();
  common::Rng rng(7);
  Data data(m);
  for (int trial = 0; trial < 10; ++trial) {
    VecQ q;
    VecV qd;
    random_state(m, rng, q, qd);
    const double c2 = std::cos(q(1)), s2 = std::sin(q(1));
    Eigen::Matrix2d M_ref;
    M_ref(0, 0) = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + I1 + I2;
    M_ref(0, 1) = M_ref(1, 0) = m2 * (lc2 * lc2 + l1 * lc2 * c2) + I2;
    M_ref(1, 1) = m2 * lc2 * lc2 + I2;
    const double hh = -m2 * l1 * lc2 * s2;
    Eigen::Matrix2d C_ref;
    C_ref << hh * qd(1), hh * qd(1) + hh * qd(0), -hh * qd(0), 0;
    Eigen::Vector2d G_ref(
        (m1 * lc1 + m2 * l1) * g * std::cos(q(0)) + m2 * lc2 * g * std::cos(q(0) + q(1)),
        m2 * lc2 * g * std::cos(q(0) + q(1)));
    EXPECT_LT(rel_err(reduced_mass_matrix(m, data, q), M_ref), kCrossCheckTol);
    const ReducedTerms T = reduced_terms_lagrangian(m, q, qd);
    EXPECT_LT(rel_err(T.Cbar, C_ref), kCrossCheckTol);
    EXPECT_LT(rel_err(T.Gbar, G_ref), kCrossCheckTol);
    EXPECT_LT(rel_err(nonlinear_effects(m, data, q, qd), C_ref * qd + G_ref), kCrossCheckTol);
  }
}

// Passive system (tau = 0, no friction): the constraint forces do no work, so
// E = 1/2 eta' Mbar eta + V is conserved. RK4 at 1e-4 s over 2 s.
TEST(Dynamics, PassiveEnergyIsConservedByRk4) {
  for (bool fixed : {false, true}) {
    ModelDescription d = fixed ? fixed_arm_description() : default_description();
    d.base.wheel_friction = Friction{0, 0, 0.01};
    for (auto& l : d.links) l.friction = Friction{0, 0, 0.01};
    const Model m(d);
    Data data(m);
    State s = zero_state(m);
    for (int i = 0; i < m.nv(); ++i) s.eta(i) = 0.5 + 0.3 * i;
    s.q(m.arm_q_offset()) = 0.4;
    const VecV tau = VecV::Zero(m.nv());
    auto energy = [&] {
      return kinetic_energy(m, data, s.q, s.eta) + potential_energy(m, data, s.q);
    };
    const double E0 = energy();
    double worst = 0.0;
    for (int k = 0; k < 20000; ++k) {
      step(m, data, Integrator::kRk4, 1e-4, s, tau);
      if (k % 100 == 99) worst = std::max(worst, std::abs(energy() - E0) / std::abs(E0));
    }
    EXPECT_LT(worst, kEnergyDriftTol) << (fixed ? "fixed arm" : "mobile manipulator");
    // The motion is not trivial: the arm swings through a large angle.
    EXPECT_GT(std::abs(s.q(m.arm_q_offset()) - 0.4), 0.1);
  }
}

// Each integrator converges at its order on the mobile manipulator (gravity, friction, the
// arm swinging, the base turning): halving the step divides the error at t = 0.2 s by about
// 2^4 for RK4 and 2 for semi-implicit Euler (measured: 4.01-4.02 and 1.002-1.008 per halving).
// The reference is RK4 at a step 50 times finer than the finest one checked. Friction is
// smoothed over 0.5 rad/s, and the horizon is short, so that the asymptotic rates show at these
// steps (over 0.5 s the falling arm amplifies errors and the rates at 2-8 ms are irregular).
TEST(Dynamics, IntegratorsConvergeAtTheirOrders) {
  ModelDescription d = default_description();
  d.base.wheel_friction = Friction{0.05, 0.01, 0.5};
  for (auto& l : d.links) l.friction = Friction{0.05, 0.02, 0.5};
  const Model m(d);
  Data data(m);
  State s0 = zero_state(m);
  VecV tau(m.nv());
  for (int i = 0; i < m.nv(); ++i) {
    s0.eta(i) = 1.0 + 0.3 * i;
    tau(i) = 0.4 * (i % 2 == 0 ? 1.0 : -1.0);
  }
  s0.q(m.arm_q_offset()) = 0.3;
  s0.q(m.arm_q_offset() + 1) = -0.2;
  constexpr double T = 0.2;
  auto run = [&](Integrator method, double dt) {
    State s = s0;
    const int n = static_cast<int>(std::lround(T / dt));
    for (int k = 0; k < n; ++k) step(m, data, method, dt, s, tau);
    return s;
  };
  auto error = [](const State& a, const State& b) {
    return std::max((a.q - b.q).cwiseAbs().maxCoeff(), (a.eta - b.eta).cwiseAbs().maxCoeff());
  };
  struct Case {
    Integrator method;
    double dt0;  // coarsest step, s
    double order;
  };
  for (const Case& c :
       {Case{Integrator::kRk4, 2e-3, 4.0}, Case{Integrator::kSemiImplicitEuler, 2e-3, 1.0}}) {
    const State ref = run(Integrator::kRk4, c.dt0 / 400.0);
    double previous = error(run(c.method, c.dt0), ref);
    for (double dt = c.dt0 / 2; dt >= c.dt0 / 8; dt /= 2) {
      const double e = error(run(c.method, dt), ref);
      const double rate = std::log2(previous / e);
      EXPECT_NEAR(rate, c.order, 0.1)
          << to_string(c.method) << " dt = " << dt << ": error " << previous << " -> " << e;
      previous = e;
    }
    // The motion is not trivial: the arm and the base move well away from the start.
    EXPECT_GT(error(ref, s0), 0.2) << to_string(c.method);
  }
}

TEST(Dynamics, ConstraintsAnnihilateNullspace) {
  const Model m(default_description());
  common::Rng rng(8);
  for (int trial = 0; trial < 10; ++trial) {
    VecQ q;
    VecV eta;
    random_state(m, rng, q, eta);
    MatQV S;
    nullspace_matrix(m, q, S);
    EXPECT_LT((constraint_matrix(m, q) * S).cwiseAbs().maxCoeff(), 1e-15);
  }
}

// Generalised forces by virtual power, independently of the Jacobians: Q . eta must equal
// F . v of the point the force acts on, with v from central differences of the point's world
// position along q_dot = S(q) eta.
TEST(Dynamics, GeneralisedForcesMatchVirtualPower) {
  common::Rng rng(21);
  for (const Model& m : test_models()) {
    Data data(m);
    for (int trial = 0; trial < 10; ++trial) {
      VecQ q;
      VecV eta;
      random_state(m, rng, q, eta);
      MatQV S;
      nullspace_matrix(m, q, S);
      const VecQ q_dot = S * eta;
      const Eigen::Vector3d F(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5));
      const double h = 1e-6;
      auto velocity = [&](auto&& position) {
        const VecQ qp = q + h * q_dot, qm = q - h * q_dot;
        return Eigen::Vector3d((position(qp) - position(qm)) / (2 * h));
      };
      VecV Q;
      if (m.num_links() > 0) {
        end_effector_force(m, data, q, F, Q);
        const Eigen::Vector3d v = velocity([&](const VecQ& x) {
          return Eigen::Vector3d(end_effector_pose_world(m, x).translation());
        });
        EXPECT_NEAR(Q.dot(eta), F.dot(v), 1e-7 * (1 + std::abs(F.dot(v)))) << m.description().name;
      }
      if (!m.fixed_base()) {
        const Eigen::Vector3d p_B(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.2);
        base_point_force(m, q, p_B, F, Q);
        const Eigen::Vector3d v =
            velocity([&](const VecQ& x) { return Eigen::Vector3d(base_pose(m, x) * p_B); });
        EXPECT_NEAR(Q.dot(eta), F.dot(v), 1e-7 * (1 + std::abs(F.dot(v)))) << m.description().name;
      }
    }
  }
}

TEST(Dynamics, SizesAreChecked) {
  const Model m(default_description());
  Data data(m);
  VecQ q = VecQ::Zero(3);
  try {
    reduced_mass_matrix(m, data, q);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected 8, got 3"), std::string::npos) << e.what();
  }
}

TEST(Dynamics, ForwardDynamicsInvertsInverseDynamics) {
  const Model m(random_spatial_arm(4, 31, false));
  Data data(m);
  common::Rng rng(9);
  VecQ q;
  VecV eta;
  random_state(m, rng, q, eta);
  VecV tau(m.nv());
  for (int i = 0; i < m.nv(); ++i) tau(i) = rng.uniform(-5, 5);
  const VecV zero = VecV::Zero(m.nv());
  VecV f;
  friction_torques(m, eta, f);
  const VecV acc = forward_dynamics(m, data, q, eta, tau, zero);
  const VecV back = inverse_dynamics(m, data, q, eta, acc);
  EXPECT_LT(rel_err(back, tau - f), 1e-11);
}

// Bitwise equality of two vectors (NaN payloads included).
bool same_bits(const VecV& a, const VecV& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

// The same description with other parameters (masses, friction, limits, wheel geometry): what a
// payload or friction scenario does to the true plant.
ModelDescription perturbed(ModelDescription d, std::uint64_t seed) {
  common::Rng rng(seed);
  for (Link& l : d.links) {
    l.mass *= rng.uniform(0.5, 2.0);
    l.com *= rng.uniform(0.5, 1.5);
    l.torque_limit *= rng.uniform(0.2, 1.0);
    l.armature = rng.uniform(0.0, 1.0) < 0.5 ? 0.0 : rng.uniform(0.0, 0.1);  // one lane only
  }
  d.base.wheel_radius *= rng.uniform(0.8, 1.2);
  d.base.chassis_mass *= rng.uniform(0.5, 2.0);
  d.base.wheel_friction.coulomb = rng.uniform(0.0, 0.5);
  d.base.wheel_friction.viscous = rng.uniform(0.0, 0.1);
  return d;
}

// forward_dynamics_pair() is forward_dynamics() of each lane to the last bit: two different
// models of one structure, random states, commands beyond the limits (saturation), external
// forces, and a NaN command in one lane, which must not leak into the other.
TEST(Dynamics, ForwardDynamicsPairEqualsTwoSingleEvaluationsBitwise) {
  for (const Model& m0 : test_models()) {
    const Model m1(perturbed(m0.description(), 5));
    common::Rng rng(17);
    for (int trial = 0; trial < 50; ++trial) {
      const Model* models[2] = {&m0, &m1};
      if (trial % 2 == 1) std::swap(models[0], models[1]);
      Data d0(*models[0]), d1(*models[1]), s0(*models[0]), s1(*models[1]);
      VecQ q[2];
      VecV eta[2], tau[2], ext[2];
      for (int l = 0; l < 2; ++l) {
        random_state(m0, rng, q[l], eta[l]);
        tau[l].resize(m0.nv());
        ext[l].resize(m0.nv());
        for (int i = 0; i < m0.nv(); ++i) {
          tau[l](i) = rng.uniform(-80, 80);
          ext[l](i) = rng.uniform(-3, 3);
        }
      }
      if (trial == 7) tau[1](0) = std::numeric_limits<double>::quiet_NaN();
      forward_dynamics_pair({DynamicsLane{models[0], &d0, &q[0], &eta[0], &tau[0], &ext[0]},
                             DynamicsLane{models[1], &d1, &q[1], &eta[1], &tau[1], &ext[1]}});
      const VecV a = forward_dynamics(*models[0], s0, q[0], eta[0], tau[0], ext[0]);
      const VecV b = forward_dynamics(*models[1], s1, q[1], eta[1], tau[1], ext[1]);
      ASSERT_TRUE(same_bits(d0.eta_dot, a)) << m0.description().name << " trial " << trial;
      ASSERT_TRUE(same_bits(d1.eta_dot, b)) << m0.description().name << " trial " << trial;
      ASSERT_TRUE(a.allFinite()) << trial;
      if (trial == 7) {
        EXPECT_FALSE(b.allFinite());
      }
    }
  }
}

TEST(Dynamics, ForwardDynamicsPairRejectsDifferentStructuresAndSharedData) {
  const Model a(default_description()), b(random_spatial_arm(5, 11, false));
  Data da(a), db(b);
  const VecQ qa = VecQ::Zero(a.nq()), qb = VecQ::Zero(b.nq());
  const VecV va = VecV::Zero(a.nv()), vb = VecV::Zero(b.nv());
  EXPECT_THROW(forward_dynamics_pair({DynamicsLane{&a, &da, &qa, &va, &va, &va},
                                      DynamicsLane{&b, &db, &qb, &vb, &vb, &vb}}),
               std::invalid_argument);
  EXPECT_THROW(forward_dynamics_pair({DynamicsLane{&a, &da, &qa, &va, &va, &va},
                                      DynamicsLane{&a, &da, &qa, &va, &va, &va}}),
               std::invalid_argument);  // one Data for both lanes
}

// step_pair() is step() of each lane to the last bit, for both integrators, with
// state-dependent external forces that differ per lane.
TEST(Dynamics, StepPairEqualsTwoSingleStepsBitwise) {
  struct Drag {  // a state- and time-dependent generalised force
    double c;
    void operator()(double t, const VecQ& q, const VecV& eta, VecV& Q) const {
      for (int i = 0; i < eta.size(); ++i) Q(i) = -c * eta(i) * (1.0 + std::sin(t + q(0)));
    }
  };
  const Model m0(default_description()), m1(perturbed(default_description(), 8));
  for (const Integrator method : {Integrator::kRk4, Integrator::kSemiImplicitEuler}) {
    common::Rng rng(23);
    State x[2] = {zero_state(m0), zero_state(m1)};
    for (State& s : x) random_state(m0, rng, s.q, s.eta);
    State y[2] = {x[0], x[1]};
    Data dp0(m0), dp1(m1), ds0(m0), ds1(m1);
    const VecV tau0 = VecV::Constant(m0.nv(), 0.7), tau1 = VecV::Constant(m0.nv(), -0.4);
    const Drag e0{0.3}, e1{1.1};
    const std::array<StepLane<Drag>, 2> lanes{
        {{&m0, &dp0, &x[0], &tau0, &e0}, {&m1, &dp1, &x[1], &tau1, &e1}}};
    for (int k = 0; k < 200; ++k) {
      step_pair(method, 1e-3, lanes);
      step(m0, ds0, method, 1e-3, y[0], tau0, e0);
      step(m1, ds1, method, 1e-3, y[1], tau1, e1);
    }
    for (int l = 0; l < 2; ++l) {
      EXPECT_TRUE(same_bits(x[l].eta, y[l].eta)) << to_string(method) << " lane " << l;
      EXPECT_EQ(0, std::memcmp(x[l].q.data(), y[l].q.data(), sizeof(double) * x[l].q.size()));
      EXPECT_EQ(x[l].t, y[l].t);
    }
  }
}

}  // namespace
}  // namespace plant
