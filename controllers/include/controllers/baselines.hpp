// Baseline controllers, each behind the same Controller interface and parameter description
// (controller.hpp), so that any optimizer tunes them with no type-specific code. The seed's
// comparisons (section 4.1: NDOBC and Fuzzy PID) plus the usual references.
//
// Channels, errors and the Kanayama outer loop as in controller.hpp (e = q_ref - q,
// e_dot = qd_ref - eta, measured). Every model-based term uses the NOMINAL model; "friction"
// below is the nominal friction torque, added when settings.friction_compensation.
// Parameters of the wheel channels ("*_wheel") exist only for mobile models; k_x, k_y, k_th
// (Kanayama) come last for mobile models.
//
// "smc" (integer-order sliding mode, independent of fosmc.cpp):
//   s = e_dot + lambda e,  s_dot = -k switch(s)  =>  a = qdd_ref + lambda e_dot + k switch(s),
//   tau = Mbar_nom a + h_nom + friction. Params: lambda_wheel, k_wheel, lambda_arm, k_arm, phi.
//   FOSMC with alpha = 1 reduces to exactly this law (tested to machine precision).
//
// "pid": tau = Kp e + Ki I + Kd e_dot + feedforward (settings.pid_feedforward: none, gravity
//   h_nom(q, 0), or nominal Mbar_nom qdd_ref + h_nom(q, eta); + friction if enabled), with
//   I the integral of e (explicit Euler at the control period). Anti-windup: the integrator is
//   clamped to |I| <= integral_limit, and conditional integration freezes it while the
//   unsaturated command exceeds the channel's torque limit with the same sign as e.
//   Params: kp_wheel, ki_wheel, kd_wheel (N m/rad, N m/(rad s), N m s/rad), kp_arm, ki_arm,
//   kd_arm, integral_limit (rad s).
//   settings.pid_gains = kInertia: every channel's gains are multiplied by its nominal inertia
//   Mbar_nom,cc(q) at the measured configuration, tau_c = ff_c + Mbar_nom,cc (kp e + ki I +
//   kd e_dot); kp, ki, kd are then in 1/s^2, 1/s^3, 1/s (defaults 100, 50, 20 at the wheels
//   and 400, 200, 40 on the arm: ct_pd's, with ki = 0.5/s x kp as in the torque arm defaults), so
//   that one set of arm gains gives a shoulder and a wrist whose inertias differ a hundredfold
//   the same bandwidth (in torque units the shared gains that suit the shoulder put the wrist
//   at its delay limit). The anti-windup acts on the torque as above.
//
// "fuzzy_pid": the PID above with gains scheduled every step by a Mamdani-type fuzzy system:
//   inputs e_n = clamp(e / e_scale, -1, 1), ed_n = clamp(e_dot / edot_scale, -1, 1);
//   seven triangular sets NB NM NS ZO PS PM PB centred at -1, -2/3, ..., 1 (half-width 1/3,
//   a partition of unity; the outer sets saturate); rule (i, j) fires with mu_i(e_n) mu_j(ed_n)
//   (product); its consequent is the singleton table[i][j] / 3 in [-1, 1] (table entries -3..3
//   = NB..PB); centroid defuzzification u = sum w r / sum w. Gains:
//   Kp = Kp0 (1 + range_p u_p), Ki = Ki0 (1 + range_i u_i), Kd = Kd0 (1 + range_d u_d).
//   Default tables (rows e NB..PB, columns e_dot NB..PB; the classic tables of fuzzy
//   self-tuning PID, e.g. Liu Jinkun, "Advanced PID control and MATLAB simulation"):
//     dKp: PB PB PM PM PS ZO ZO / PB PB PM PS PS ZO NS / PM PM PM PS ZO NS NS /
//          PM PM PS ZO NS NM NM / PS PS ZO NS NS NM NM / PS ZO NS NM NM NM NB /
//          ZO ZO NM NM NM NB NB
//     dKi: NB NB NM NM NS ZO ZO / NB NB NM NS NS ZO ZO / NB NM NS NS ZO PS PS /
//          NM NM NS ZO PS PM PM / NM NS ZO PS PS PM PB / ZO ZO PS PS PM PB PB /
//          ZO ZO PS PM PM PB PB
//     dKd: PS NS NB NB NB NM PS / PS NS NB NM NM NS ZO / ZO NS NM NM NS NS ZO /
//          ZO NS NS NS NS NS ZO / ZO ZO ZO ZO ZO ZO ZO / PB NS PS PS PS PS PB /
//          PB PM PM PM PS PS PB
//   A neutral table (all ZO) gives u = 0 and reproduces "pid" exactly (tested).
//   Params: the PID ones, then fuzzy_e_scale (rad), fuzzy_edot_scale (rad/s), fuzzy_kp_range,
//   fuzzy_ki_range, fuzzy_kd_range (-).
//
// "ct_pd" (computed torque): tau = Mbar_nom (qdd_ref + Kp e + Kd e_dot) + h_nom + friction.
//   Params: kp_wheel (1/s^2), kd_wheel (1/s), kp_arm, kd_arm.
//
// "ndobc" (Chen, Ballance, Gawthrop & O'Reilly 2000, "A nonlinear disturbance observer for
//   robotic manipulators", IEEE TIE 47(4)), in the reduced coordinates. Plant believed as
//     Mbar(q) eta_dot + h(q, eta) + friction(eta) = tau + d,   d: lumped disturbance torque.
//   Observer with p(eta) = C eta and L = dp/deta Mbar^-1 = C Mbar(q)^-1:
//     d_hat = z + C eta,   z_dot = -L z + L (h + friction - tau - C eta),
//   which gives d_hat_dot = L (d - d_hat): for constant d the estimate converges exponentially
//   (the eigenvalues of C Mbar^-1 are real and positive for diagonal C > 0, being similar to
//   C^1/2 Mbar^-1 C^1/2). C = omega_obs diag(Mbar_nom(q_0)) is fixed at the first step, so the
//   observer bandwidth is about omega_obs on every channel near q_0. z is integrated by explicit
//   Euler at the control period with tau the command saturated at the nominal limits, and
//   starts at z = -C eta_0 (d_hat(0) = 0). Control: tau = tau_ct_pd - d_hat.
//   Params: the ct_pd ones, then omega_obs (1/s).
//
// "none": tau = 0. "constant": tau = settings.constant_torque (nv, N m; empty = 0). No params.
//
// Thread safety: as every Controller. No allocation in compute().
#pragma once

#include <Eigen/Cholesky>
#include <array>

#include "controllers/controller.hpp"

namespace controllers {

class SmcController final : public Controller {
 public:
  SmcController(const plant::Model& nominal, const ControllerSettings& settings);

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;

 private:
  int idx_lambda_wheel_ = -1, idx_k_wheel_ = -1, idx_lambda_arm_, idx_k_arm_, idx_phi_;
};

/// Fuzzy rule table: 7x7 entries in -3..3 (NB..PB), row-major (row = e class).
using FuzzyTable = std::array<int, 49>;
/// The default tables documented above (0: dKp, 1: dKi, 2: dKd).
const FuzzyTable& default_fuzzy_table(int which);
/// Centroid of the fuzzy system for normalised inputs (see file comment); in [-1, 1].
double fuzzy_inference(const FuzzyTable& table, double e_n, double ed_n);

struct PidState : ControllerState {
  using ControllerState::ControllerState;
  plant::VecV integral;    ///< I per channel, rad s
  plant::VecV kp, ki, kd;  ///< torque gains used in the last step (fuzzy-scheduled, inertia-scaled)
};

/// "pid" (fuzzy = false) and "fuzzy_pid" (fuzzy = true).
class PidController final : public Controller {
 public:
  PidController(const plant::Model& nominal, const ControllerSettings& settings, bool fuzzy);

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;

 private:
  bool fuzzy_;
  int idx_kp_wheel_ = -1, idx_ki_wheel_ = -1, idx_kd_wheel_ = -1, idx_kp_arm_, idx_ki_arm_,
      idx_kd_arm_, idx_ilimit_;
  int idx_e_scale_ = -1, idx_ed_scale_ = -1, idx_rp_ = -1, idx_ri_ = -1, idx_rd_ = -1;
  std::array<FuzzyTable, 3> tables_{};
};

class CtPdController : public Controller {
 public:
  CtPdController(const plant::Model& nominal, const ControllerSettings& settings);

 protected:
  CtPdController(std::string type, const plant::Model& nominal, const ControllerSettings& settings);
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;
  /// a = qdd_ref + Kp e + Kd e_dot into accel.
  void pd_acceleration(const ControllerState& state, plant::VecV& accel) const;

  int idx_kp_wheel_ = -1, idx_kd_wheel_ = -1, idx_kp_arm_, idx_kd_arm_;
};

struct NdobState : ControllerState {
  using ControllerState::ControllerState;
  plant::VecV accel, z, c_gain, rhs, tau_sat;
  Eigen::LLT<plant::MatV> llt;
  bool initialised = false;
};

class NdobController final : public CtPdController {
 public:
  NdobController(const plant::Model& nominal, const ControllerSettings& settings);

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;

 private:
  int idx_omega_obs_;
};

/// "none" (zero = true) and "constant".
class ConstantController final : public Controller {
 public:
  ConstantController(const plant::Model& nominal, const ControllerSettings& settings, bool zero);

 protected:
  std::unique_ptr<ControllerState> create_state(const Params& p) const override;
  void control_law(ControllerState& state, const ControlInput& in, plant::VecV& tau) const override;

 private:
  plant::VecV torque_;
};

}  // namespace controllers
