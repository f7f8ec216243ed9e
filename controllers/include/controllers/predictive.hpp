// The seed's predictive comparison systems (section 4.2, Table 2: "MPC-SMC" and "AUKF-NMPC").
// The seed names them and reports their errors but gives no equation, horizon, cost or solver;
// everything below is our choice, documented in docs/controllers.md ("what the seed leaves
// unspecified"). Channels, errors and the nominal model as in controller.hpp; both controllers
// replace the Kanayama outer loop of the base by their own predictive outer loop.
//
// Notation: T control period, Tp prediction step, N horizon (settings.mpc), e = q_ref - q,
// e_dot = qd_ref - eta. Weights are relative to a unit weight on the first state of each
// model (along-track error 1/m^2, joint error 1/rad^2): only ratios change the minimiser.
//
// ---- "mpc_smc": linear MPC outer loops + sliding-mode inner loop ---------------------------
// Base (mobile models): linear MPC on the unicycle posture-error model (Kanayama's error,
// kanayama.hpp) linearised about the reference (v_r, w_r) at the current sample:
//   x = [e_x, e_y, e_th],  u = [v - v_r, w - w_r],
//   x_dot = Ac x + Bc u,  Ac = [0 w_r 0; -w_r 0 v_r; 0 0 0],  Bc = [-1 0; 0 0; 0 -1],
//   discretised over Tp to second order (A = I + Tp Ac + Tp^2 Ac^2 / 2, B = Tp Bc +
//   Tp^2 Ac Bc / 2), cost sum_{k=1..N} e_x^2 + q_lat e_y^2 + q_head e_th^2 +
//   sum_{k=0..N-1} r_v u_1^2 + r_w u_2^2, bounds |u_1| <= max_speed_correction,
//   |u_2| <= max_yaw_rate_correction. The condensed QP (box_qp.hpp) is rebuilt only when
//   (v_r, w_r) change. The first input gives (v, w) = (v_r + u_1, w_r + u_2) -> wheel rate and
//   angle references (set_wheel_command, kanayama.hpp).
// Arm: per joint, linear MPC on the error double integrator (exact discretisation)
//   x = [e, e_dot], input w (acceleration correction), e_ddot = -w:
//   A = [1 Tp; 0 1], B = [-Tp^2/2; -Tp], cost sum e^2 + q_rate e_dot^2 + r_arm w^2,
//   |w| <= max_joint_acceleration, giving a_mpc = qdd_ref + w_0.
// Inner loop (sliding mode, equivalent control from the nominal model + switching term with a
// boundary layer, settings.switching and phi):
//   wheels: the "smc" law on the wheel references, s = e_dot + lambda_wheel e,
//           a = qdd_ref + lambda_wheel e_dot + k_wheel switch(s);
//   arm:    integral sliding mode on the MPC acceleration (Rubagotti, Raimondo, Ferrara &
//           Magni 2011, IEEE TAC 56(3), "Robust MPC with integral sliding mode in
//           continuous-time sampled-data nonlinear systems"): z_dot = a_mpc, z(0) = eta(0),
//           s = z - eta, a = a_mpc + k_arm switch(s): s_dot = -k_arm switch(s) - d for a matched
//           disturbance d, so the joint behaves as the nominal double integrator the MPC plans
//           with (no reaching phase: s(0) = 0).
//   tau = Mbar_nom(q) a + h_nom(q, eta) + friction_nom(eta).
// Params (mobile): mpc_q_lateral, mpc_q_heading, mpc_r_speed, mpc_r_yaw_rate, mpc_q_rate_arm,
// mpc_r_arm, lambda_wheel, k_wheel, k_arm, phi (fixed base: the arm ones and k_arm, phi).
//
// ---- "aukf_nmpc": adaptive UKF + nonlinear MPC --------------------------------------------
// Reduced model: the computed torque tau = Mbar_nom(q^) a + h_nom(q^, eta^) + friction_nom
// turns the robot into a unicycle with acceleration inputs (a_v, a_w) and joint double
// integrators (a_i), each with a lumped disturbance acceleration d (everything the nominal
// model does not explain: payload, wind, surface, mass errors).
// Estimator (ukf.hpp), block-diagonal (the nominal computed torque decouples base and arm):
//   base AUKF, x = [x, y, phi, v, w, d_v, d_w], z = [x, y, phi, wheel rate R, wheel rate L],
//     process: the RK2 unicycle step below over T with the applied (saturation-aware) nominal
//     acceleration of the last step plus d; d a random walk;
//   per joint AUKF, x = [q, q_dot, d], z = [q, q_dot], q_ddot = a + d (linear: the UKF equals
//     a Kalman filter here).
//   Q = diag(1e-12, .., (sigma T)^2 on velocities, sigma^2 T on d) with sigma = the tuned
//   disturbance_rate_base / disturbance_rate_arm; R adapted by Sage-Husa from
//   settings.aukf's initial guesses.
// NMPC of the base: single shooting on the unicycle with the estimated d held constant,
//   s = [x, y, phi, v, w], u_k = [a_v, a_w] piecewise constant over Tp, RK2 (midpoint) steps:
//     v_m = v + Tp/2 (a_v + d_v), w_m = w + Tp/2 (a_w + d_w), phi_m = phi + Tp/2 w,
//     x+ = x + Tp v_m cos(phi_m), y+ = y + Tp v_m sin(phi_m), phi+ = phi + Tp w_m,
//     v+ = v + Tp (a_v + d_v), w+ = w + Tp (a_w + d_w);
//   reference predicted by the same step from the current reference sample with its own
//   (speed_dot, yaw_rate_dot) (exact for straight lines and circles at constant speed);
//   cost sum_{k=1..N} e_along^2 + q_lat e_lat^2 + q_head e_th^2 + q_v (v - v_r)^2 +
//   q_w (w - w_r)^2 (errors in the reference frame) + sum_k r_a (a_v - v_r_dot)^2 +
//   r_alpha (a_w - w_r_dot)^2; bounds |a_v| <= max_base_acceleration, |a_w| <=
//   max_base_angular_acceleration. Solved by `gauss_newton_iterations` Gauss-Newton steps,
//   each a box-constrained QP (box_qp.hpp) on the exact Jacobian (forward sensitivities),
//   warm-started from the previous solution shifted by one step; the first input is applied.
// Arm: the reduced joint model is linear, so its NMPC is the linear MPC above on [e, e_dot]
//   with e_ddot = qdd_ref - (a + d^) and |a| <= max_joint_acceleration.
// Params (mobile): nmpc_q_lateral, nmpc_q_heading, nmpc_q_speed, nmpc_q_yaw_rate,
// nmpc_r_accel, nmpc_r_angular_accel, nmpc_q_rate_arm, nmpc_r_arm, disturbance_rate_base,
// disturbance_rate_arm (fixed base: the arm ones).
//
// Failure is data: a failed QP / Gauss-Newton step keeps the previous inputs shifted, a failed
// filter step re-initialises that filter from the measurement, a non-finite torque repeats the
// previous one; each such step counts in ControllerState::numerical_fallbacks.
// Cost per step: fixed by N, the QP iteration limit and the Gauss-Newton iterations
// (docs/controllers.md has the measured figures). No allocation in compute(): every buffer is
// fixed-capacity and lives in the state. Thread safety: as every Controller.
#pragma once

#include <array>

#include "controllers/box_qp.hpp"
#include "controllers/controller.hpp"
#include "controllers/ukf.hpp"

namespace controllers {

// ------------------------------------------------------------------------------ mpc_smc ----

struct MpcSmcState : ControllerState {
  using ControllerState::ControllerState;
  LinearMpc base_mpc, arm_mpc;
  double cached_v_r = 0.0, cached_w_r = 0.0;
  MpcWarmStart base_warm;
  std::array<MpcWarmStart, plant::kMaxV> arm_warm{};
  BoxQpWorkspace qp;
  plant::VecV accel, integral_velocity, tau_prev;  ///< a (nv), z of the arm ISM, last tau
  bool initialised = false;
  long qp_failures = 0, qp_iteration_limits = 0;
};

class MpcSmcController final : public Controller {
 public:
  MpcSmcController(const plant::Model& nominal, const ControllerSettings& settings);

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;

 private:
  void base_outer_loop(MpcSmcState& st, const ControlInput& in) const;
  int idx_q_lat_ = -1, idx_q_head_ = -1, idx_r_v_ = -1, idx_r_w_ = -1, idx_lambda_wheel_ = -1,
      idx_k_wheel_ = -1, idx_q_rate_arm_, idx_r_arm_, idx_k_arm_, idx_phi_;
};

// ------------------------------------------------------------------------ unicycle NMPC ----

/// State of the unicycle model: [x (m), y (m), phi (rad), v (m/s), w (rad/s)].
using UnicycleState = Eigen::Matrix<double, 5, 1>;

/// One RK2 step of the unicycle (file comment) over h with input accelerations a = (a_v, a_w)
/// and disturbance d (m/s^2, rad/s^2). A (5x5) and B (5x2), when not null, receive the exact
/// Jacobians of the step with respect to the state and to a.
UnicycleState unicycle_step(const UnicycleState& s, const Eigen::Vector2d& a,
                            const Eigen::Vector2d& d, double h,
                            Eigen::Matrix<double, 5, 5>* A = nullptr,
                            Eigen::Matrix<double, 5, 2>* B = nullptr);

/// Single-shooting Gauss-Newton NMPC of the base (file comment). Fixed capacity, no allocation.
class UnicycleNmpc {
 public:
  struct Weights {
    double q_lateral = 1, q_heading = 0.1, q_speed = 0.1, q_yaw_rate = 0.01;
    double r_accel = 1e-3, r_angular_accel = 1e-4;
  };
  struct Result {
    Eigen::Vector2d first_input = Eigen::Vector2d::Zero();  ///< (a_v, a_w) to apply
    UnicycleState first_state = UnicycleState::Zero();      ///< predicted state after Tp
    double cost = 0.0;                                      ///< cost at the returned inputs
    double initial_cost = 0.0;  ///< cost at the warm start (before the iterations)
    bool ok = true;             ///< false: a step failed, the warm start was kept
    int qp_iterations = 0;
  };

  void configure(const Weights& w, int horizon, double step, double max_accel,
                 double max_angular_accel);
  /// One solve from state s0 with disturbance d for the reference sample `ref`; warm-started
  /// from the previous solution shifted by one step.
  Result solve(const UnicycleState& s0, const Eigen::Vector2d& d,
               const plant::BaseReferenceSample& ref, int iterations, int qp_max_iterations);
  /// Cost of the input sequence U (2N) from s0 (the quantity the iterations decrease).
  double cost(const UnicycleState& s0, const Eigen::Vector2d& d, const VecQp& U);
  const VecQp& inputs() const { return U_; }
  void reset() { warm_ = false; }

 private:
  void predict_reference(const plant::BaseReferenceSample& ref);
  /// Residual of prediction step k (1..N) and its Jacobian with respect to the state.
  void residual(int k, const UnicycleState& s, Eigen::Matrix<double, 5, 1>& r,
                Eigen::Matrix<double, 5, 5>* D) const;

  Weights w_{};
  int N_ = 0;
  double Tp_ = 0.0, a_max_ = 0.0, alpha_max_ = 0.0;
  bool warm_ = false;
  VecQp U_, U_ref_, lb_, ub_, g_, step_;
  MatQp H_;
  WorkingSet set_{};
  BoxQpWorkspace qp_;
  std::array<UnicycleState, kMaxMpcHorizon + 1> ref_{};
  Eigen::Matrix<double, 5, kMaxQpVars> S_;  // sensitivity dX_k / dU
  Eigen::Matrix<double, 5, kMaxQpVars> J_;
};

// ---------------------------------------------------------------------------- aukf_nmpc ----

struct AukfNmpcState : ControllerState {
  using ControllerState::ControllerState;
  AdaptiveUkf<7, 5> base_filter;
  std::array<AdaptiveUkf<3, 2>, plant::kMaxV> joint_filter{};
  UnicycleNmpc nmpc;
  LinearMpc arm_mpc;
  std::array<MpcWarmStart, plant::kMaxV> arm_warm{};
  BoxQpWorkspace qp;
  Eigen::Vector2d base_accel_applied = Eigen::Vector2d::Zero();  ///< (a_v, a_w) of last step
  plant::VecV accel, accel_applied, tau_prev, tau_sat, rhs;
  plant::VecQ q_hat;    ///< estimated coordinates (wheel angles: measured)
  plant::VecV eta_hat;  ///< estimated velocities
  Eigen::LLT<plant::MatV> llt;
  bool initialised = false;
  long filter_resets = 0, qp_failures = 0;
};

class AukfNmpcController final : public Controller {
 public:
  AukfNmpcController(const plant::Model& nominal, const ControllerSettings& settings);

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;

 private:
  void init_filters(AukfNmpcState& st, const ControlInput& in) const;
  void estimate(AukfNmpcState& st, const ControlInput& in) const;
  int idx_q_lat_ = -1, idx_q_head_ = -1, idx_q_v_ = -1, idx_q_w_ = -1, idx_r_a_ = -1,
      idx_r_alpha_ = -1, idx_sigma_base_ = -1, idx_q_rate_arm_, idx_r_arm_, idx_sigma_arm_;
};

/// The arm MPC model of both controllers: error double integrator [e, e_dot] with input w
/// (e_ddot = -w), exact discretisation over Tp, cost e^2 + q_rate e_dot^2 + r w^2.
void build_joint_mpc(double q_rate, double r, int horizon, double step, LinearMpc& mpc);

}  // namespace controllers
