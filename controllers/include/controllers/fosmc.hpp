// Fractional-order sliding mode controller (FOSMC) with optional RBF compensation: the seed's
// controller (section 3.1, eq. 1-5, Figure 3, Table 1). Type name "fosmc"; with
// settings.rbf.enabled it is the RBF-FOSMC, and tuned by PSO the PSO-RBF-FOSMC.
//
// Per channel c (wheels R, L and arm joints; see controller.hpp), with the measured error
// e = q_ref - q and rate e_dot = qd_ref - eta, order 0 < alpha <= 1, and every fractional
// term evaluated by a FractionalOperator (sum of exponentials by default, or GL or Oustaloup):
//
//   Caputo derivative (seed eq. 1 with n = 1):  D^alpha e = I^(1-alpha) e_dot,
//     computed as the operator of order alpha - 1 (a fractional integral, no Caputo
//     correction needed for a negative order) applied to the measured e_dot. For alpha = 1
//     the operator has order 0 and returns e_dot exactly.
//
//   Sliding surface (default, SlidingSurface::kFractionalIntegral):
//     s = e_dot + lambda D^(alpha-1) e,             D^(alpha-1) = I^(1-alpha)
//   so that s_dot = e_ddot + lambda D^alpha e. On s = 0, applying D^(1-alpha) gives
//   D^(2-alpha) e = -lambda e: the error obeys the fractional first-order law of seed eq. 2
//   in the order 2 - alpha in [1, 1.9] (Mittag-Leffler decay; alpha = 1: e_dot = -lambda e).
//
//   Seed form (SlidingSurface::kSeed):  s = e_dot + lambda D^alpha e.
//   Then s_dot = e_ddot + lambda RL-D^alpha e_dot (d/dt I^(1-alpha) = RL D^alpha), so a
//   fourth operator, the Riemann-Liouville derivative of order alpha of e_dot, is needed. On
//   s = 0 the error obeys D^1 e + lambda D^alpha e = 0, a two-term relaxation law; note that
//   for alpha = 1 this degenerates to (1 + lambda) e_dot = 0 (no position feedback), which is
//   why it is not the default.
//
//   Fractional reaching law (seed eq. 3):  D^alpha s = -k switch(s), i.e.
//     s_dot = -D^(1-alpha) (k switch(s)),
//   with D^(1-alpha) the RIEMANN-LIOUVILLE derivative (operator of order 1 - alpha without
//   Caputo correction). A Caputo derivative of the piecewise-constant k sgn(s) would be zero
//   between sign changes, which would switch the reaching action off; the RL derivative of a
//   constant is k t^(alpha-1) / Gamma(alpha), a decaying but non-zero drive. With GL short
//   memory of L samples this decay stops at about k (L T)^(alpha-1) / Gamma(alpha).
//   switch(s) = sgn(s), sat(s / phi) or tanh(s / phi) (settings.switching; phi tunable).
//
//   Integral action (settings.integral_action, arm joints only; not in the seed):
//     z_c = integral of s_c (rad), clamped so that |Mbar_nom,cc ki z_c| <= torque limit,
//   adds ki z_c to a_c below, so that s_dot = -D^(1-alpha)(k switch(s)) - ki z. A constant
//   matched torque d then settles at ki z = d / Mbar_cc with s = 0, whatever alpha, also when d
//   exceeds what the saturating switching term can give (Mbar_cc k). The wheel channels have
//   none: the outer loop's pose feedback already integrates their rate references.
//
//   Desired acceleration and equivalent control on the NOMINAL model:
//     a_c = qdd_ref,c + lambda D^alpha e_c + D^(1-alpha)(k_eff,c switch(s_c)) [+ ki z_c]
//     tau = Mbar_nom(q) a + h_nom(q, eta) [+ friction_nom(eta)] + f_hat
//   so that, on the nominal plant, s_dot = -D^(1-alpha)(k switch(s)) [- ki z] exactly (up to
//   the discretisation and the zero-order hold).
//
//   RBF compensator (settings.rbf, rbf_network.hpp, seed Table 1: 5 hidden nodes, learning rate
//   0.01):
//     x_c = [e_c, e_dot_c] / input_scale (default) or s_c / input_scale (the seed's 1-5-1),
//     f_hat_c = Mbar_nom,cc(q) output_scale W_c' h(x_c),   W_c <- W_c + learning_rate h(x_c) s_c /
//     input_scale
//   with sigma-modification (leakage) and the projection ||W_c|| <= weight_norm_bound, which
//   bounds |f_hat_c| by RbfOptions::max_compensation(Mbar_cc). f_hat is added to the torque; with
//   rbf.scales_switching_gain it instead raises the switching gain, k_eff = k + |f_hat| / Mbar_cc
//   (the seed's "dynamically adjusts switching gain"). Initial weights may be pre-fitted by
//   least squares (tuner/rbf_fit) and passed in Params::rbf.
//
// Lyapunov argument (seed eq. 4-5), in our notation: take V = s^2 / 2 per channel, so
// V_dot = s s_dot. On the nominal plant with no disturbance the control gives
// s_dot = -D^(1-alpha)(k switch(s)). For alpha = 1 this is V_dot = -k |s| switch-sign < 0 off
// s = 0 (finite-time reaching for sgn; convergence into the boundary layer |s| <= phi for
// sat/tanh). For alpha < 1 the seed's eq. 5 states sgn(V_dot) = sgn(s) sgn(D^(1-alpha) D^alpha s)
// = -1, i.e. it uses that the RL derivative of k sgn(s) keeps the sign of s while s keeps its
// sign. That holds while s has not changed sign for a while (the RL derivative of a constant
// is positive), but the derivative of a signal that just switched carries the memory of the
// old sign, so sgn(D^(1-alpha) sgn(s)) = sgn(s) is not guaranteed right after a switch: the
// argument is heuristic, not a proof; a rigorous one needs fractional Lyapunov tools
// (e.g. Aguila-Camacho's inequality D^alpha (s^2/2) <= s D^alpha s). A matched disturbance d
// (torque) enters as s_dot = ... + (Mbar^-1 d)_c; reaching needs the (decaying) fractional
// drive to dominate it, which is what the RBF term (f_hat -> d) and the gain adaptation help.
// Limits: the argument is per channel and ignores the coupling through Mbar^-1 of the
// unmodelled terms, the zero-order hold and the saturation of the actuators.
//
// Parameters (ParamInfo, in this order; wheel entries only for mobile models):
//   alpha, lambda_wheel, k_wheel, lambda_arm, k_arm, phi, ki_arm (with integral_action),
//   k_x, k_y, k_th.
// Thread safety: as every Controller (immutable; state per rollout). No allocation in compute.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "controllers/controller.hpp"
#include "controllers/fractional.hpp"
#include "controllers/rbf_network.hpp"

namespace controllers {

/// Per-channel memory of the FOSMC.
struct FosmcChannel {
  /// Copies the (history-free) operators: a state builds each distinct operator once and
  /// hands it to every channel (building a sum-of-exponentials kernel costs a fit).
  FosmcChannel(const FractionalOperator& integral, const FractionalOperator& caputo,
               const FractionalOperator& reach)
      : integral_e(integral), caputo_e(caputo), reaching(reach) {}
  FractionalOperator integral_e;                ///< D^(alpha-1) e (default surface)
  FractionalOperator caputo_e;                  ///< D^alpha e = I^(1-alpha) e_dot
  FractionalOperator reaching;                  ///< RL D^(1-alpha) of k switch(s)
  std::optional<FractionalOperator> rl_e_rate;  ///< RL D^alpha e_dot (seed surface only)
  RbfParams rbf_params;
  RbfState rbf;
  double caputo_e_value = 0.0;  ///< D^alpha e of the last step
  double reaching_value = 0.0;  ///< D^(1-alpha)(k switch(s)) of the last step
  double integral_s = 0.0;      ///< z = integral of s (rad), the integral action's state
};

struct FosmcState : ControllerState {
  using ControllerState::ControllerState;
  std::vector<FosmcChannel> channels;
  plant::VecV accel;   ///< a_c of the last step (nv)
  plant::VecV tau_eq;  ///< scratch (nv)
};

class FosmcController final : public Controller {
 public:
  FosmcController(const plant::Model& nominal, const ControllerSettings& settings);

  /// The RBF settings handed to the network (gamma = learning_rate / control_period).
  RbfSettings rbf_settings() const;
  /// Default network of a channel (uniform centres on [-span, span], zero weights).
  RbfParams default_rbf_params() const;

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;
  bool check_params(const Params& p, std::string* why) const override;

 private:
  double integral_reaching(FosmcChannel& ch, double s, double ki, double inertia,
                           double torque_limit) const;

  int idx_alpha_, idx_lambda_wheel_ = -1, idx_k_wheel_ = -1, idx_lambda_arm_, idx_k_arm_, idx_phi_;
  int idx_ki_arm_ = -1;
};

}  // namespace controllers
