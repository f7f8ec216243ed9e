// Pruning: stop evaluating a candidate as soon as its cost provably cannot beat a threshold.
//
// PSO only compares a candidate's cost with its particle's personal best p_i (a cost c_i
// replaces p_i when c_i < p_i, and the global best is the least p_i), so any reported cost
// c >= p_i leaves the swarm exactly as the true cost would (Optimizer::prune_thresholds()).
// The evaluator therefore runs a candidate's scenarios side by side, `period` control samples
// at a time (bounded_cost(): each next period goes to the scenario whose weighted bound rose most
// in its last one), bounds the final aggregate from below with what it has seen so far, and once
// the bound reaches the threshold abandons the candidate and reports the bound.
//
// Why the bounds hold: every scenario-cost term is a non-negative weight times a metric that
// can only grow as samples are added (sums of squares over the fixed final sample count,
// integrals of non-negative integrands, maxima, total variation and saturated time over the
// fixed final duration, reversals counted so far over the fixed final sample count), or is
// not bounded at all (step-response figures, post-transient peaks, steady-state bands:
// bound 0). A rollout may still fail later, which costs at least
// the failure penalty P, so a scenario's bound is min(P, objective_value(lb)): the objective
// of the lower bounds, with their floors and the division by sum_i w_i, which is a lower bound
// because every term (max(lb, f) / d) and hinge is non-decreasing in its metric.
// Worst-case and CVaR aggregates are >= the (weighted) mean, so the weighted mean of the
// scenario bounds bounds all three aggregations. The result is a pure function of the candidate's
// own rollouts: bit-identical for any thread count, and the tuned result equals an unpruned run
// (tested).
//
// Thread safety: pure functions; a MetricBoundAccumulator belongs to one rollout.
#pragma once

#include <array>
#include <functional>
#include <span>
#include <vector>

#include "plant/model.hpp"
#include "tuner/objective.hpp"
#include "tuner/rollout.hpp"

namespace tuner {

/// Lower bounds of the Metrics a rollout whose first `prefix.samples` samples are in `prefix`
/// would have if it completed with `total_samples` samples over `total_duration` seconds
/// (rollout_samples(), (total_samples - 1) * control_period). Fields without a bound are 0.
/// With the whole trace (prefix.samples == total_samples, along_track/lateral not needed) the
/// bounded fields equal compute_metrics() up to rounding. One MetricBoundAccumulator::update()
/// over the whole prefix.
Metrics metric_lower_bounds(const Trace& prefix, int total_samples, double total_duration,
                            const plant::Model& model);

/// Lower bound of scenario_cost() for any continuation (see the file comment).
/// `duration`: the scenario's simulated duration T (for the terms' floors, term_floor()).
double scenario_cost_lower_bound(const ObjectiveSpec& objective, const Metrics& lower,
                                 std::span<const double> reference, double duration);

/// metric_lower_bounds() of a growing trace, incrementally: fed the same trace of one rollout
/// again and again as it grows, update() folds in only the samples added since the previous
/// call, and only for the metric groups the objective uses (all groups without an objective):
/// a rollout checked m times costs O(samples), not O(m samples). After update(prefix) every
/// field it computes equals metric_lower_bounds(prefix, ...) up to rounding (the sums are
/// accumulated chunk by chunk); fields of groups it skips are 0 ("no bound").
/// Groups: joint_* (rmse, iae, ise, itae), ee_*, wheel_rmse, base_*, lateral/along-track RMSE,
/// torque figures (effort, peak_torque, saturation_fraction, chattering, reversal_fraction).
/// Not thread safe: one accumulator per rollout. Holds references to `model` and `objective`.
class MetricBoundAccumulator {
 public:
  MetricBoundAccumulator(const plant::Model& model, int total_samples, double total_duration,
                         const ObjectiveSpec* objective = nullptr);
  /// `prefix` must be the trace seen by the previous call with samples appended (or a new trace
  /// after reset()).
  const Metrics& update(const Trace& prefix);
  void reset();

 private:
  struct Groups {
    bool joint = true, ee = true, wheel = true, base = true, path = true, torque = true;
  };
  const plant::Model& model_;
  int total_samples_;
  double total_duration_;
  Groups groups_;
  struct Sums {  // over channels where the metric sums over channels
    double joint_sq = 0, joint_iae = 0, joint_ise = 0, joint_itae = 0;
    double ee_sq = 0, ee_iae = 0, ee_ise = 0, ee_itae = 0;
    double wheel_sq = 0;
    double base_sq = 0, base_iae = 0, base_ise = 0, base_itae = 0;
    double lateral_sq = 0, along_sq = 0;
    double effort = 0, peak = 0, variation = 0;
    std::array<double, plant::kMaxV> saturated{};  // saturated time per channel, s
    std::array<double, plant::kMaxV> reversals{};  // reversal count per channel
  };
  int done_ = 0;  // samples folded in
  Sums sums_;
  Metrics bounds_;
};

/// Periods per rollout in which the evaluator advances a candidate's scenarios (bounded_cost()'s
/// `period` = rollout_samples() / kPrunePeriods: 50 samples at 2 s and 1 kHz).
constexpr int kPrunePeriods = 40;

/// One scenario of a candidate under bounded_cost(): its rollout (constructed, not yet
/// advanced), its true plant and its scenario_cost() reference values.
struct BoundedScenario {
  RolloutRun* run;
  const plant::Model* plant;
  std::span<const double> reference;
  double weight = 1.0;  ///< the scenario's weight in the aggregate (Scenario::weight)
};

/// What bounded_cost() found for one candidate.
struct BoundedCost {
  double cost = 0.0;    ///< aggregate_costs() of the scenarios, or the bound that pruned it
  bool pruned = false;  ///< true: cost is a lower bound >= the threshold, not the cost
};

/// The cost of one candidate over its scenarios, or a proof that it is >= `threshold`. The
/// rollouts run a period at a time: first every scenario's first `period` samples, then always
/// the scenario whose weighted cost bound rose most over its own last period (ties: the first). As
/// soon as the weighted mean of the scenario bounds (exact costs for the finished ones) reaches the
/// threshold, up to a relative margin of 1e-9 against rounding, the running rollouts are
/// abandoned and that mean is the result (pruned). A few scenarios usually carry most of a
/// poor candidate's cost and most of a rollout's cost accrues in its first samples; this order
/// spends the simulated time there. With an infinite threshold every rollout runs to its end in
/// one piece. A pure function of the candidate's own rollouts (deterministic); results[s]
/// receives each scenario's RolloutResult (abandoned ones included, with NaN metrics).
/// step (optional): called after every advance of a period (for a caller with other work on
/// this thread, such as the MPI executor's message handling); it cannot change a result.
BoundedCost bounded_cost(const ObjectiveSpec& objective, const SimulationSettings& settings,
                         std::span<const BoundedScenario> scenarios, double threshold, int period,
                         std::vector<RolloutResult>* results,
                         const std::function<void()>& step = {});

/// One candidate of bounded_cost_pair(): bounded_cost()'s arguments for it.
struct BoundedCandidate {
  std::span<const BoundedScenario> scenarios;
  double threshold;
  std::vector<RolloutResult>* results;
};

/// bounded_cost() of two candidates (distinct rollouts) at once: each result, and each
/// candidate's order of work, is exactly what bounded_cost() gives it alone. Each step advances
/// one rollout of each candidate (the one its own order asks for) side by side with
/// advance_pair(), which evaluates both plants' dynamics in SIMD lanes. step: as for
/// bounded_cost(), after every step.
std::array<BoundedCost, 2> bounded_cost_pair(const ObjectiveSpec& objective,
                                             const SimulationSettings& settings,
                                             const std::array<BoundedCandidate, 2>& candidates,
                                             int period, const std::function<void()>& step = {});

}  // namespace tuner
