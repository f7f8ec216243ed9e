// Objective of a tuning run: from the metrics of one rollout per scenario to one cost.
//
//   scenario cost  J_s = sum_i w_i m_i,s / r_i,s                       (completed rollout)
//                      + w_chat max(0, chattering / thr_chat - 1)
//                      + w_sat  max(0, saturation_fraction / thr_sat - 1)
//                  J_s = P (2 - t_stop / T)                             (stopped early at t_stop)
//   aggregate      mean_s J_s | max_s J_s | CVaR_level (mean of the worst (1 - level) share)
//
// m_i,s: metric i of the candidate on scenario s (names of tuner::Metrics::to_map(), e.g.
// "joint_rmse", "lateral_rmse"); r_i,s: the same metric of a reference controller on the same
// scenario when normalisation is on (so that weights mean "relative to the reference"), else 1.
// A rollout stopped early costs between P and 2P (earlier failure costs more), so failed
// candidates are still ranked among themselves and behind every completed one whose cost is
// below P (choose the failure penalty P well above the costs of reasonable gains: with
// normalisation a cost of 1 per term means "as good as the reference").
//
// Thread safety: pure functions of their arguments.
#pragma once

#include <limits>
#include <span>
#include <string>
#include <vector>

#include "tuner/rollout.hpp"

namespace tuner {

struct ObjectiveTerm {
  std::string metric;   ///< a name of Metrics::to_map()
  double weight = 1.0;  ///< >= 0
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
  double cvar_level = 0.8;         ///< in (0, 1): CVaR averages the worst (1 - level) of scenarios
  HingePenalty chattering{};       ///< on Metrics::chattering (N m/s)
  HingePenalty saturation{};       ///< on Metrics::saturation_fraction (-)
  double failure_penalty = 100.0;  ///< P > 0
  /// Smallest reference value used as a divisor (avoids dividing by ~0 for a perfect reference).
  double normalisation_floor = 1e-9;

  /// Names the field, its value and the rule on failure (e.g. "terms[1].metric: unknown ...").
  bool IsValid(std::string* why) const;
};

/// weight * max(0, value / threshold - 1), or 0 when the penalty is inactive (weight 0).
double hinge_penalty(const HingePenalty& penalty, double value);

/// Value of a metric by name; throws std::invalid_argument listing the names if unknown.
double metric_value(const Metrics& metrics, const std::string& name);
/// The metric names an objective may use.
std::vector<std::string> metric_names();

/// Cost of one scenario (formula in the file comment). `reference` holds r_i,s per term (or is
/// empty when not normalising). `duration` is the scenario's simulated duration T.
double scenario_cost(const ObjectiveSpec& objective, const RolloutResult& result,
                     std::span<const double> reference, double duration);

/// Aggregate of scenario costs (mean, worst or CVaR). Empty input -> +inf.
double aggregate_costs(const ObjectiveSpec& objective, std::span<const double> costs);

}  // namespace tuner
