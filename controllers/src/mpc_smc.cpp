// "mpc_smc" (predictive.hpp has the equations).
#include <cmath>

#include "controllers/predictive.hpp"
#include "plant/dynamics.hpp"

namespace controllers {

void build_joint_mpc(double q_rate, double r, int horizon, double step, LinearMpc& mpc) {
  MatMpcA A(2, 2);
  A << 1.0, step, 0.0, 1.0;
  MatMpcB B(2, 1);
  B << -0.5 * step * step, -step;
  VecMpcX q(2);
  q << 1.0, q_rate;
  VecMpcU rr(1);
  rr << r;
  mpc.build(A, B, q, rr, horizon);
}

namespace {

/// Linearised unicycle posture-error model about (v_r, w_r), second-order discretisation.
void build_base_mpc(double v_r, double w_r, const std::vector<double>& v, int i_lat, int i_head,
                    int i_rv, int i_rw, const MpcSettings& s, LinearMpc& mpc) {
  MatMpcA Ac = MatMpcA::Zero(3, 3);
  Ac(0, 1) = w_r;
  Ac(1, 0) = -w_r;
  Ac(1, 2) = v_r;
  MatMpcB Bc = MatMpcB::Zero(3, 2);
  Bc(0, 0) = -1.0;
  Bc(2, 1) = -1.0;
  const double h = s.step;
  const MatMpcA A = MatMpcA::Identity(3, 3) + h * Ac + 0.5 * h * h * Ac * Ac;
  const MatMpcB B = h * Bc + 0.5 * h * h * Ac * Bc;
  VecMpcX q(3);
  q << 1.0, v[static_cast<size_t>(i_lat)], v[static_cast<size_t>(i_head)];
  VecMpcU r(2);
  r << v[static_cast<size_t>(i_rv)], v[static_cast<size_t>(i_rw)];
  mpc.build(A, B, q, r, s.horizon);
}

}  // namespace

MpcSmcController::MpcSmcController(const plant::Model& nominal, const ControllerSettings& settings)
    : Controller("mpc_smc", nominal, settings) {
  if (!nominal.fixed_base()) {
    idx_q_lat_ = add_parameter({"mpc_q_lateral", "-",
                                "base MPC weight of the lateral error (along-track weight 1)", 1.0,
                                1e-3, 1e3, true});
    idx_q_head_ = add_parameter({"mpc_q_heading", "m^2/rad^2",
                                 "base MPC weight of the heading error", 0.1, 1e-4, 1e2, true});
    idx_r_v_ = add_parameter(
        {"mpc_r_speed", "s^2", "base MPC weight of the speed correction", 0.02, 1e-5, 10.0, true});
    idx_r_w_ =
        add_parameter({"mpc_r_yaw_rate", "m^2 s^2/rad^2",
                       "base MPC weight of the yaw-rate correction", 0.01, 1e-5, 10.0, true});
  }
  idx_q_rate_arm_ =
      add_parameter({"mpc_q_rate_arm", "s^2", "arm MPC weight of the error rate (error weight 1)",
                     1e-3, 1e-6, 1.0, true});
  idx_r_arm_ = add_parameter({"mpc_r_arm", "s^4", "arm MPC weight of the acceleration correction",
                              1e-5, 1e-9, 1e-1, true});
  if (!nominal.fixed_base()) {
    idx_lambda_wheel_ = add_parameter(
        {"lambda_wheel", "1/s", "sliding-surface gain, wheels", 10.0, 0.1, 500.0, true});
    idx_k_wheel_ =
        add_parameter({"k_wheel", "rad/s^2", "switching gain, wheels", 10.0, 0.01, 1000.0, true});
  }
  idx_k_arm_ = add_parameter(
      {"k_arm", "rad/s^2", "integral-sliding-mode gain, arm joints", 200.0, 0.01, 1000.0, true});
  idx_phi_ = add_parameter(
      {"phi", "rad/s", "boundary-layer width of sat/tanh switching", 1.0, 1e-4, 100.0, true});
}

std::unique_ptr<ControllerState> MpcSmcController::create_state(const Params& p) const {
  auto st = std::make_unique<MpcSmcState>(nominal_);
  const int nv = nominal_.nv();
  st->accel = st->integral_velocity = st->tau_prev = plant::VecV::Zero(nv);
  const auto& v = p.values;
  const MpcSettings& s = settings_.mpc;
  build_joint_mpc(v[static_cast<size_t>(idx_q_rate_arm_)], v[static_cast<size_t>(idx_r_arm_)],
                  s.horizon, s.step, st->arm_mpc);
  if (!nominal_.fixed_base()) {
    build_base_mpc(0.0, 0.0, v, idx_q_lat_, idx_q_head_, idx_r_v_, idx_r_w_, s, st->base_mpc);
  }
  return st;
}

void MpcSmcController::base_outer_loop(MpcSmcState& st, const ControlInput& in) const {
  const MpcSettings& s = settings_.mpc;
  const double v_r = in.base.speed, w_r = in.base.yaw_rate;
  if (v_r != st.cached_v_r || w_r != st.cached_w_r) {
    build_base_mpc(v_r, w_r, st.values, idx_q_lat_, idx_q_head_, idx_r_v_, idx_r_w_, s,
                   st.base_mpc);
    st.cached_v_r = v_r;
    st.cached_w_r = w_r;
  }
  const PostureError e = posture_error(in.base, in.q(0), in.q(1), in.q(2));
  VecMpcX x0(3);
  x0 << e.e_x, e.e_y, e.e_th;
  VecMpcU ub(2);
  ub << s.max_speed_correction, s.max_yaw_rate_correction;
  const BoxQpResult r = st.base_mpc.solve(x0, -ub, ub, s.qp_max_iterations, st.base_warm, st.qp);
  if (!r.ok()) {
    ++st.qp_failures;
    ++st.numerical_fallbacks;
  } else if (r.status == BoxQpStatus::kMaxIterations) {
    ++st.qp_iteration_limits;
  }
  const Eigen::Vector2d twist(v_r + st.base_warm.inputs(0), w_r + st.base_warm.inputs(1));
  set_wheel_command(nominal_, twist, in.base, in.q, in.period,
                    settings_.wheel_acceleration == WheelAccelerationReference::kFiniteDifference,
                    st.wheels);
  set_wheel_channels(st, in);
}

void MpcSmcController::control_law(ControllerState& base, const ControlInput& in,
                                   plant::VecV& tau) const {
  auto& st = static_cast<MpcSmcState&>(base);
  const auto& v = st.values;
  const MpcSettings& s = settings_.mpc;
  const int nv = nominal_.nv();
  const int arm0 = nominal_.arm_v_offset();
  if (!st.initialised) {
    st.integral_velocity = in.eta;  // z(0) = eta(0): s(0) = 0
    st.initialised = true;
  }
  if (!nominal_.fixed_base()) base_outer_loop(st, in);
  const double phi = v[static_cast<size_t>(idx_phi_)];
  VecMpcU ub(1);
  ub << s.max_joint_acceleration;
  for (int c = 0; c < nv; ++c) {
    if (c < arm0) {  // wheel: sliding mode on the MPC's wheel references
      const double lambda = v[static_cast<size_t>(idx_lambda_wheel_)];
      const double k = v[static_cast<size_t>(idx_k_wheel_)];
      const double sv = st.error_rate(c) + lambda * st.error(c);
      st.sliding(c) = sv;
      st.accel(c) =
          st.qdd_ref(c) + lambda * st.error_rate(c) + k * switching(settings_.switching, sv, phi);
      continue;
    }
    VecMpcX x0(2);
    x0 << st.error(c), st.error_rate(c);
    MpcWarmStart& warm = st.arm_warm[static_cast<size_t>(c)];
    const BoxQpResult r = st.arm_mpc.solve(x0, -ub, ub, s.qp_max_iterations, warm, st.qp);
    if (!r.ok()) {
      ++st.qp_failures;
      ++st.numerical_fallbacks;
    } else if (r.status == BoxQpStatus::kMaxIterations) {
      ++st.qp_iteration_limits;
    }
    const double a_mpc = st.qdd_ref(c) + warm.inputs(0);
    // Integral sliding mode: s = z - eta with z_dot = a_mpc.
    const double sv = st.integral_velocity(c) - in.eta(c);
    st.sliding(c) = sv;
    st.accel(c) =
        a_mpc + v[static_cast<size_t>(idx_k_arm_)] * switching(settings_.switching, sv, phi);
    st.integral_velocity(c) += in.period * a_mpc;
  }
  nominal_inverse_dynamics(st, in, st.accel, tau);
  if (!tau.allFinite()) {
    tau = st.tau_prev;
    ++st.numerical_fallbacks;
  }
  st.tau_prev = tau;
}

}  // namespace controllers
