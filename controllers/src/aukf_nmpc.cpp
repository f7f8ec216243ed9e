// "aukf_nmpc" and the unicycle NMPC (predictive.hpp has the equations).
#include <algorithm>
#include <cmath>

#include "controllers/predictive.hpp"
#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"

namespace controllers {

// ------------------------------------------------------------------------ unicycle NMPC ----

UnicycleState unicycle_step(const UnicycleState& s, const Eigen::Vector2d& a,
                            const Eigen::Vector2d& d, double h, Eigen::Matrix<double, 5, 5>* A,
                            Eigen::Matrix<double, 5, 2>* B) {
  const double av = a(0) + d(0), aw = a(1) + d(1);
  const double v_m = s(3) + 0.5 * h * av;
  const double w_m = s(4) + 0.5 * h * aw;
  const double phi_m = s(2) + 0.5 * h * s(4);
  const double c = std::cos(phi_m), sn = std::sin(phi_m);
  UnicycleState out;
  out << s(0) + h * v_m * c, s(1) + h * v_m * sn, s(2) + h * w_m, s(3) + h * av, s(4) + h * aw;
  if (A) {
    A->setIdentity();
    (*A)(0, 2) = -h * v_m * sn;
    (*A)(0, 3) = h * c;
    (*A)(0, 4) = -h * v_m * sn * 0.5 * h;
    (*A)(1, 2) = h * v_m * c;
    (*A)(1, 3) = h * sn;
    (*A)(1, 4) = h * v_m * c * 0.5 * h;
    (*A)(2, 4) = h;
  }
  if (B) {
    B->setZero();
    (*B)(0, 0) = 0.5 * h * h * c;
    (*B)(1, 0) = 0.5 * h * h * sn;
    (*B)(2, 1) = 0.5 * h * h;
    (*B)(3, 0) = h;
    (*B)(4, 1) = h;
  }
  return out;
}

void UnicycleNmpc::configure(const Weights& w, int horizon, double step, double max_accel,
                             double max_angular_accel) {
  if (horizon < 1 || horizon > kMaxMpcHorizon) {
    throw std::invalid_argument("UnicycleNmpc: horizon = " + std::to_string(horizon) +
                                ": must be in [1, " + std::to_string(kMaxMpcHorizon) + "]");
  }
  w_ = w;
  N_ = horizon;
  Tp_ = step;
  a_max_ = max_accel;
  alpha_max_ = max_angular_accel;
  const int n = 2 * N_;
  U_ = VecQp::Zero(n);
  U_ref_ = lb_ = ub_ = g_ = step_ = VecQp::Zero(n);
  H_ = MatQp::Zero(n, n);
  warm_ = false;
}

void UnicycleNmpc::predict_reference(const plant::BaseReferenceSample& ref) {
  ref_[0] << ref.p.x(), ref.p.y(), ref.heading, ref.speed, ref.yaw_rate;
  const Eigen::Vector2d a_r(ref.speed_dot, ref.yaw_rate_dot), zero = Eigen::Vector2d::Zero();
  for (int k = 0; k < N_; ++k) {
    ref_[k + 1] = unicycle_step(ref_[k], a_r, zero, Tp_);
    U_ref_(2 * k) = a_r(0);
    U_ref_(2 * k + 1) = a_r(1);
  }
}

void UnicycleNmpc::residual(int k, const UnicycleState& s, Eigen::Matrix<double, 5, 1>& r,
                            Eigen::Matrix<double, 5, 5>* D) const {
  const UnicycleState& rf = ref_[static_cast<size_t>(k)];
  const double c = std::cos(rf(2)), sn = std::sin(rf(2));
  const double dx = s(0) - rf(0), dy = s(1) - rf(1);
  const double wl = std::sqrt(w_.q_lateral), wh = std::sqrt(w_.q_heading);
  const double wv = std::sqrt(w_.q_speed), ww = std::sqrt(w_.q_yaw_rate);
  r << c * dx + sn * dy, wl * (-sn * dx + c * dy), wh * wrap_angle(s(2) - rf(2)),
      wv * (s(3) - rf(3)), ww * (s(4) - rf(4));
  if (D) {
    D->setZero();
    (*D)(0, 0) = c;
    (*D)(0, 1) = sn;
    (*D)(1, 0) = -wl * sn;
    (*D)(1, 1) = wl * c;
    (*D)(2, 2) = wh;
    (*D)(3, 3) = wv;
    (*D)(4, 4) = ww;
  }
}

double UnicycleNmpc::cost(const UnicycleState& s0, const Eigen::Vector2d& d, const VecQp& U) {
  UnicycleState s = s0;
  double J = 0.0;
  Eigen::Matrix<double, 5, 1> r;
  for (int k = 0; k < N_; ++k) {
    s = unicycle_step(s, U.segment<2>(2 * k), d, Tp_);
    residual(k + 1, s, r, nullptr);
    const double ea = U(2 * k) - U_ref_(2 * k), ew = U(2 * k + 1) - U_ref_(2 * k + 1);
    J += r.squaredNorm() + w_.r_accel * ea * ea + w_.r_angular_accel * ew * ew;
  }
  return J;
}

UnicycleNmpc::Result UnicycleNmpc::solve(const UnicycleState& s0, const Eigen::Vector2d& d,
                                         const plant::BaseReferenceSample& ref, int iterations,
                                         int qp_max_iterations) {
  Result res;
  const int n = 2 * N_;
  predict_reference(ref);
  if (!warm_) {
    U_ = U_ref_;
    set_.fill(0);
    warm_ = true;
  } else {
    for (int i = 0; i + 2 < n; ++i) U_(i) = U_(i + 2);
  }
  for (int k = 0; k < N_; ++k) {
    U_(2 * k) = std::clamp(U_(2 * k), -a_max_, a_max_);
    U_(2 * k + 1) = std::clamp(U_(2 * k + 1), -alpha_max_, alpha_max_);
  }
  res.initial_cost = cost(s0, d, U_);
  Eigen::Matrix<double, 5, 5> A, D;
  Eigen::Matrix<double, 5, 2> B;
  Eigen::Matrix<double, 5, 1> r;
  const double r_in[2] = {w_.r_accel, w_.r_angular_accel};
  const double u_max[2] = {a_max_, alpha_max_};
  for (int it = 0; it < iterations; ++it) {
    // Gauss-Newton model: H = sum J_k'J_k + R, g = sum J_k' r_k + R (U - U_ref).
    H_.setZero(n, n);
    g_.setZero(n);
    S_.leftCols(n).setZero();
    UnicycleState s = s0;
    for (int k = 0; k < N_; ++k) {
      const UnicycleState next = unicycle_step(s, U_.segment<2>(2 * k), d, Tp_, &A, &B);
      S_.leftCols(2 * k) = A * S_.leftCols(2 * k);
      S_.middleCols(2 * k, 2) = B;
      s = next;
      residual(k + 1, s, r, &D);
      const int m = 2 * (k + 1);  // only the first m columns of the sensitivity are nonzero
      J_.leftCols(m).noalias() = D * S_.leftCols(m);
      H_.topLeftCorner(m, m).noalias() += J_.leftCols(m).transpose() * J_.leftCols(m);
      g_.head(m).noalias() += J_.leftCols(m).transpose() * r;
    }
    for (int i = 0; i < n; ++i) {
      H_(i, i) += r_in[i % 2];
      g_(i) += r_in[i % 2] * (U_(i) - U_ref_(i));
      lb_(i) = -u_max[i % 2] - U_(i);
      ub_(i) = u_max[i % 2] - U_(i);
    }
    step_.setZero(n);
    const BoxQpResult q = solve_box_qp(H_, g_, lb_, ub_, qp_max_iterations, step_, set_, qp_);
    res.qp_iterations += q.iterations;
    if (!q.ok() || !step_.allFinite()) {
      res.ok = false;
      set_.fill(0);
      break;
    }
    U_ += step_;
    for (int i = 0; i < n; ++i) U_(i) = std::clamp(U_(i), -u_max[i % 2], u_max[i % 2]);
  }
  res.cost = cost(s0, d, U_);
  if (!std::isfinite(res.cost)) res.ok = false;
  res.first_input = U_.head<2>();
  res.first_state = unicycle_step(s0, res.first_input, d, Tp_);
  return res;
}

// ---------------------------------------------------------------------------- aukf_nmpc ----

AukfNmpcController::AukfNmpcController(const plant::Model& nominal,
                                       const ControllerSettings& settings)
    : Controller("aukf_nmpc", nominal, settings) {
  const UnicycleNmpc::Weights w;
  if (!nominal.fixed_base()) {
    idx_q_lat_ = add_parameter({"nmpc_q_lateral", "-",
                                "base NMPC weight of the lateral error (along-track weight 1)",
                                w.q_lateral, 1e-3, 1e3, true});
    idx_q_head_ =
        add_parameter({"nmpc_q_heading", "m^2/rad^2", "base NMPC weight of the heading error",
                       w.q_heading, 1e-4, 1e2, true});
    idx_q_v_ = add_parameter({"nmpc_q_speed", "s^2", "base NMPC weight of the speed error",
                              w.q_speed, 1e-5, 10.0, true});
    idx_q_w_ =
        add_parameter({"nmpc_q_yaw_rate", "m^2 s^2/rad^2", "base NMPC weight of the yaw-rate error",
                       w.q_yaw_rate, 1e-6, 10.0, true});
    idx_r_a_ = add_parameter({"nmpc_r_accel", "s^4", "base NMPC weight of the acceleration",
                              w.r_accel, 1e-7, 1.0, true});
    idx_r_alpha_ = add_parameter({"nmpc_r_angular_accel", "m^2 s^4/rad^2",
                                  "base NMPC weight of the angular acceleration", w.r_angular_accel,
                                  1e-8, 1.0, true});
  }
  idx_q_rate_arm_ =
      add_parameter({"nmpc_q_rate_arm", "s^2", "arm MPC weight of the error rate (error weight 1)",
                     1e-3, 1e-6, 1.0, true});
  idx_r_arm_ = add_parameter(
      {"nmpc_r_arm", "s^4", "arm MPC weight of the acceleration", 1e-5, 1e-9, 1e-1, true});
  if (!nominal.fixed_base()) {
    idx_sigma_base_ = add_parameter({"disturbance_rate_base", "m/s^2.5 (rad/s^2.5 for yaw)",
                                     "AUKF random-walk intensity of the base disturbance", 10.0,
                                     1e-3, 1e4, true});
  }
  idx_sigma_arm_ = add_parameter({"disturbance_rate_arm", "rad/s^2.5",
                                  "AUKF random-walk intensity of the joint disturbances", 100.0,
                                  1e-3, 1e5, true});
}

std::unique_ptr<ControllerState> AukfNmpcController::create_state(const Params& p) const {
  auto st = std::make_unique<AukfNmpcState>(nominal_);
  const int nv = nominal_.nv();
  st->accel = st->accel_applied = st->tau_prev = st->tau_sat = st->rhs = plant::VecV::Zero(nv);
  st->eta_hat = plant::VecV::Zero(nv);
  st->q_hat = plant::VecQ::Zero(nominal_.nq());
  const auto& v = p.values;
  const MpcSettings& s = settings_.mpc;
  build_joint_mpc(v[static_cast<size_t>(idx_q_rate_arm_)], v[static_cast<size_t>(idx_r_arm_)],
                  s.horizon, s.step, st->arm_mpc);
  if (!nominal_.fixed_base()) {
    UnicycleNmpc::Weights w;
    w.q_lateral = v[static_cast<size_t>(idx_q_lat_)];
    w.q_heading = v[static_cast<size_t>(idx_q_head_)];
    w.q_speed = v[static_cast<size_t>(idx_q_v_)];
    w.q_yaw_rate = v[static_cast<size_t>(idx_q_w_)];
    w.r_accel = v[static_cast<size_t>(idx_r_a_)];
    w.r_angular_accel = v[static_cast<size_t>(idx_r_alpha_)];
    const Eigen::Vector2d physical = base_acceleration_limits(nominal_);
    st->nmpc.configure(
        w, s.horizon, s.step, s.max_base_acceleration > 0 ? s.max_base_acceleration : physical(0),
        s.max_base_angular_acceleration > 0 ? s.max_base_angular_acceleration : physical(1));
  }
  return st;
}

namespace {

constexpr double kTinyProcessNoise = 1e-12;          // on positions (m^2, rad^2): keeps P > 0
constexpr double kInitialDisturbanceVariance = 1.0;  // (m/s^2)^2 or (rad/s^2)^2

double sq(double x) {
  return x * x;
}

}  // namespace

void AukfNmpcController::init_filters(AukfNmpcState& st, const ControlInput& in) const {
  const AukfSettings& a = settings_.aukf;
  UkfOptions opt;
  opt.adaptive = a.adaptive;
  opt.forgetting = a.forgetting;
  const double T = in.period;
  const double fr = sq(a.noise_floor_ratio);
  if (!nominal_.fixed_base()) {
    const double sb = st.values[static_cast<size_t>(idx_sigma_base_)];
    const Eigen::Vector2d tw = plant::base_twist(nominal_, in.eta(0), in.eta(1));
    AdaptiveUkf<7, 5>::VecX x0;
    x0 << in.q(0), in.q(1), in.q(2), tw(0), tw(1), 0.0, 0.0;
    const double r_w = nominal_.base().wheel_radius;
    AdaptiveUkf<7, 5>::MatX P0 = AdaptiveUkf<7, 5>::MatX::Zero();
    P0.diagonal() << sq(a.position_noise), sq(a.position_noise), sq(a.heading_noise),
        sq(r_w * a.wheel_rate_noise), sq(r_w * a.wheel_rate_noise / nominal_.base().half_track),
        kInitialDisturbanceVariance, kInitialDisturbanceVariance;
    AdaptiveUkf<7, 5>::MatX Q = AdaptiveUkf<7, 5>::MatX::Zero();
    Q.diagonal() << kTinyProcessNoise, kTinyProcessNoise, kTinyProcessNoise, sq(sb * T), sq(sb * T),
        sq(sb) * T, sq(sb) * T;
    AdaptiveUkf<7, 5>::VecZ r0;
    r0 << sq(a.position_noise), sq(a.position_noise), sq(a.heading_noise), sq(a.wheel_rate_noise),
        sq(a.wheel_rate_noise);
    st.base_filter.init(x0, P0, Q, r0.asDiagonal(), fr * r0, opt);
    st.nmpc.reset();
  }
  const double sa = st.values[static_cast<size_t>(idx_sigma_arm_)];
  const int arm0 = nominal_.arm_v_offset(), q_shift = nominal_.arm_q_offset() - arm0;
  for (int c = arm0; c < nominal_.nv(); ++c) {
    AdaptiveUkf<3, 2>::VecX x0(in.q(c + q_shift), in.eta(c), 0.0);
    AdaptiveUkf<3, 2>::MatX P0 = AdaptiveUkf<3, 2>::MatX::Zero();
    P0.diagonal() << sq(a.joint_angle_noise), sq(a.joint_rate_noise), kInitialDisturbanceVariance;
    AdaptiveUkf<3, 2>::MatX Q = AdaptiveUkf<3, 2>::MatX::Zero();
    Q.diagonal() << kTinyProcessNoise, sq(sa * T), sq(sa) * T;
    const Eigen::Vector2d r0(sq(a.joint_angle_noise), sq(a.joint_rate_noise));
    st.joint_filter[static_cast<size_t>(c)].init(x0, P0, Q, r0.asDiagonal(), fr * r0, opt);
  }
}

void AukfNmpcController::estimate(AukfNmpcState& st, const ControlInput& in) const {
  const double T = in.period;
  const int arm0 = nominal_.arm_v_offset(), q_shift = nominal_.arm_q_offset() - arm0;
  bool reset = false;
  if (!nominal_.fixed_base()) {
    auto& f = st.base_filter;
    const Eigen::Vector2d a = st.base_accel_applied;
    const Eigen::Matrix2d W = [&] {
      Eigen::Matrix2d m;
      m.col(0) = plant::wheel_rates(nominal_, 1.0, 0.0);
      m.col(1) = plant::wheel_rates(nominal_, 0.0, 1.0);
      return m;
    }();
    using F = AdaptiveUkf<7, 5>;
    auto process = [&](const F::VecX& x, F::VecX& y) {
      const UnicycleState s = x.head<5>();
      y.head<5>() = unicycle_step(s, a, x.tail<2>(), T);
      y.tail<2>() = x.tail<2>();
    };
    auto measure = [&](const F::VecX& x, F::VecZ& z) {
      z.head<3>() = x.head<3>();
      z.tail<2>() = W * x.segment<2>(3);
    };
    auto residual = [](const F::VecZ& z, const F::VecZ& zh, F::VecZ& e) {
      e = z - zh;
      e(2) = wrap_angle(e(2));
    };
    F::VecZ z;
    z << in.q(0), in.q(1), in.q(2), in.eta(0), in.eta(1);
    if (!f.predict(process) || !f.update(z, measure, residual)) reset = true;
  }
  for (int c = arm0; c < nominal_.nv() && !reset; ++c) {
    using F = AdaptiveUkf<3, 2>;
    const double a = st.accel_applied(c);
    auto process = [&](const F::VecX& x, F::VecX& y) {
      const double acc = a + x(2);
      y << x(0) + T * x(1) + 0.5 * T * T * acc, x(1) + T * acc, x(2);
    };
    auto measure = [](const F::VecX& x, F::VecZ& z) { z = x.head<2>(); };
    auto residual = [](const F::VecZ& z, const F::VecZ& zh, F::VecZ& e) { e = z - zh; };
    const F::VecZ z(in.q(c + q_shift), in.eta(c));
    auto& f = st.joint_filter[static_cast<size_t>(c)];
    if (!f.predict(process) || !f.update(z, measure, residual)) reset = true;
  }
  if (reset) {
    init_filters(st, in);
    ++st.filter_resets;
    ++st.numerical_fallbacks;
  }
}

void AukfNmpcController::control_law(ControllerState& base, const ControlInput& in,
                                     plant::VecV& tau) const {
  auto& st = static_cast<AukfNmpcState&>(base);
  const MpcSettings& s = settings_.mpc;
  const int nv = nominal_.nv();
  const int arm0 = nominal_.arm_v_offset(), q_shift = nominal_.arm_q_offset() - arm0;
  if (!st.initialised) {
    init_filters(st, in);
    st.initialised = true;
  } else {
    estimate(st, in);
  }
  // Estimated coordinates and velocities for the nominal model (wheel angles: measured).
  st.q_hat = in.q;
  bool fell_back = false;
  if (!nominal_.fixed_base()) {
    const auto& xb = st.base_filter.state();
    st.q_hat.head<3>() = xb.head<3>();
    st.eta_hat.head<2>() = plant::wheel_rates(nominal_, xb(3), xb(4));
    const UnicycleState s0 = xb.head<5>();
    const UnicycleNmpc::Result r =
        st.nmpc.solve(s0, xb.tail<2>(), in.base, s.gauss_newton_iterations, s.qp_max_iterations);
    if (!r.ok) {
      ++st.qp_failures;
      fell_back = true;
    }
    const Eigen::Vector2d a_base = r.first_input;
    st.accel.head<2>() = plant::wheel_rates(nominal_, a_base(0), a_base(1));
    const Eigen::Vector2d twist = r.first_state.segment<2>(3);
    set_wheel_command(nominal_, twist, in.base, in.q, in.period,
                      settings_.wheel_acceleration == WheelAccelerationReference::kFiniteDifference,
                      st.wheels);
    set_wheel_channels(st, in);
  }
  for (int c = arm0; c < nv; ++c) {
    const auto& xj = st.joint_filter[static_cast<size_t>(c)].state();
    st.q_hat(c + q_shift) = xj(0);
    st.eta_hat(c) = xj(1);
    const double d_hat = xj(2), a_max = s.max_joint_acceleration;
    VecMpcX x0(2);
    x0 << st.q_ref(c) - xj(0), st.qd_ref(c) - xj(1);
    VecMpcU lb(1), ub(1);  // w = a + d^ - qdd_ref with |a| <= a_max
    lb << -a_max + d_hat - st.qdd_ref(c);
    ub << a_max + d_hat - st.qdd_ref(c);
    MpcWarmStart& warm = st.arm_warm[static_cast<size_t>(c)];
    const BoxQpResult r = st.arm_mpc.solve(x0, lb, ub, s.qp_max_iterations, warm, st.qp);
    if (!r.ok()) {
      ++st.qp_failures;
      fell_back = true;
    }
    st.accel(c) = st.qdd_ref(c) + warm.inputs(0) - d_hat;
  }
  // Computed torque on the estimated state.
  if (settings_.friction_compensation) {
    plant::friction_torques(nominal_, st.eta_hat, st.friction_nominal);
  } else {
    st.friction_nominal.setZero();
  }
  const plant::MatV& M = plant::reduced_mass_matrix(nominal_, st.nominal_data, st.q_hat);
  const plant::VecV& h = plant::nonlinear_effects(nominal_, st.nominal_data, st.q_hat, st.eta_hat);
  tau.noalias() = M * st.accel;
  tau += h;
  tau += st.friction_nominal;
  // Lumped disturbance as a torque (diagnostic): Mbar_nom d^.
  st.rhs.setZero();
  if (!nominal_.fixed_base()) {
    const auto& xb = st.base_filter.state();
    st.rhs.head<2>() = plant::wheel_rates(nominal_, xb(5), xb(6));
  }
  for (int c = arm0; c < nv; ++c) st.rhs(c) = st.joint_filter[static_cast<size_t>(c)].state()(2);
  st.compensation.noalias() = M * st.rhs;
  if (!tau.allFinite()) {
    tau = st.tau_prev;
    fell_back = true;
  }
  if (fell_back) ++st.numerical_fallbacks;
  st.tau_prev = tau;
  // Acceleration the nominal model gives for the saturated torque: the filters' next input.
  plant::saturate(nominal_, tau, st.tau_sat);
  st.rhs = st.tau_sat - h - st.friction_nominal;
  st.llt.compute(M);
  st.accel_applied = st.llt.solve(st.rhs);
  if (!st.accel_applied.allFinite()) st.accel_applied = st.accel;
  if (!nominal_.fixed_base()) {
    st.base_accel_applied = plant::base_twist(nominal_, st.accel_applied(0), st.accel_applied(1));
  }
}

}  // namespace controllers
