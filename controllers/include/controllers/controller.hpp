// The controller interface every tuner component sees (DESIGN.md "controllers/").
//
// A controller is split like Pinocchio's Model/Data (STYLE.md principle 2):
//   * `Controller`: immutable. Type name, the NOMINAL plant::Model it believes in (nominal
//     masses, no payload, nominal friction; never the true plant), settings (structure, not
//     tuned) and the parameter description (what an optimizer may tune). Shared read-only by
//     any number of threads.
//   * `Params`: the tuned numbers, a flat vector in the order of parameters(), plus optional
//     per-channel RBF network constants (pre-fitted weights). What a gain file stores.
//   * `ControllerState`: everything one rollout mutates (fractional histories, adapted weights,
//     integrators, the wheel references of the kinematic outer loop, nominal-model scratch).
//     Built once per rollout by make_state() (allocates); compute() never allocates.
//
// Channels: one per input of the nominal model (nv): for a mobile model [wheel R, wheel L,
// joint 1 .. n], for a fixed base [joint 1 .. n]. Every channel is a position channel:
// e = q_ref - q (rad), e_dot = qd_ref - eta (rad/s). The arm references come with the input
// (plant::ArmJointReference); the wheel references are produced inside the controller by the
// Kanayama outer loop (kanayama.hpp) from the base reference sample, so that every controller
// closes the same outer loop and tunes its gains k_x, k_y, k_th as ordinary parameters.
//
// Timing: compute() is called at the fixed control period (ControlInput::period, s); the
// torque is held by the caller (zero-order hold) and saturated by the plant.
// Units: SI throughout (m, rad, s, N m). Sizes: q is nominal_model().nq(), eta and every
// channel vector nominal_model().nv(); sizes are checked by make_state()/compute() with
// "expected N, got M" messages.
// Thread safety: a Controller is immutable and may be shared; a ControllerState belongs to one
// rollout at a time.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "controllers/fractional.hpp"
#include "controllers/kanayama.hpp"
#include "controllers/rbf_network.hpp"
#include "plant/data.hpp"
#include "plant/model.hpp"
#include "plant/reference.hpp"

namespace controllers {

/// Description of one tunable scalar (pagmo's get_bounds(), with names and units).
struct ParamInfo {
  std::string name;         ///< stable snake_case identifier, e.g. "lambda_arm"
  std::string unit;         ///< e.g. "1/s^alpha", "N m/rad", "-"
  std::string description;  ///< one line
  double default_value = 0.0;
  double lower = 0.0;      ///< inclusive; the default search box
  double upper = 0.0;      ///< inclusive; the default search box
  bool log_scale = false;  ///< search in log space (gains spanning decades); requires lower > 0
  /// A log-scaled gain that may also be 0, its term switched off (a PID's integral or
  /// derivative gain): searched in log space from lower > 0, accepted as a fixed value of 0.
  bool zero_allowed = false;
  /// The values the controller accepts (a job's bounds may widen the search box up to them): a
  /// log-scaled parameter (a gain or a weight) takes any finite value > 0 (>= 0 when
  /// zero_allowed), a linear one any in [lower, upper] (orders and fractions).
  bool admissible(double v) const {
    if (!std::isfinite(v)) return false;
    if (log_scale) return v > 0.0 || (zero_allowed && v == 0.0);
    return v >= lower && v <= upper;
  }
  /// The admissible range as text: "(0, inf)", "[0, inf)" or "[lower, upper]" (%g).
  std::string admissible_range() const;
};

/// Tuned numbers. `values` follows Controller::parameters(); `rbf` is empty (use the default
/// network of RbfOptions for every channel) or has one entry per channel (nv).
struct Params {
  std::vector<double> values;
  std::vector<RbfParams> rbf;
};

/// Switching function of the sliding-mode reaching laws (boundary-layer variants).
enum class SwitchingFunction {
  kSign,  ///< sgn(s)
  kSat,   ///< sat(s / phi) = clamp(s / phi, -1, 1)
  kTanh   ///< tanh(s / phi)
};
/// switch(s) per the function above; phi > 0 (same unit as s). sgn(0) = 0.
double switching(SwitchingFunction f, double s, double phi);
SwitchingFunction switching_function_from_string(const std::string& name);
std::string to_string(SwitchingFunction f);

/// Sliding surface of the FOSMC (fosmc.hpp has the maths).
enum class SlidingSurface {
  kFractionalIntegral,  ///< s = e_dot + lambda D^(alpha-1) e (default)
  kSeed                 ///< s = e_dot + lambda D^alpha e (seed section 3.1 form)
};

/// Input of the per-channel RBF network.
enum class RbfInput {
  kSlidingVariable,  ///< x = s / input_scale (1 input; seed Table 1's 1-5-1 network)
  kErrorAndRate      ///< x = [e, e_dot] / input_scale (2 inputs)
};

/// How the wheel acceleration reference is formed from the outer loop (kanayama.hpp).
enum class WheelAccelerationReference {
  kFeedforward,      ///< wheel_rates(speed_dot, yaw_rate_dot) of the reference (noise-free)
  kFiniteDifference  ///< (w_cmd,k - w_cmd,k-1) / period; 0 on the first step
};

/// Feedforward added to PID-type controllers.
enum class Feedforward {
  kNone,     ///< pure feedback
  kGravity,  ///< + h_nom(q, 0) (gravity of the nominal model)
  kNominal   ///< + Mbar_nom qdd_ref + h_nom(q, eta) (full nominal inverse dynamics)
};

/// Units of the PID-type controllers' gains.
enum class PidGains {
  kTorque,  ///< tau_c = kp e + ki I + kd e_dot (N m/rad, N m/(rad s), N m s/rad)
  /// tau_c = Mbar_nom,cc(q) (kp e + ki I + kd e_dot) (1/s^2, 1/s^3, 1/s): per unit of the
  /// channel's nominal inertia at the measured configuration, so that one set of gains gives
  /// every joint the same bandwidth whatever its inertia
  kInertia
};

/// RBF compensator structure (see rbf_network.hpp for the adaptive law). Normalised units:
/// the network sees x = signal / input_scale and produces the torque
/// f_hat_c = Mbar_nom,cc(q) output_scale W_c'h(x): output_scale is an acceleration (rad/s^2
/// per unit network output) scaled by the channel's nominal inertia, so one set of options
/// suits a 0.004 kg m^2 wrist and a 0.4 kg m^2 shoulder alike.
/// Seed Table 1's "learning rate 0.01" is taken per control step in these normalised units:
/// W_{k+1} = W_k + learning_rate h(x_k) x_k (the continuous gamma = learning_rate / period);
/// with the physical units of s (rad/s) and of torque a literal gamma = 0.01 would change a
/// torque by ~1e-4 N m per second and could not compensate anything in a 2 s run.
struct RbfOptions {
  bool enabled = false;  ///< "rbf": true makes FOSMC the RBF-FOSMC
  RbfInput input = RbfInput::kErrorAndRate;
  int hidden = 5;                ///< seed Table 1: 5 hidden nodes
  double learning_rate = 0.01;   ///< seed Table 1, per control step (see above). >= 0
  double leakage = 0.1;          ///< sigma-modification, 1/(normalised s) units. >= 0
  double weight_norm_bound = 2;  ///< projection radius on ||W|| (see max_compensation). > 0
  double input_scale = 0.1;      ///< rad and rad/s (rad/s for kSlidingVariable). > 0
  double output_scale = 10.0;    ///< rad/s^2 per unit network output (see above). > 0
  double centre_span = 2.0;      ///< default centres uniform on [-span, span] (normalised)
  double width = 1.0;            ///< default widths (normalised). > 0
  /// k_eff = k + |f_hat| / Mbar_nom,cc in the reaching law (seed: the network "dynamically
  /// adjusts switching gain"); f_hat is then used in the gain only, not added to the torque.
  bool scales_switching_gain = false;

  /// N m, the largest |f_hat_c| the projection allows on a channel of nominal inertia
  /// Mbar_nom,cc (kg m^2): Mbar_cc output_scale weight_norm_bound sqrt(hidden), since
  /// |W'h| <= ||W|| ||h|| and every h_j <= 1. With the defaults 44.7 Mbar_cc.
  double max_compensation(double inertia) const;
};

/// Predictive controllers "mpc_smc" and "aukf_nmpc" (predictive.hpp): horizons, solver budgets
/// and input bounds (structure, not tuned).
struct MpcSettings {
  int horizon = 10;                       ///< prediction steps N, 1 .. kMaxMpcHorizon (25)
  double step = 0.04;                     ///< s, prediction step Tp (> 0); horizon N Tp
  int qp_max_iterations = 50;             ///< active-set iterations per QP (>= 1)
  int gauss_newton_iterations = 2;        ///< aukf_nmpc: Gauss-Newton iterations per step (>= 1)
  double max_speed_correction = 0.5;      ///< m/s, mpc_smc: |v - v_r| bound (> 0)
  double max_yaw_rate_correction = 2.0;   ///< rad/s, mpc_smc: |w - w_r| bound (> 0)
  double max_joint_acceleration = 200.0;  ///< rad/s^2, arm: |correction| (mpc_smc), |a| (aukf_nmpc)
  /// m/s^2 and rad/s^2, aukf_nmpc: |a_v| and |a_w| bounds (>= 0). 0: what the nominal
  /// model's wheel torque limits can give (base_acceleration_limits(), the bound the plant
  /// imposes on every controller), so the NMPC has no acceleration cap of its own.
  double max_base_acceleration = 0.0;
  double max_base_angular_acceleration = 0.0;
};

/// Adaptive unscented Kalman filter of "aukf_nmpc" (ukf.hpp, predictive.hpp).
struct AukfSettings {
  bool adaptive = true;      ///< Sage-Husa estimation of the measurement noise covariance R
  double forgetting = 0.98;  ///< Sage-Husa b, in (0, 1)
  /// Initial measurement-noise standard deviations (R_0; > 0): x and y (m), heading (rad),
  /// wheel rates (rad/s), joint angles (rad), joint rates (rad/s).
  double position_noise = 1e-3, heading_noise = 1e-3, wheel_rate_noise = 1e-2,
         joint_angle_noise = 1e-4, joint_rate_noise = 1e-3;
  /// The adapted std is kept >= noise_floor_ratio x its initial value ([0, 1]).
  double noise_floor_ratio = 1e-3;
};

/// Structure settings of every controller type (not tuned). One struct for all types keeps the
/// factory and the job schema simple; each type reads the fields it documents.
struct ControllerSettings {
  /// Fractional operator used by FOSMC for every fractional term; its `alpha` and `caputo`
  /// fields are overridden per term, `h` is set to the control period. Default:
  /// default_fractional_settings() (sum of exponentials, full memory; docs/fractional.md).
  FractionalSettings fractional = default_fractional_settings();
  double control_period = 1e-3;  ///< s, the period compute() will be called at. > 0
  SlidingSurface surface = SlidingSurface::kFractionalIntegral;
  /// FOSMC: add the integral of s to the arm joints' reaching law (ki_arm; fosmc.hpp), so that a
  /// constant disturbance larger than the switching gain leaves no steady error. false: the
  /// seed's reaching law alone.
  bool integral_action = true;
  SwitchingFunction switching = SwitchingFunction::kTanh;
  RbfOptions rbf{};
  bool friction_compensation = true;  ///< add the nominal friction torques to model-based laws
  WheelAccelerationReference wheel_acceleration = WheelAccelerationReference::kFeedforward;
  Feedforward pid_feedforward = Feedforward::kGravity;  ///< "pid" and "fuzzy_pid"
  PidGains pid_gains = PidGains::kTorque;               ///< "pid" and "fuzzy_pid"
  /// Fuzzy PID 7x7 rule tables (row: e class NB..PB, column: e_dot class NB..PB), entries in
  /// -3..3 (NB..PB). Empty: the documented default tables (baselines.hpp).
  std::vector<int> fuzzy_kp_rules, fuzzy_ki_rules, fuzzy_kd_rules;
  std::vector<double> constant_torque;  ///< "constant": tau (nv), N m; empty = zeros
  MpcSettings mpc{};                    ///< "mpc_smc", "aukf_nmpc"
  AukfSettings aukf{};                  ///< "aukf_nmpc"

  static FractionalSettings default_fractional_settings();
  /// Names the field, its value and the rule on failure.
  bool IsValid(std::string* why) const;
};

/// What the controller receives at each control step. Fill it once per rollout with the right
/// sizes and update the values in place (no allocation).
struct ControlInput {
  double t = 0.0;        ///< s
  double period = 1e-3;  ///< s, control period
  plant::VecQ q;         ///< measured coordinates (nq), possibly noisy
  plant::VecV eta;       ///< measured independent velocities (nv), possibly noisy
  /// Channel references (nv each: rad, rad/s, rad/s^2). Arm entries from ArmJointReference;
  /// the wheel entries are ignored (the outer loop computes them from `base`).
  plant::VecV q_ref, qd_ref, qdd_ref;
  plant::BaseReferenceSample base{};  ///< base reference at t (mobile models)

  /// Zero-filled input of the right sizes for `model`.
  static ControlInput zeros(const plant::Model& model);
};

/// (a_v, a_w) the wheel torque limits give the nominal model at rest in its zero configuration:
/// both wheels at +limit (m/s^2), and at +-limit (rad/s^2). Mobile models only.
Eigen::Vector2d base_acceleration_limits(const plant::Model& nominal);

/// Per-rollout state. Controllers derive from it; the public members below are diagnostics
/// that every controller keeps up to date at each compute() (traces, RBF least-squares data).
struct ControllerState {
  explicit ControllerState(const plant::Model& nominal);
  virtual ~ControllerState();
  ControllerState(const ControllerState&) = delete;
  ControllerState& operator=(const ControllerState&) = delete;

  std::vector<double> values;  ///< the parameter values this state was built with
  plant::Data nominal_data;    ///< scratch for the nominal model (Mbar_nom, h_nom)
  WheelReference wheels{};     ///< Kanayama outer loop memory
  long steps = 0;              ///< compute() calls since make_state()

  // Channel signals of the last step (nv each).
  plant::VecV q_ref, qd_ref, qdd_ref;  ///< references used (wheels from the outer loop)
  plant::VecV error, error_rate;       ///< e = q_ref - q, e_dot = qd_ref - eta (measured)
  plant::VecV sliding;                 ///< s per channel (sliding-mode types; else 0)
  plant::VecV compensation;      ///< RBF f_hat, NDOBC d_hat or AUKF-NMPC Mbar_nom d^ (N m); else 0
  plant::VecV friction_nominal;  ///< nominal friction torque used (N m)
  double base_speed_cmd = 0.0;   ///< m/s, outer-loop forward speed command
  double base_yaw_rate_cmd = 0.0;  ///< rad/s, outer-loop yaw-rate command
  /// Control steps where a numerical failure (solver failure, non-finite number, failed
  /// factorisation) made the law fall back to a safe value (predictive controllers count it).
  long numerical_fallbacks = 0;

  /// RBF network input of the last step per channel (rbf_input_dim x nv, normalised units);
  /// rbf_input_dim = 0 when the controller has no network. With the rollout's record of the
  /// torque residual of the nominal model this is what the least-squares fit needs.
  int rbf_input_dim = 0;
  Eigen::Matrix<double, 2, plant::kMaxV> rbf_input;
  /// N m per unit network output of the last step per channel (Mbar_nom,cc output_scale).
  plant::VecV rbf_output_scale;
};

class Controller {
 public:
  virtual ~Controller();
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  const std::string& type() const { return type_; }
  const plant::Model& nominal_model() const { return nominal_; }
  const ControllerSettings& settings() const { return settings_; }
  int num_channels() const { return nominal_.nv(); }
  /// Tunable parameters in the order of Params::values.
  const std::vector<ParamInfo>& parameters() const { return parameters_; }
  /// Index of a parameter by name, or -1.
  int parameter_index(const std::string& name) const;
  /// Defaults of every parameter; rbf empty.
  Params default_params() const;
  /// Checks sizes, finiteness and bounds of `p` (and RBF params if the type uses them);
  /// names the parameter and the rule on failure.
  bool IsValid(const Params& p, std::string* why) const;

  /// Builds a fresh state for one rollout. Throws std::invalid_argument when !IsValid(p).
  std::unique_ptr<ControllerState> make_state(const Params& p) const;

  /// One control step: outer loop (mobile), channel errors, then the type's law. tau: nv
  /// (resized within its fixed capacity), N m, before saturation. `state` must come from
  /// this controller's make_state(). No allocation.
  void compute(ControllerState& state, const ControlInput& in, plant::VecV& tau) const;

 protected:
  Controller(std::string type, const plant::Model& nominal, const ControllerSettings& settings);
  /// Registers a parameter (derived constructors call this in order).
  int add_parameter(ParamInfo info);
  /// Appends k_x, k_y, k_th if the model is mobile; remembers their indices.
  void add_kanayama_parameters();
  /// Channel gain index helper: wheel channels (c < 2 on a mobile model) use `wheel`,
  /// arm channels `arm`.
  bool is_wheel(int channel) const { return !nominal_.fixed_base() && channel < 2; }

  virtual std::unique_ptr<ControllerState> create_state(const Params& p) const = 0;
  /// The control law. Errors and references are already in `state`.
  virtual void control_law(ControllerState& state, const ControlInput& in,
                           plant::VecV& tau) const = 0;
  /// Type-specific checks of Params (beyond bounds); default: none.
  virtual bool check_params(const Params&, std::string*) const { return true; }

  /// Copies the wheel references of state.wheels into the wheel channels (q_ref, qd_ref,
  /// qdd_ref, error, error_rate, outer-loop commands): for types that run their own outer loop.
  void set_wheel_channels(ControllerState& state, const ControlInput& in) const;

  /// tau = Mbar_nom(q) a + h_nom(q, eta) [+ friction_nom(eta)] into tau (nv).
  void nominal_inverse_dynamics(ControllerState& state, const ControlInput& in,
                                const plant::VecV& a, plant::VecV& tau) const;

  std::string type_;
  plant::Model nominal_;
  ControllerSettings settings_;
  std::vector<ParamInfo> parameters_;
  int idx_kx_ = -1, idx_ky_ = -1, idx_kth_ = -1;
};

/// Type names accepted by make_controller().
const std::vector<std::string>& controller_types();

/// Factory by name: "fosmc", "smc", "pid", "ct_pd", "fuzzy_pid", "ndobc", "mpc_smc",
/// "aukf_nmpc", "none", "constant".
/// Throws std::invalid_argument naming the allowed types or the invalid settings field.
std::unique_ptr<Controller> make_controller(const std::string& type, const plant::Model& nominal,
                                            const ControllerSettings& settings = {});

}  // namespace controllers
