// Objective of a tuning run: from the metrics of one rollout per scenario to one cost.
//
//   scenario cost  J_s = sum_i w_i max(m_i,s, f_i) / d_i,s / sum_i w_i      (completed rollout)
//                      + w_sat max(0, saturation_fraction / thr_sat - 1)
//                      + w_rev max(0, reversal_fraction / thr_rev - 1)
//                      + w_chat max(0, chattering / thr_chat - 1)
//                  J_s = P (2 - t_stop / T)                             (stopped early at t_stop)
//   aggregate      sum_s v_s J_s / sum_s v_s | max_s J_s | CVaR_level (mean of the worst
//                  (1 - level) share of the total weight)
//
// v_s: the scenario's weight (Scenario::weight, 1 unless the scenario is one of the noise
// draws of a job scenario with `draws` > 1, whose draws share the weight of one scenario).
//
// m_i,s: metric i of the candidate on scenario s (names of tuner::Metrics::to_map(), e.g.
// "joint_rmse", "lateral_rmse"). With normalisation (the default) d_i,s = max(|r_i,s|, f_i):
// r_i,s is the same metric of a reference controller on the same scenario and f_i the term's
// floor in the metric's own unit (term_floor(): 1e-4 m for positions, 1e-4 rad for angles, ...),
// and the weighted sum is divided by sum_i w_i, so that a cost of 1 on a scenario means "as
// good as the reference there" whatever the weights. A value below its floor counts as the
// floor: the objective does not reward precision below what the floor calls meaningful (errors
// of 1e-9 rad that only a perfect model and perfect sensors give), so among candidates that
// track to within the floors the other terms and the penalties decide. A term whose reference
// value is below its floor is "not excited" there: it is measured against the floor, not
// against a round-off-level reference. Without normalisation there are no floors, d = 1 and
// there is no division by sum_i w_i (raw weighted sum).
// The hinge penalties are 0 while the figure is below its threshold; by default the saturation
// (2 % of the time) and reversal (10 % of the steps, a period-2 limit cycle scores 1) hinges
// are on with weight 1, so a controller that chatters at the control rate or rides its limits
// costs more than a smooth one of equal tracking.
// A rollout stopped early costs between P and 2P (earlier failure costs more), so failed
// candidates are still ranked among themselves and behind every completed one whose cost is
// below P (choose the failure penalty P well above the costs of reasonable gains).
//
// Thread safety: pure functions of their arguments.
#pragma once

#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "tuner/rollout.hpp"

namespace tuner {

struct ObjectiveTerm {
  std::string metric;   ///< a name of Metrics::to_map()
  double weight = 1.0;  ///< >= 0
  /// Normalisation floor in the metric's unit (> 0), or NaN: the family default of
  /// ObjectiveSpec::floors (term_floor()).
  double floor = std::numeric_limits<double>::quiet_NaN();
};

/// Family floors of the normalisation (term_floor()), each in its physical unit. A reference
/// value below its floor means the scenario does not excite that metric.
struct NormalisationFloors {
  double length = 1e-4;    ///< m: base, path and end-effector errors
  double angle = 1e-4;     ///< rad: joint and wheel errors
  double time = 1e-3;      ///< s: rise and settling times
  double torque = 1e-2;    ///< N m: peak torque (N m/s for chattering, N^2 m^2 s / s for effort)
  double percent = 0.1;    ///< %: overshoot
  double fraction = 1e-3;  ///< -: saturation and reversal fractions
};

enum class Aggregation { kMean, kWorst, kCvar };
Aggregation aggregation_from_string(const std::string& name);  ///< "mean" | "worst" | "cvar"
std::string to_string(Aggregation a);

/// Hinge penalty weight * max(0, value / threshold - 1); inactive when weight == 0.
struct HingePenalty {
  double threshold = std::numeric_limits<double>::infinity();
  double weight = 0.0;
};

struct ObjectiveSpec {
  std::vector<ObjectiveTerm> terms{{"joint_rmse", 1.0}, {"lateral_rmse", 1.0}};
  bool normalise = true;  ///< divide each term by the reference controller's value
  Aggregation aggregation = Aggregation::kMean;
  double cvar_level = 0.8;    ///< in (0, 1): CVaR averages the worst (1 - level) of scenarios
  HingePenalty chattering{};  ///< on Metrics::chattering (N m/s); off
  HingePenalty saturation{0.02, 1.0};  ///< on Metrics::saturation_fraction (-)
  HingePenalty reversal{0.1, 1.0};     ///< on Metrics::reversal_fraction (-)
  double failure_penalty = 100.0;      ///< P > 0
  NormalisationFloors floors{};

  /// Names the field, its value and the rule on failure (e.g. "terms[1].metric: unknown ...").
  bool IsValid(std::string* why) const;
};

/// weight * max(0, value / threshold - 1), or 0 when the penalty is inactive (weight 0).
double hinge_penalty(const HingePenalty& penalty, double value);

/// The error family of a metric: angles (joint_*, wheel_rmse), lengths (ee_*, base_*,
/// lateral_*, along_track_*; by name prefix), or none (times, percentages, torques, fractions).
/// Throws std::invalid_argument for a name outside those families that is not a metric.
enum class ErrorFamily { kNone, kAngle, kLength };
ErrorFamily error_family(const std::string& metric);

/// Floor f_i of term i, in the unit of its metric: the term's own floor when set, else the
/// family floor F of ObjectiveSpec::floors scaled to the metric's unit for a run of `duration`
/// T seconds, as the value of a constant error F over the whole run: F for RMSE, peak and band
/// metrics; F T for IAE; F^2 T for ISE; F T^2 / 2 for ITAE; F^2 T for effort; F (per second)
/// for chattering. For metrics summed over channels (joint IAE/ISE/ITAE, effort, chattering)
/// this is the floor of one channel. Throws std::invalid_argument for an unknown metric.
double term_floor(const ObjectiveSpec& objective, std::size_t term, double duration);

/// Normalised weighted sum of the terms plus the hinge penalties (formula in the file comment)
/// for metric values `m`; `reference` as for scenario_cost(). lower_bound = false: the exact
/// value, NaN if a term is not finite. lower_bound = true: a value that is not > 0 (or NaN: no
/// bound) is taken as 0, so it counts at its floor when normalising (tuner/pruning.hpp).
double objective_value(const ObjectiveSpec& objective, const Metrics& m,
                       std::span<const double> reference, double duration, bool lower_bound);

/// Value of a metric by name; throws std::invalid_argument listing the names if unknown.
double metric_value(const Metrics& metrics, const std::string& name);
/// The metric names an objective may use.
std::vector<std::string> metric_names();

/// Cost of one scenario (formula in the file comment). `reference` holds r_i,s per term (or is
/// empty when not normalising). `duration` is the scenario's simulated duration T.
double scenario_cost(const ObjectiveSpec& objective, const RolloutResult& result,
                     std::span<const double> reference, double duration);

/// Aggregate of scenario costs (weighted mean, worst or weighted CVaR; formula in the file
/// comment). `weights`: one positive weight per cost, or empty for equal weights. Empty costs
/// -> +inf. Throws std::invalid_argument when weights has another size than costs.
double aggregate_costs(const ObjectiveSpec& objective, std::span<const double> costs,
                       std::span<const double> weights = {});

/// The weights (Scenario::weight) of a scenario list, in order: aggregate_costs()'s weights.
std::vector<double> scenario_weights(std::span<const Scenario> scenarios);

}  // namespace tuner
