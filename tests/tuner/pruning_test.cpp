// Pruning (tuner/pruning.hpp): the prefix bounds really bound the final metrics and costs, the
// evaluator reports exact costs for every candidate it does not prune, and a pruned PSO run is
// bit-identical to an unpruned one while doing less work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/pruning.hpp"

namespace tuner {
namespace {

TuningProblem problem_with_disturbances() {
  TuningProblem p;
  p.controller_type = "fosmc";
  p.tuned = {"lambda_arm", "k_arm", "lambda_wheel", "k_wheel"};
  p.simulation.duration = 0.6;
  Scenario nominal, payload, wind;
  nominal.name = "nominal";
  payload.name = "payload";
  payload.payload_mass = 0.3;
  wind.name = "wind";
  wind.env.has_wind = true;
  wind.env.wind.mean_speed = 5.0;  // seed section 4.2, lateral (default direction)
  p.scenarios = {nominal, payload, wind};
  p.objective.chattering = {50.0, 0.5};  // an active hinge: its bound is exercised too
  p.job_seed = 3;
  return p;
}

// Every bounded field of metric_lower_bounds() on every prefix is <= the final metric, and on
// the whole trace equals it (up to rounding).
TEST(Pruning, PrefixBoundsNeverExceedTheFinalMetrics) {
  const TuningProblem p = problem_with_disturbances();
  Evaluator ev(p, 1);
  const plant::Model nominal(p.plant);
  const std::vector<Eigen::VectorXd> xs = {ev.initial_point(), ev.bounds().lower, ev.bounds().upper,
                                           0.5 * (ev.bounds().lower + ev.bounds().upper)};
  int checked = 0;
  for (const Eigen::VectorXd& x : xs) {
    for (const Scenario& s : p.scenarios) {
      Trace tr;
      const RolloutResult r =
          rollout(nominal, ev.controller(), ev.params_for(x), s, p.reference, p.simulation, &tr);
      if (!r.completed()) continue;
      const int total = rollout_samples(p.simulation);
      ASSERT_EQ(tr.samples, total);
      const double T = (total - 1) * p.simulation.control_period;
      const plant::Model truth = scenario_plant(nominal, s);
      const auto final_map = r.metrics.to_map();
      MetricBoundAccumulator incremental(truth, total, T);
      MetricBoundAccumulator for_objective(truth, total, T, &p.objective);
      for (int k = 2; k <= total; k += 37) {
        Trace prefix = tr;
        prefix.samples = k;
        const auto lb = metric_lower_bounds(prefix, total, T, truth).to_map();
        // The incremental bounds (fed the growing prefix, 37 samples at a time) equal those of
        // the prefix in one chunk up to the rounding of chunked sums; with the objective, the
        // fields it uses do.
        const auto inc = incremental.update(prefix).to_map();
        const Metrics& used = for_objective.update(prefix);
        for (size_t i = 0; i < lb.size(); ++i) {
          EXPECT_NEAR(inc[i].second, lb[i].second, 1e-12 * std::abs(lb[i].second) + 1e-300)
              << inc[i].first << " at k = " << k;
        }
        const Metrics direct = metric_lower_bounds(prefix, total, T, truth);
        for (const ObjectiveTerm& term : p.objective.terms) {
          EXPECT_NEAR(metric_value(used, term.metric), metric_value(direct, term.metric),
                      1e-12 * metric_value(direct, term.metric))
              << term.metric << " at k = " << k;
        }
        EXPECT_NEAR(used.chattering, direct.chattering, 1e-12 * direct.chattering);
        EXPECT_EQ(used.ee_iae, 0.0);  // not used by the objective: not computed
        for (size_t i = 0; i < lb.size(); ++i) {
          // An undefined final metric makes the cost the failure penalty, which the cost
          // bound covers; there is nothing to compare for the metric itself.
          if (lb[i].first == "duration" || std::isnan(final_map[i].second)) continue;
          EXPECT_LE(lb[i].second, final_map[i].second * (1 + 1e-12) + 1e-300)
              << lb[i].first << " at k = " << k;
          ++checked;
        }
        const double lbc = scenario_cost_lower_bound(
            p.objective, metric_lower_bounds(prefix, total, T, truth), {}, p.simulation.duration);
        EXPECT_LE(lbc, scenario_cost(p.objective, r, {}, p.simulation.duration) * (1 + 1e-12));
      }
      const Metrics whole = metric_lower_bounds(tr, total, T, truth);
      EXPECT_NEAR(whole.joint_rmse, r.metrics.joint_rmse, 1e-13 * r.metrics.joint_rmse);
      EXPECT_NEAR(whole.lateral_rmse, r.metrics.lateral_rmse, 1e-13 * r.metrics.lateral_rmse);
      EXPECT_NEAR(whole.wheel_rmse, r.metrics.wheel_rmse, 1e-13 * r.metrics.wheel_rmse);
      EXPECT_NEAR(whole.ee_ise, r.metrics.ee_ise, 1e-13 * r.metrics.ee_ise);
      EXPECT_NEAR(whole.chattering, r.metrics.chattering, 1e-13 * r.metrics.chattering);
      EXPECT_EQ(whole.reversal_fraction, r.metrics.reversal_fraction);
      EXPECT_NEAR(whole.saturation_fraction, r.metrics.saturation_fraction, 1e-13);
    }
  }
  EXPECT_GT(checked, 1000);
}

// Nine candidates around the default gains (mostly completed rollouts, a spread of costs).
Eigen::MatrixXd candidates_around_defaults(const Evaluator& ev) {
  const int n = 9;  // odd: the evaluator's last candidate goes alone, the others in pairs
  Eigen::MatrixXd X(ev.bounds().dimension(), n);
  const Eigen::VectorXd range = ev.bounds().upper - ev.bounds().lower;
  for (int i = 0; i < n; ++i)
    X.col(i) = (ev.initial_point() + range * (0.06 * i - 0.2))
                   .cwiseMax(ev.bounds().lower)
                   .cwiseMin(ev.bounds().upper);
  return X;
}

// Evaluates X with thresholds at the median of its exact costs: candidates below get exactly
// the exact cost, the others a value between the threshold and their exact cost; about half
// must be pruned and some rollouts abandoned.
void expect_exact_below_and_bounds_above(Evaluator& ev, const Eigen::MatrixXd& X,
                                         const Eigen::VectorXd& exact) {
  const auto n = X.cols();
  Eigen::VectorXd sorted = exact, pruned;
  std::sort(sorted.data(), sorted.data() + n);
  const Eigen::VectorXd thr = Eigen::VectorXd::Constant(n, sorted(n / 2));
  const EvaluationStats before = ev.stats();
  ev.evaluate(X, 0, 5, &pruned, &thr);
  int n_pruned = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (exact(i) < thr(i)) {
      EXPECT_EQ(pruned(i), exact(i)) << "candidate " << i;
    } else {
      EXPECT_GE(pruned(i), thr(i)) << "candidate " << i;
      EXPECT_LE(pruned(i), exact(i) * (1 + 1e-12)) << "candidate " << i;
      ++n_pruned;
    }
  }
  EXPECT_GE(n_pruned, n / 2 - 1);
  const EvaluationStats& after = ev.stats();
  EXPECT_GT(after.rollouts_abandoned + after.rollouts_skipped - before.rollouts_abandoned -
                before.rollouts_skipped,
            0);
}

// Candidates whose cost is below their threshold get exactly the unpruned cost; pruned ones
// report a value between the threshold and their true cost.
TEST(Pruning, EvaluatorReportsExactCostsBelowTheThresholdAndBoundsAbove) {
  const TuningProblem p = problem_with_disturbances();
  Evaluator ev(p, 2);
  const Eigen::MatrixXd X = candidates_around_defaults(ev);
  Eigen::VectorXd exact;
  ev.evaluate(X, 0, 5, &exact);
  expect_exact_below_and_bounds_above(ev, X, exact);
  // +inf thresholds change nothing.
  const Eigen::VectorXd inf = Eigen::VectorXd::Constant(X.cols(), INFINITY);
  Eigen::VectorXd again;
  ev.evaluate(X, 0, 5, &again, &inf);
  for (Eigen::Index i = 0; i < X.cols(); ++i) EXPECT_EQ(again(i), exact(i));
}

// Scenario weights (a job's noise draws): a candidate's cost is the weighted mean of the costs
// its scenarios have at weight 1 (the weights change no rollout), and pruning bounds that
// weighted mean: exact below the threshold, between the threshold and the cost above it.
TEST(Pruning, WeightedScenariosArePrunedAgainstTheWeightedMean) {
  const TuningProblem unit = problem_with_disturbances();
  TuningProblem p = unit;
  const std::vector<double> w = {0.25, 3.0, 1.0 / 3.0};
  for (size_t s = 0; s < w.size(); ++s) p.scenarios[s].weight = w[s];
  Evaluator ev(p, 2), ev_unit(unit, 2);
  const Eigen::MatrixXd X = candidates_around_defaults(ev);
  Eigen::VectorXd exact;
  ev.evaluate(X, 0, 5, &exact);
  for (Eigen::Index i = 0; i < X.cols(); ++i) {
    const std::vector<ScenarioScore> per =
        ev_unit.score(ev_unit.params_for(X.col(i)), unit.scenarios, 0, 5, nullptr);
    double num = 0.0, den = 0.0;
    for (size_t s = 0; s < w.size(); ++s) {
      num += w[s] * per[s].cost;
      den += w[s];
    }
    EXPECT_NEAR(exact(i), num / den, 1e-13 * std::abs(num / den)) << "candidate " << i;
  }
  expect_exact_below_and_bounds_above(ev, X, exact);
}

// What the bounded_cost() tests share: the problem, its evaluator, reference and true plants.
struct BoundedSetup {
  TuningProblem p = problem_with_disturbances();
  Evaluator ev{p, 1};
  plant::Model nominal{p.plant};
  PreparedReference ref = prepare_reference(nominal, p.reference, p.simulation);
  std::vector<plant::Model> plants = [this] {
    std::vector<plant::Model> out;
    for (const Scenario& s : p.scenarios) out.push_back(scenario_plant(nominal, s));
    return out;
  }();
  // One candidate's scenarios, constructed and not yet advanced.
  struct Runs {
    std::vector<Trace> traces;
    std::vector<std::unique_ptr<RolloutRun>> runs;
    std::vector<BoundedScenario> sc;
  };
  void make_runs(const controllers::Params& params, Runs& r) const {
    r.traces.resize(plants.size());
    for (size_t s = 0; s < plants.size(); ++s) {
      r.runs.push_back(std::make_unique<RolloutRun>(plants[s], ev.controller(), params,
                                                    p.scenarios[s], ref, p.simulation, r.traces[s],
                                                    false));
      r.sc.push_back({r.runs.back().get(), &plants[s], {}});
    }
  }
};

// bounded_cost() on its own: with an infinite threshold every scenario runs to its end and the
// cost is the aggregate of ordinary rollouts, bit for bit; with a threshold below that cost it
// prunes, reports a value between the threshold and the cost, and abandons what still ran;
// above the cost it returns the exact cost.
TEST(Pruning, BoundedCostIsExactBelowTheThresholdAndABoundAbove) {
  const BoundedSetup f;
  const TuningProblem& p = f.p;
  const Evaluator& ev = f.ev;
  const PreparedReference& ref = f.ref;
  const std::vector<plant::Model>& plants = f.plants;
  const controllers::Params params = ev.params_for(ev.initial_point());
  std::vector<double> per;
  for (size_t s = 0; s < plants.size(); ++s) {
    const RolloutResult r = rollout_prepared(plants[s], ev.controller(), params, p.scenarios[s],
                                             ref, p.simulation, nullptr);
    per.push_back(scenario_cost(p.objective, r, {}, p.simulation.duration));
  }
  const double exact = aggregate_costs(p.objective, per);
  ASSERT_TRUE(std::isfinite(exact));
  auto bounded = [&](double threshold, std::vector<RolloutResult>* results) {
    BoundedSetup::Runs r;
    f.make_runs(params, r);
    return bounded_cost(p.objective, p.simulation, r.sc, threshold, 15, results);
  };
  std::vector<RolloutResult> results;
  const BoundedCost all = bounded(INFINITY, &results);
  EXPECT_FALSE(all.pruned);
  EXPECT_EQ(all.cost, exact);
  for (const RolloutResult& r : results) EXPECT_NE(r.reason, StopReason::kAbandoned);
  const BoundedCost above = bounded(exact * 1.01, &results);
  EXPECT_FALSE(above.pruned);
  EXPECT_EQ(above.cost, exact);
  const BoundedCost below = bounded(exact * 0.5, &results);
  EXPECT_TRUE(below.pruned);
  EXPECT_GE(below.cost, exact * 0.5);
  EXPECT_LE(below.cost, exact * (1 + 1e-12));
  int abandoned = 0;
  for (const RolloutResult& r : results) {
    if (r.reason != StopReason::kAbandoned) continue;
    ++abandoned;
    EXPECT_LT(r.samples, rollout_samples(p.simulation));
    EXPECT_TRUE(std::isnan(r.metrics.joint_rmse));  // not computed for abandoned rollouts
  }
  EXPECT_GT(abandoned, 0);
}

// bounded_cost_pair() gives each of two candidates exactly what bounded_cost() gives it alone
// (cost, pruned flag, every scenario's result), whichever of them is pruned.
TEST(Pruning, BoundedCostPairEqualsTwoSeparateCalls) {
  const BoundedSetup f;
  const TuningProblem& p = f.p;
  const Evaluator& ev = f.ev;
  const std::vector<plant::Model>& plants = f.plants;
  const Eigen::VectorXd x0 = ev.initial_point();
  const controllers::Params params[2] = {ev.params_for(x0),
                                         ev.params_for(x0 + 0.3 * (ev.bounds().upper - x0))};
  using Runs = BoundedSetup::Runs;
  auto make = [&](int c, Runs& r) { f.make_runs(params[c], r); };
  double exact[2];
  for (int c = 0; c < 2; ++c) {
    Runs r;
    make(c, r);
    std::vector<RolloutResult> res;
    exact[c] = bounded_cost(p.objective, p.simulation, r.sc, INFINITY, 15, &res).cost;
    ASSERT_TRUE(std::isfinite(exact[c]));
  }
  const double thresholds[][2] = {{INFINITY, 0.5 * exact[1]},
                                  {0.5 * exact[0], 1.01 * exact[1]},
                                  {0.5 * exact[0], 0.2 * exact[1]}};
  for (const auto& thr : thresholds) {
    BoundedCost alone[2];
    std::vector<RolloutResult> alone_results[2], pair_results[2];
    for (int c = 0; c < 2; ++c) {
      Runs r;
      make(c, r);
      alone[c] = bounded_cost(p.objective, p.simulation, r.sc, thr[c], 15, &alone_results[c]);
    }
    Runs r0, r1;
    make(0, r0);
    make(1, r1);
    const auto both = bounded_cost_pair(p.objective, p.simulation,
                                        {BoundedCandidate{r0.sc, thr[0], &pair_results[0]},
                                         BoundedCandidate{r1.sc, thr[1], &pair_results[1]}},
                                        15);
    for (int c = 0; c < 2; ++c) {
      EXPECT_EQ(both[c].cost, alone[c].cost) << "candidate " << c;
      EXPECT_EQ(both[c].pruned, alone[c].pruned) << "candidate " << c;
      ASSERT_EQ(pair_results[c].size(), alone_results[c].size());
      for (size_t s = 0; s < plants.size(); ++s) {
        const RolloutResult &a = alone_results[c][s], &b = pair_results[c][s];
        EXPECT_EQ(a.reason, b.reason);
        EXPECT_EQ(a.samples, b.samples);
        EXPECT_EQ(a.stop_time, b.stop_time);
        if (!std::isnan(a.metrics.joint_rmse) || !std::isnan(b.metrics.joint_rmse)) {
          EXPECT_EQ(a.metrics.joint_rmse, b.metrics.joint_rmse);
          EXPECT_EQ(a.metrics.effort, b.metrics.effort);
        }
      }
    }
    for (int c = 0; c < 2; ++c) {  // the cases the thresholds were chosen for
      EXPECT_EQ(alone[c].pruned, thr[c] < exact[c]) << "candidate " << c;
    }
  }
}

// A PSO run with pruning equals the unpruned run exactly (best point, cost, history), and
// pruning saved rollouts.
// The run of `type` with pruning (thresholds from the optimizer) against the same run without:
// the same best point, cost, history and final scores, and rollouts abandoned.
void expect_pruned_run_equals_unpruned(const std::string& type, const nlohmann::json& options) {
  const TuningProblem p = problem_with_disturbances();
  OptimizerSpec with, without;
  with.type = without.type = type;
  with.options = without.options = options;
  with.options["prune"] = true;
  without.options["prune"] = false;
  Evaluator e1(p, 2), e2(p, 1);
  const RunResult a = run_tuning(e1, with, 1, 1, 64);
  const RunResult b = run_tuning(e2, without, 1, 1, 64);
  ASSERT_EQ(a.best_x.size(), b.best_x.size());
  for (Eigen::Index j = 0; j < a.best_x.size(); ++j) EXPECT_EQ(a.best_x(j), b.best_x(j));
  EXPECT_EQ(a.summary.best_cost, b.summary.best_cost);
  ASSERT_EQ(a.summary.history.size(), b.summary.history.size());
  for (size_t k = 0; k < a.summary.history.size(); ++k)
    EXPECT_EQ(a.summary.history[k].second, b.summary.history[k].second);
  EXPECT_EQ(a.tuning_cost, b.tuning_cost);
  EXPECT_EQ(b.stats.rollouts_abandoned + b.stats.rollouts_skipped, 0);
  EXPECT_GT(a.stats.rollouts_abandoned + a.stats.rollouts_skipped, 0);
  EXPECT_GT(a.stats.simulated_seconds_saved, b.stats.simulated_seconds_saved);
}

TEST(Pruning, PrunedPsoRunIsBitIdenticalToTheUnprunedRun) {
  expect_pruned_run_equals_unpruned("pso", {{"population", 8}});
}

// Random search keeps the least cost: a candidate whose cost cannot beat the best so far
// changes nothing, so the threshold of every candidate is the best before its batch.
TEST(Pruning, PrunedRandomSearchIsBitIdenticalToTheUnprunedRun) {
  expect_pruned_run_equals_unpruned("random", {{"batch", 8}});
}

}  // namespace
}  // namespace tuner
