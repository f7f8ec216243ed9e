// Deployability diagnostics of a tuned gain set: what a control engineer checks before putting
// the gains on a robot, computed for every run's final gains on every tuning and held-out
// scenario (docs/metrics.md, Diagnostics).
//
//  - parameters within `bound_margin` (1 %) of a bound, in log space for log-scaled ones: the
//    optimum may lie outside the box;
//  - held-out cost / tuning cost above `heldout_ratio` (1.5): the tuning scenarios do not cover
//    what the held-out ones test;
//  - tuned cost against the controller's untuned defaults and against the reference controller,
//    on the tuning and on the held-out scenarios (same scenario draws as the final scoring);
//  - per actuator channel and scenario: time at saturation (> `saturation`, 5 %), peak command
//    over the limit, torque total variation per second, and the share of steps whose torque
//    increment reverses sign (> `reversal`, 0.2; a period-2 limit cycle scores ~1);
//  - the delay margin: the tuning cost with every drive one control period later than the
//    scenarios say (those with drives of their own, the job's margin cases, keep theirs),
//    above `delay_margin_ratio` (2) times the tuned cost: the gains sit at the loop's
//    stability limit, which a slower bus cycle or drive crosses;
//  - the excitation check: per tuning scenario, the objective's error terms (angles and
//    lengths, normalised as in the objective, without torque terms and penalties, which respond
//    to the excitation itself) with Gaussian noise of `excitation` (1e-6 rad, far below an
//    encoder count) on every wheel and joint angle, above `excitation_ratio` (2) times the
//    tuned gains' error terms there: the loop is unstable, and a noise-free rollout seeds the
//    unstable mode only with round-off, from which it does not grow into view before the
//    rollout ends;
//  - per tuned parameter (information): the tuning cost with that parameter alone moved by
//    `sensitivity_step` (10 %) either way, flagged above `sensitivity_ratio` (2) times the
//    tuned cost;
//  - objective terms that a scenario does not excite (reference value below the term's floor);
//  - rollouts of the final gains that did not complete.
// Each flag names what it found and says what to do. Severity "warning" fails the check
// (Diagnostics::pass()), "info" does not.
//
// Thread safety: pure functions of their arguments.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "controllers/controller.hpp"
#include "plant/model.hpp"
#include "tuner/optimizer.hpp"
#include "tuner/rollout.hpp"

namespace tuner {

struct DiagnosticThresholds {
  double bound_margin = 0.01;       ///< fraction of the (log) range
  double heldout_ratio = 1.5;       ///< held-out / tuning cost
  double saturation = 0.05;         ///< fraction of the time at a limit, per channel
  double reversal = 0.2;            ///< reversal fraction, per channel
  double sensitivity_step = 0.1;    ///< relative move of one tuned parameter, -
  double sensitivity_ratio = 2.0;   ///< perturbed / tuned tuning cost
  double delay_margin_ratio = 2.0;  ///< tuning cost with drives one period late / tuned
  double excitation = 1e-6;         ///< rad, the excitation check's noise on every angle
  double excitation_ratio = 2.0;    ///< excited / tuned error terms of a tuning scenario
};

/// Actuator figures of one channel of one rollout.
struct ChannelDiagnostics {
  std::string channel;               ///< generalised-velocity name, e.g. "phi_R", "q1"
  double saturation_fraction = 0.0;  ///< -, time with |tau_cmd| at the limit / duration
  double peak_ratio = 0.0;  ///< -, max |tau_cmd| / limit (0 without a limit); > 1: commands
                            ///< beyond what the actuator gives
  double total_variation_per_s = 0.0;  ///< N m/s, sum |tau_k - tau_{k-1}| / duration (applied)
  double reversal_fraction = 0.0;      ///< -, tuner::reversal_fraction of the applied torque
  /// -, max |eta| / the channel's rated speed (plant velocity_limit; 0 without one); > 1: the
  /// gains drive the joint faster than it is rated for.
  double peak_velocity_ratio = 0.0;
};

/// channel_diagnostics of every channel of a recorded trace (>= 2 samples).
std::vector<ChannelDiagnostics> channel_diagnostics(const Trace& trace, const plant::Model& model);

struct ScenarioDiagnostics {
  std::string scenario;
  bool held_out = false;
  bool completed = true;
  std::string stop_reason;  ///< "completed" or the reason the rollout stopped
  double cost = 0.0;        ///< the tuned gains' scenario cost
  /// The untuned defaults' and the reference controller's costs, with the same draws.
  double default_cost = std::numeric_limits<double>::quiet_NaN();
  double reference_cost = std::numeric_limits<double>::quiet_NaN();
  /// Tuning scenarios only: the tuned gains' cost with every drive one control period later
  /// (Evaluator::score_late_drives), and whether that rollout completed; NaN and true for a
  /// scenario with drives of its own (Scenario::own_drives), which keeps them.
  double late_drives_cost = std::numeric_limits<double>::quiet_NaN();
  bool late_drives_completed = true;
  /// Tuning scenarios only: the tuned gains' cost with the excitation check's noise
  /// (Evaluator::score_excited), whether that rollout completed, and the ratio of its error
  /// terms to the tuned rollout's (the excitation check; NaN when the objective has no error
  /// term or the tuned error terms cost 0); NaN, true and NaN held out.
  double excited_cost = std::numeric_limits<double>::quiet_NaN();
  bool excited_completed = true;
  double excitation_ratio = std::numeric_limits<double>::quiet_NaN();
  std::vector<ChannelDiagnostics> channels;
  /// Metrics::traction_loss_fraction and peak_traction_ratio of the tuned gains (mobile
  /// bases; NaN for a fixed base).
  double traction_loss_fraction = std::numeric_limits<double>::quiet_NaN();
  double peak_traction_ratio = std::numeric_limits<double>::quiet_NaN();
  /// The reference controller's raw value of every objective term on this scenario (in the
  /// metric's unit) and the term's floor: {metric, reference value, floor}.
  struct TermReference {
    std::string metric;
    double reference = 0.0, floor = 0.0;
  };
  std::vector<TermReference> reference_terms;  ///< empty without normalisation
  /// The terms whose reference value is below their floor (not excited on this scenario).
  std::vector<TermReference> not_excited;
};

struct ParameterPosition {
  std::string name;
  double value = 0.0, lower = 0.0, upper = 0.0;
  bool log_scale = false;
  double position = 0.0;  ///< in [0, 1]: where the value sits in its (log) range
  bool near_bound = false;
  /// The bound it is near is the end of what the controller accepts (a linear parameter's
  /// range, ParamInfo::admissible): it cannot be widened.
  bool at_admissible_limit = false;
  /// The controller also accepts 0 for it (ParamInfo::zero_allowed: a term that can be switched
  /// off), so a value at the lower end is told how to switch the term off.
  bool zero_allowed = false;
};

/// One tuned parameter moved alone, the others at their tuned values (same draws as the final
/// scoring, the tuned RBF weights kept): value_up = x (1 + step) and value_down = x / (1 + step)
/// for a log-scaled parameter, x (1 +- step) otherwise, each clipped to the bounds. A side whose
/// move leaves the value unchanged (at a bound; a linear parameter at 0) is not scored (NaN).
struct ParameterSensitivity {
  std::string name;
  double value_down = 0.0, value_up = 0.0;                      ///< the parameter's unit
  double cost_down = std::numeric_limits<double>::quiet_NaN();  ///< tuning cost there
  double cost_up = std::numeric_limits<double>::quiet_NaN();
  /// max(cost_down, cost_up) / the tuned tuning cost (NaN when neither side was scored).
  double ratio = std::numeric_limits<double>::quiet_NaN();
};

/// The moved values of parameter j of x (ParameterSensitivity): {down, up}.
std::pair<double, double> sensitivity_moves(const Bounds& bounds, const Eigen::VectorXd& x, int j,
                                            double step);

struct DiagnosticFlag {
  std::string severity;  ///< "warning" | "info"
  std::string code;      ///< near_bound, heldout_ratio, worse_than_defaults,
                         ///< worse_than_reference, saturation, reversal, not_excited, failed,
                         ///< delay_margin, unstable, sensitive (info), traction,
                         ///< velocity_limit
  std::string message;   ///< what was found, with the numbers
  std::string advice;    ///< what to do
};

struct Diagnostics {
  DiagnosticThresholds thresholds{};
  std::string reference_controller;  ///< type of the normalising controller ("" without)
  /// The objective's terms: {metric, weight}.
  std::vector<std::pair<std::string, double>> terms;
  /// The objective's active hinge penalties: {name, threshold, weight}.
  struct Penalty {
    std::string name;
    double threshold = 0.0, weight = 0.0;
  };
  std::vector<Penalty> penalties;
  std::vector<ParameterPosition> parameters;
  std::vector<ParameterSensitivity> sensitivity;  ///< one per tuned parameter
  double tuning_cost = std::numeric_limits<double>::quiet_NaN();
  double validation_cost = std::numeric_limits<double>::quiet_NaN();
  double heldout_ratio = std::numeric_limits<double>::quiet_NaN();  ///< validation / tuning
  /// The tuning cost with every drive one control period later (scenarios with drives of their
  /// own keep theirs), and its ratio to tuning_cost; NaN when every tuning scenario has drives
  /// of its own (nothing to move: the margin is not measured).
  double late_drives_cost = std::numeric_limits<double>::quiet_NaN();
  double delay_margin_ratio = std::numeric_limits<double>::quiet_NaN();
  /// The tuning cost under the excitation check's noise, and the largest per-scenario
  /// excitation_ratio of the tuning scenarios (NaN when none is measured).
  double excited_cost = std::numeric_limits<double>::quiet_NaN();
  double excitation_ratio = std::numeric_limits<double>::quiet_NaN();
  double default_tuning_cost = std::numeric_limits<double>::quiet_NaN();
  double default_validation_cost = std::numeric_limits<double>::quiet_NaN();
  double reference_tuning_cost = std::numeric_limits<double>::quiet_NaN();
  double reference_validation_cost = std::numeric_limits<double>::quiet_NaN();
  std::vector<ScenarioDiagnostics> scenarios;  ///< tuning first, then held out
  std::vector<DiagnosticFlag> flags;
  /// True when no flag is a warning.
  bool pass() const;
  nlohmann::json to_json() const;
};

/// Where each tuned value sits in its bounds, and which are within thresholds.bound_margin.
std::vector<ParameterPosition> parameter_positions(const Bounds& bounds,
                                                   const std::vector<std::string>& names,
                                                   const Eigen::VectorXd& x,
                                                   const DiagnosticThresholds& thresholds);

/// Adds the flags of `d` (its parameters, costs and scenarios already filled) to d->flags.
void add_flags(Diagnostics* d);

struct ScenarioScore;
class Evaluator;

/// The diagnostics of tuned vector x (its full parameters `tuned`: Evaluator::params_for(x)
/// with the final RBF weights) from its final scores on the tuning and validation scenarios
/// (run, batch: their draws) and the actuator figures of those rollouts (`channels`: tuning
/// first, then validation; Evaluator::score()). This function scores the untuned defaults
/// (Evaluator::initial_point()), the reference controller, the tuned gains with late drives and
/// with the excitation (Evaluator::score_excited) and each parameter's moves
/// (ParameterSensitivity) with the same draws, so all are compared on the same noise and gusts.
Diagnostics diagnose(Evaluator& evaluator, const Eigen::VectorXd& x,
                     const controllers::Params& tuned, const std::vector<ScenarioScore>& tuning,
                     const std::vector<ScenarioScore>& validation,
                     const std::vector<std::vector<ChannelDiagnostics>>& channels,
                     std::uint64_t run, std::uint64_t batch,
                     const DiagnosticThresholds& thresholds = {});

}  // namespace tuner
