// Closed-loop rollout: one controller with one parameter set on one scenario (DESIGN.md data
// flow: Evaluator -> Rollout -> Trace -> Metrics -> cost).
//
// Loop (control period T, plant step dt, T = m dt with integer m >= 1):
//   for k = 0 .. K (t_k = k T, K = floor(duration / T)):
//     measure: q, eta of the true state through the scenario's sensors (encoder quantisation,
//       measurement delay: plant/actuation.hpp) + Gaussian sensor noise (common::Rng seeded
//       with the scenario's noise_seed: deterministic, and the same sequence for every
//       candidate), the velocities low-pass filtered when settings.velocity_filter_hz > 0,
//       the base pose through the shared pose estimator when settings.pose_filter_hz > 0;
//     references: base sample and arm joint reference at t_k;
//     tau_k = controller.compute(...)  (held constant over [t_k, t_k+1): zero-order hold);
//     record sample k; check the early-stop bounds (state, NaN, saturation time);
//     m plant steps of dt with tau_k through the scenario's actuator chain (saturation,
//       rate limit, transport delay, first-order lag: plant/actuation.hpp; ideal by default:
//       tau_k itself, which the plant saturates) and the environment forces (wind,
//       surface friction map, end-effector force) and the scenario's constant input
//       disturbance re-evaluated at every integrator stage.
// The true plant is the nominal model with the scenario's payload and parameter variations
// (scenario_plant()); the controller only knows its own nominal model.
//
// Initial state: base at the reference start point with the reference heading, wheels at 0,
// arm at the joint reference at t = 0, every velocity zero. With the default ramp reference
// (plant::BaseReference::Start::kRamp) the reference leaves rest with bounded acceleration and
// jerk; with Start::kStep the base speed makes a step from 0 to the reference speed and the
// step-response metrics describe it.
//
// Default reference (default_reference()): the base follows a straight line along world x at
// 0.5 m/s and the arm holds the end effector at (0.45, 0.20) m in its frame {0} (0.45 m ahead
// of the shoulder, 0.20 m up, elbow up).
//
// Divergence is data: a rollout that leaves the bounds, produces a non-finite number or keeps
// a channel saturated too long stops early with a reason and its stop time; it never throws for
// that. Invalid input (settings, params, sizes) throws std::invalid_argument naming the field.
//
// Thread safety: rollout() is reentrant; the Model, Controller, Scenario and reference are
// shared read-only; the Trace must be distinct per call. Allocation: the controller state, the
// plant Data and the trace are allocated before the loop; the loop itself does not allocate.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "controllers/controller.hpp"
#include "plant/actuation.hpp"
#include "plant/disturbance.hpp"
#include "plant/integrator.hpp"
#include "plant/model.hpp"
#include "plant/reference.hpp"

namespace tuner {

/// One disturbance case (seed section 4.2, Table 2: wind, ground friction, noise, load).
struct Scenario {
  std::string name = "nominal";
  plant::Environment env{};
  plant::SensorNoise noise{};
  double payload_mass = 0.0;  ///< kg, point mass on the last link (seed: 0.3)
  Eigen::Vector3d payload_offset = Eigen::Vector3d::Zero();  ///< m, in the last link frame
  double chassis_mass_scale = 1.0;  ///< multiplies chassis mass and yaw inertia (> 0)
  double link_mass_scale = 1.0;     ///< multiplies every link's mass and inertia (> 0)
  double friction_scale = 1.0;      ///< multiplies every joint/wheel friction (>= 0)
  double traction_scale = 1.0;      ///< multiplies the tyre-floor friction coefficient mu (> 0)
  /// Constant generalised torque added to the plant (nv, N m), or empty: a matched input
  /// disturbance (used to test disturbance observers).
  Eigen::VectorXd input_disturbance;
  /// The drives between the controller and the joints, and the sensors (plant/actuation.hpp);
  /// ideal by default. The same for every controller.
  plant::Actuation actuation{};
  plant::Sensing sensing{};
  /// The scenario has drives of its own, other than the job's (a job scenario whose actuation
  /// differs from the job's /actuation, e.g. a delay-margin case): Evaluator::
  /// score_late_drives() leaves its drives as they are.
  bool own_drives = false;
  std::uint64_t noise_seed = 0;
  /// Weight of the scenario's cost in the aggregate (aggregate_costs(), > 0). A job scenario
  /// with `draws` N becomes N scenarios of weight 1/N, one per noise draw, so that together
  /// they count as one scenario in a mean or CVaR.
  double weight = 1.0;
  /// Where its random streams come from (scenario_with_draws()): the place `stream_index` (-1:
  /// the scenario's own place in its list) and the draw number `draw` (>= 0). The draws of one
  /// job scenario share its place in the job, so that adding draws to one scenario leaves the
  /// streams of every other unchanged; draw 0 has the streams of a scenario without draws.
  int stream_index = -1;
  int draw = 0;

  bool IsValid(std::string* why) const;
};

struct SimulationSettings {
  double dt = 1e-3;              ///< s, plant step
  double control_period = 1e-3;  ///< s, integer multiple of dt
  double duration = 2.0;         ///< s
  plant::Integrator integrator = plant::Integrator::kRk4;
  /// Hz, cut-off of the first-order low-pass filter on the measured velocities that every
  /// controller receives (a velocity estimator shared by all controllers, after the sensor
  /// noise): eta_f,k = eta_f,k-1 + b (eta_meas,k - eta_f,k-1), b = 1 - exp(-2 pi f T), eta_f,0 =
  /// eta_meas,0, T the control period. 0: off (the controller sees the noisy measurement).
  double velocity_filter_hz = 0.0;
  /// Hz, bandwidth of the base-pose estimator that every controller receives (a localisation
  /// filter shared by all controllers, after the sensor noise; plant::PoseEstimator): the
  /// estimate is carried forward by the odometry of the measured velocities (before the
  /// velocity filter, whose lag it would otherwise integrate) and pulled towards the measured pose
  /// (x, y, heading) with the gain b = 1 - exp(-2 pi f T). It starts at the true initial pose (as
  /// if the robot had stood there long enough for it to converge). Position noise reaches the
  /// controller attenuated to sqrt(b / (2 - b)) of its standard deviation. 0: off (the controller
  /// sees the measured pose). Ignored on a fixed base.
  double pose_filter_hz = 0.0;
  /// s, control-period jitter (tuner verify; 0 in tuning): each sample after the first is taken
  /// late by a delay drawn uniformly from [0, period_jitter] (seeded from the scenario's noise
  /// seed, the same draws for every candidate), so the plant runs T + late_k - late_k-1 between
  /// two samples while the controller believes T. The disturbance time base and the actuator
  /// chain stay on the nominal clock. In [0, control_period).
  double period_jitter = 0.0;
  // Early-stop bounds.
  double max_base_error = 2.0;       ///< m, |p - p_ref| of the base
  double max_joint_error = 1.5;      ///< rad, |q_ref - q| of any arm joint
  double max_velocity = 200.0;       ///< rad/s, |eta_i|
  double max_saturation_time = 0.5;  ///< s, continuous time with any channel at its limit
  // Metric windows (steady_window_start()).
  double transient_time = 0.5;  ///< s after the reference settles: the controller's transient
  double steady_window = 0.5;   ///< s, shortest steady-state window (fallback: final window)

  bool IsValid(std::string* why) const;
};

struct ReferenceSpec {
  plant::BaseReference base{};
  plant::ArmTask arm{};
  /// Initial guess of the IK of the arm task at t = 0 (n joints); empty: (0.2, 0.6, -0.6, 0..).
  Eigen::VectorXd arm_ik_guess;
};

/// Straight line along x at 0.5 m/s from the origin; arm holds (0.45, 0.20, 0) m in {0}.
ReferenceSpec default_reference();

/// A reference with its arm joint trajectory precomputed (IK on a grid). Build once per
/// (reference, settings) and share between rollouts (read-only).
struct PreparedReference {
  plant::BaseReference base{};
  plant::ArmTask arm{};
  plant::ArmJointReference arm_joints{};
};
/// Throws std::runtime_error if the arm task is unreachable.
PreparedReference prepare_reference(const plant::Model& model, const ReferenceSpec& spec,
                                    const SimulationSettings& settings);

/// The true plant of a scenario: nominal with payload and parameter variations.
plant::Model scenario_plant(const plant::Model& nominal, const Scenario& scenario);

enum class StopReason {
  kCompleted,         ///< ran for the whole duration
  kStateOutOfBounds,  ///< base error, joint error or velocity beyond the bounds
  kNonFinite,         ///< NaN/inf in the state or the command
  kSaturation,        ///< a channel saturated longer than max_saturation_time
  kAbandoned          ///< stopped by RolloutRun::abandon() or a RolloutMonitor (pruning: its cost
                      ///< cannot beat a threshold)
};
std::string to_string(StopReason reason);

/// Row-major storage: one contiguous row per channel, one column per control step.
using TraceRows = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Everything recorded at the control period. Columns 0 .. samples-1 are valid.
struct Trace {
  int samples = 0;
  int nq = 0, nv = 0;
  std::vector<double> t;    ///< s
  TraceRows q;              ///< nq: true coordinates
  TraceRows eta;            ///< nv: true velocities
  TraceRows base_ref;       ///< 3: x_r (m), y_r (m), heading_r (rad)
  TraceRows q_ref, qd_ref;  ///< nv: channel references used (wheels: outer loop)
  TraceRows error;          ///< nv: q_ref - q (true state), rad
  /// nv: commanded torque, and the torque the joints receive at t_k (saturated; after the
  /// actuator chain), N m
  TraceRows tau_cmd, tau_applied;
  TraceRows sliding;                               ///< nv: s (sliding-mode controllers), else 0
  TraceRows compensation;                          ///< nv: RBF f_hat or NDOBC d_hat, N m
  std::vector<double> base_speed, base_speed_ref;  ///< m/s (true forward speed, reference)
  std::vector<double> base_error;                  ///< m, |p - p_ref|
  std::vector<double> along_track, lateral;        ///< m, tuner::path_errors (filled at the end)
  std::vector<double> ee_error;                    ///< m, |p_ee - p_task| in the arm frame {0}
  /// nv: max |eta_c| over the recorded samples (rad/s, m/s; recorded with or without eta).
  std::vector<double> peak_speed;
  /// RBF least-squares data (when record_rbf and the controller has a network):
  /// rbf_input row c * rbf_dim + i = input i of channel c (normalised), rbf_residual row c =
  /// torque residual of the nominal model, tau_applied - (Mbar_nom eta_dot + h_nom
  /// [+ friction_nom]) with eta_dot the mean acceleration over the control period, evaluated on
  /// the true state (N m); rbf_scale row c = N m per unit network output at that step
  /// (ControllerState::rbf_output_scale). residual / scale is the W'h target.
  bool record_rbf = false;
  int rbf_dim = 0;
  TraceRows rbf_input, rbf_residual, rbf_scale;

  /// Channel r of a row block as a span over the valid samples.
  std::span<const double> row(const TraceRows& m, int r) const {
    return {m.data() + static_cast<Eigen::Index>(r) * m.cols(), static_cast<size_t>(samples)};
  }
  std::span<const double> time() const { return {t.data(), static_cast<size_t>(samples)}; }
};

/// Inputs (rbf_dim x N) and targets (N, in network units: residual / rbf_scale) of one
/// channel for tuner::fit_rbf_weights, N = samples - 1 (the last sample has no residual).
/// Requires a trace recorded with record_rbf. Throws std::invalid_argument otherwise.
void rbf_fit_samples(const Trace& trace, int channel, Eigen::MatrixXd* inputs,
                     Eigen::VectorXd* targets);

/// Scalar performance figures of one rollout, from tuner/metrics.hpp (docs/controllers.md).
/// Joint = arm joint channels (combined: rmse over all joints and samples; integrals summed);
/// ee = end-effector position error in {0}; base = |p - p_ref|. NaN = undefined.
struct Metrics {
  double joint_rmse = 0, joint_iae = 0, joint_ise = 0, joint_itae = 0;
  double joint_peak_after_transient = 0, joint_steady_band = 0;
  double wheel_rmse = 0;  ///< wheel channel errors (rad)
  double ee_rmse = 0, ee_iae = 0, ee_ise = 0, ee_itae = 0, ee_peak_after_transient = 0,
         ee_steady_band = 0;
  double base_rmse = 0, base_iae = 0, base_ise = 0, base_itae = 0;
  double lateral_rmse = 0, along_track_rmse = 0, lateral_steady_band = 0;
  /// Step response of the base forward speed (0 -> reference speed at t = 0); for a fixed
  /// base, of joint 1 from its initial to its final reference.
  double rise_time = 0, overshoot_percent = 0, settling_time = 0;
  double effort = 0;               ///< sum over channels of int tau_applied^2 dt, N^2 m^2 s
  double peak_torque = 0;          ///< max |tau_cmd|, N m
  double saturation_fraction = 0;  ///< max over channels
  double chattering = 0;           ///< sum over channels of total variation / duration, N m/s
  /// Max over channels of tuner::reversal_fraction of tau_applied with the deadband
  /// kReversalDeadband times the channel's torque limit (1e-6 N m without a limit); -.
  double reversal_fraction = 0;
  /// Traction (mobile bases; NaN for a fixed base, see traction_ratios()): the largest ratio of
  /// the longitudinal force a drive wheel must transmit to its traction limit mu N, and the
  /// share of control steps at which some wheel needs more than the limit (it would slip).
  double peak_traction_ratio = 0, traction_loss_fraction = 0;
  double duration = 0;  ///< s simulated

  /// (name, value) pairs in a fixed order.
  std::vector<std::pair<std::string, double>> to_map() const;
};

/// Per drive wheel (rows R, L) and sample k (columns; 0 at the first and last sample, which
/// have no centred difference): |F_k| / (mu N), where F_k = (tau_k - f(theta_dot_k) -
/// I_spin theta_ddot_k) / r is the longitudinal tyre force that the wheel's spin balance
/// requires (tau the applied torque, averaged over the two periods the centred difference
/// spans, f the bearing friction, I_spin the wheel's spin inertia,
/// r its radius; rates by centred differences of the wheel angle) and N = drive_load_share
/// m g / 2 the wheel's static normal load (m with the payload). The rolling-contact model
/// itself stays exact and never slips: a ratio above 1 marks a step at which a real wheel
/// would have slipped (docs/plant.md, Traction). `out` is 2 x samples; empty for a fixed base.
void traction_ratios(const Trace& tr, const plant::Model& model, Eigen::MatrixXd& out);
/// One entry of traction_ratios(): wheel w (0 = R, 1 = L) at sample k, 0 < k < samples - 1.
/// No allocation.
double traction_ratio(const Trace& tr, const plant::Model& model, int w, int k);

/// Deadband of Metrics::reversal_fraction as a fraction of the channel's torque limit: a
/// torque increment below 1 % of the actuator limit does not count as a direction (the jitter
/// that sensor noise puts on any loop stays below it; a limit cycle at the control rate does not).
inline constexpr double kReversalDeadband = 1e-2;
/// kReversalDeadband * limit for a finite limit (N m), else 1e-6 N m.
inline double reversal_deadband(double limit) {
  return limit < std::numeric_limits<double>::infinity() ? kReversalDeadband * limit : 1e-6;
}

/// Start of the steady-state window, s: the reference has reached its cruise motion at
/// `reference_settled_at` (BaseReference::ramp_time(), 0 for a step or a fixed base) and the
/// controller is given settings.transient_time more. The band metrics (*_steady_band) use the
/// samples in [t_settle, t_end] when that span is at least settings.steady_window long, else
/// the final settings.steady_window (a run too short to settle); the peak-after-transient
/// metrics use t >= min(t_settle, t_end).
double steady_window_start(const SimulationSettings& settings, double reference_settled_at);

/// Metrics of a recorded trace (>= 2 samples; otherwise every figure is NaN).
/// `reference_settled_at`: see steady_window_start().
Metrics compute_metrics(const Trace& trace, const plant::Model& model,
                        const SimulationSettings& settings, double reference_settled_at = 0.0);

struct RolloutResult {
  StopReason reason = StopReason::kCompleted;
  std::string message;     ///< what stopped it (empty when completed)
  double stop_time = 0.0;  ///< s, time of the last recorded sample
  int samples = 0;
  Metrics metrics{};
  /// Control steps in which the controller fell back to a safe command because its own
  /// numerics failed (predictive controllers: QP / filter failure; ControllerState::
  /// numerical_fallbacks). Not a stop reason: the rollout goes on, and this reports it.
  long controller_fallbacks = 0;
  bool completed() const { return reason == StopReason::kCompleted; }
};

/// JSON object text of the metrics and the stop reason (NaN -> null).
std::string to_json(const RolloutResult& result);
std::string to_json(const Metrics& metrics);

/// The rollout described in the file comment. `nominal_plant` is the nominal model: the true
/// plant is scenario_plant(nominal_plant, scenario). trace: null = record internally only for
/// the metrics; otherwise filled (and kept) there.
RolloutResult rollout(const plant::Model& nominal_plant, const controllers::Controller& controller,
                      const controllers::Params& params, const Scenario& scenario,
                      const ReferenceSpec& reference, const SimulationSettings& settings,
                      Trace* trace);

/// Samples a completed rollout records: K + 1 with K = floor(duration / control_period).
int rollout_samples(const SimulationSettings& settings);

/// Watches a rollout while it runs and may abandon it (used for pruning: tuner/pruning.hpp).
/// abandon() is called after every `period` recorded samples (never after the last one) with
/// the trace so far (samples 0 .. trace.samples-1; along_track/lateral are not yet filled);
/// returning true stops the rollout with StopReason::kAbandoned. A monitor only reads the
/// trace, so a rollout it does not abandon is bit-identical to one without a monitor.
/// Not thread safe: one monitor per rollout.
class RolloutMonitor {
 public:
  explicit RolloutMonitor(int period) : period_(period < 1 ? 1 : period) {}
  virtual ~RolloutMonitor() = default;
  int period() const { return period_; }
  virtual bool abandon(const Trace& trace) = 0;

 private:
  int period_;
};

/// A rollout run in pieces: the loop of the file comment, paused between samples. This is what
/// rollout_prepared() runs, and what lets the evaluator run a candidate's scenarios side by side
/// and stop them together (tuner/pruning.hpp). However it is split into pieces, the result
/// equals one uninterrupted rollout bit for bit. The model, controller, scenario, reference,
/// settings and trace must outlive it. Not thread safe (one run per thread at a time); not
/// copyable.
class RolloutRun {
 public:
  /// Records into `trace` (resized; record_all = false: only the rows compute_metrics() reads,
  /// the others are emptied and record_rbf is cleared). Throws std::invalid_argument naming the
  /// field for invalid settings, scenario or params, like rollout_prepared().
  RolloutRun(const plant::Model& true_plant, const controllers::Controller& controller,
             const controllers::Params& params, const Scenario& scenario,
             const PreparedReference& reference, const SimulationSettings& settings, Trace& trace,
             bool record_all);
  ~RolloutRun();
  RolloutRun(const RolloutRun&) = delete;
  RolloutRun& operator=(const RolloutRun&) = delete;

  /// Runs until `samples` samples are recorded (capped at rollout_samples()) or it stops.
  void advance(int samples);
  /// True until the last sample is recorded, an early-stop bound is hit or abandon() is called.
  bool running() const;
  int samples() const;  ///< samples recorded so far
  /// Control periods whose plant step ran side by side with another rollout's (advance_pair()).
  int paired_steps() const;
  /// Stops a running rollout at its last recorded sample with StopReason::kAbandoned.
  void abandon();
  const Trace& trace() const;
  /// Path errors and metrics of what was recorded. Once, after running() became false (throws
  /// std::logic_error otherwise). with_metrics = false: neither is computed and every metric is
  /// NaN, for a rollout whose metrics nobody reads (one abandoned by pruning).
  RolloutResult finish(bool with_metrics = true);

 private:
  friend void advance_pair(RolloutRun& a, int samples_a, RolloutRun& b, int samples_b);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// a.advance(samples_a) and b.advance(samples_b) (two distinct rollouts), with identical
/// results, but faster: while both run and are short of their targets, and step their plants
/// alike (step settings, plant structure), they advance in lockstep and their plant steps go
/// through plant::step_pair() (the two plants' dynamics evaluated together in SIMD lanes); the
/// rest goes one at a time. They may be at different samples, and their true plants may differ
/// in parameters (e.g. a payload scenario beside the nominal one).
void advance_pair(RolloutRun& a, int samples_a, RolloutRun& b, int samples_b);
/// advance_pair(a, samples, b, samples).
void advance_pair(RolloutRun& a, RolloutRun& b, int samples);

/// Same with the true plant and the reference already built (what an evaluator calls in its
/// hot loop: no IK and no model construction per rollout).
RolloutResult rollout_prepared(const plant::Model& true_plant,
                               const controllers::Controller& controller,
                               const controllers::Params& params, const Scenario& scenario,
                               const PreparedReference& reference,
                               const SimulationSettings& settings, Trace* trace,
                               RolloutMonitor* monitor = nullptr);

/// The arguments of rollout_prepared() for one rollout (all must outlive the call).
struct RolloutSpec {
  const plant::Model* true_plant;
  const controllers::Controller* controller;
  const controllers::Params* params;
  const Scenario* scenario;
  const PreparedReference* reference;
  const SimulationSettings* settings;
};

/// rollout_prepared() of two rollouts without caller traces (metrics only), advanced together
/// by advance_pair(): the same two results, in less time. A monitor sees each running rollout's
/// trace every monitor->period() samples and may abandon it, as in rollout_prepared().
std::array<RolloutResult, 2> rollout_pair_prepared(const RolloutSpec& a, const RolloutSpec& b,
                                                   RolloutMonitor* monitor = nullptr);

}  // namespace tuner
