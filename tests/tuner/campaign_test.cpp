// Tuning engine: objective formulas, common random numbers, thread-count and resume
// determinism (exact equality), and PSO on a tuning problem with an independently computed
// optimum.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>

#include "short_problem.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/objective.hpp"
#include "tuner/pso.hpp"

namespace tuner {
namespace {

OptimizerSpec small_pso() {
  OptimizerSpec s;
  s.type = "pso";
  s.options = {{"population", 6}};
  return s;
}

TEST(Objective, AggregationsMatchClosedForms) {
  ObjectiveSpec o;
  const std::vector<double> c = {1.0, 4.0, 2.0, 3.0, 10.0};
  o.aggregation = Aggregation::kMean;
  EXPECT_DOUBLE_EQ(aggregate_costs(o, c), 4.0);
  o.aggregation = Aggregation::kWorst;
  EXPECT_DOUBLE_EQ(aggregate_costs(o, c), 10.0);
  o.aggregation = Aggregation::kCvar;
  o.cvar_level = 0.6;  // worst 40 % of 5 = 2 scenarios: (10 + 4) / 2
  EXPECT_DOUBLE_EQ(aggregate_costs(o, c), 7.0);
  o.cvar_level = 0.7;  // worst 1.5 scenarios: (10 + 0.5 * 4) / 1.5
  EXPECT_DOUBLE_EQ(aggregate_costs(o, c), 8.0);
}

// Weights: a scenario of weight w counts as w copies of itself. With integer weights the
// weighted aggregates equal the unweighted ones of the list with each cost repeated w times;
// equal weights of any size change nothing; N draws of weight 1/N count as one scenario.
TEST(Objective, WeightedAggregationsCountAScenarioOfWeightWAsWCopies) {
  ObjectiveSpec o;
  const std::vector<double> c = {1.0, 4.0, 2.0, 3.0, 10.0}, w = {2, 1, 3, 1, 1};
  std::vector<double> repeated;
  for (size_t i = 0; i < c.size(); ++i) repeated.insert(repeated.end(), std::size_t(w[i]), c[i]);
  const std::vector<double> equal(c.size(), 0.37);
  for (Aggregation a : {Aggregation::kMean, Aggregation::kWorst, Aggregation::kCvar}) {
    o.aggregation = a;
    for (double level : {0.0, 0.5, 0.6, 0.7, 0.9}) {
      o.cvar_level = level;
      EXPECT_NEAR(aggregate_costs(o, c, w), aggregate_costs(o, repeated), 1e-12)
          << to_string(a) << " level " << level;
      EXPECT_NEAR(aggregate_costs(o, c, equal), aggregate_costs(o, c), 1e-12) << to_string(a);
    }
  }
  // Mean: (2*1 + 4 + 3*2 + 3 + 10) / 8 = 25 / 8 by hand.
  o.aggregation = Aggregation::kMean;
  EXPECT_DOUBLE_EQ(aggregate_costs(o, c, w), 25.0 / 8.0);
  // Three draws of weight 1/3 of one scenario beside another of weight 1: (5 + (1+2+6)/3) / 2.
  const std::vector<double> draws = {5.0, 1.0, 2.0, 6.0}, third = {1.0, 1 / 3.0, 1 / 3.0, 1 / 3.0};
  EXPECT_NEAR(aggregate_costs(o, draws, third), 4.0, 1e-14);
  // CVaR at 0.8 of 8 weight units: the worst 1.6 units are 10 (1) and 0.6 of 4: (10 + 2.4) / 1.6.
  o.aggregation = Aggregation::kCvar;
  o.cvar_level = 0.8;
  EXPECT_NEAR(aggregate_costs(o, c, w), 12.4 / 1.6, 1e-12);
  EXPECT_THROW(aggregate_costs(o, c, std::vector<double>{1.0, 2.0}), std::invalid_argument);
}

TEST(Objective, EarlierFailureCostsMoreAndAllFailuresRankBehindP) {
  ObjectiveSpec o;
  RolloutResult early, late;
  early.reason = late.reason = StopReason::kStateOutOfBounds;
  early.stop_time = 0.2;
  late.stop_time = 1.6;
  const double ce = scenario_cost(o, early, {}, 2.0), cl = scenario_cost(o, late, {}, 2.0);
  EXPECT_GT(ce, cl);
  EXPECT_GE(cl, o.failure_penalty);
  EXPECT_TRUE(std::isfinite(ce));
  EXPECT_NEAR(ce, o.failure_penalty * 1.9, 1e-12);
}

TEST(Objective, NormalisedTermsAndHinges) {
  ObjectiveSpec o;
  o.terms = {{"joint_rmse", 2.0}, {"chattering", 0.0}};
  o.chattering = {100.0, 3.0};
  RolloutResult r;
  r.metrics.joint_rmse = 0.5;
  r.metrics.chattering = 150.0;
  const std::vector<double> ref = {0.25, 1.0};
  // Normalised terms are divided by the sum of the weights (2): 1 = as good as the reference.
  EXPECT_DOUBLE_EQ(scenario_cost(o, r, ref, 2.0), (2.0 * 0.5 / 0.25) / 2.0 + 3.0 * 0.5);
  std::string why;
  o.terms.push_back({"no_such_metric", 1.0});
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("terms[2].metric"), std::string::npos) << why;
}

TEST(Objective, TheReferenceItselfCostsOneWhateverTheWeights) {
  ObjectiveSpec o;
  o.terms = {{"joint_rmse", 3.0}, {"base_rmse", 0.5}};
  RolloutResult r;
  r.metrics.joint_rmse = 2e-3;
  r.metrics.base_rmse = 7e-4;
  const std::vector<double> ref = {2e-3, 7e-4};
  EXPECT_DOUBLE_EQ(scenario_cost(o, r, ref, 4.0), 1.0);
}

TEST(Objective, FloorsInPhysicalUnitsScaleWithTheMetric) {
  ObjectiveSpec o;
  o.terms = {{"joint_rmse", 1.0}, {"base_iae", 1.0},          {"ee_ise", 1.0},
             {"joint_itae", 1.0}, {"rise_time", 1.0},         {"overshoot_percent", 1.0},
             {"effort", 1.0},     {"reversal_fraction", 1.0}, {"lateral_rmse", 1.0, 5e-3}};
  const double T = 4.0;
  EXPECT_DOUBLE_EQ(term_floor(o, 0, T), 1e-4);                // rad
  EXPECT_DOUBLE_EQ(term_floor(o, 1, T), 1e-4 * T);            // m s
  EXPECT_DOUBLE_EQ(term_floor(o, 2, T), 1e-8 * T);            // m^2 s
  EXPECT_DOUBLE_EQ(term_floor(o, 3, T), 0.5 * 1e-4 * T * T);  // rad s^2
  EXPECT_DOUBLE_EQ(term_floor(o, 4, T), 1e-3);                // s
  EXPECT_DOUBLE_EQ(term_floor(o, 5, T), 0.1);                 // %
  EXPECT_DOUBLE_EQ(term_floor(o, 6, T), 1e-4 * T);            // N^2 m^2 s
  EXPECT_DOUBLE_EQ(term_floor(o, 7, T), 1e-3);                // -
  EXPECT_DOUBLE_EQ(term_floor(o, 8, T), 5e-3);                // the term's own floor
  o.floors.angle = 2e-4;
  EXPECT_DOUBLE_EQ(term_floor(o, 3, T), 0.5 * 2e-4 * T * T);
}

TEST(Objective, ARoundOffReferenceDoesNotDominateAndSubFloorErrorsCountAsTheFloor) {
  ObjectiveSpec o;  // joint_rmse + lateral_rmse, floors 1e-4 rad and 1e-4 m
  RolloutResult r;
  r.metrics.joint_rmse = 5e-4;
  r.metrics.lateral_rmse = 1e-18;  // round-off: a straight run that nothing pushes sideways
  const std::vector<double> ref = {1e-3, 3e-19};
  // (5e-4 / 1e-3 + 1e-4 / 1e-4) / 2: the unexcited lateral term costs 1, not 1e-18 / 3e-19.
  EXPECT_DOUBLE_EQ(scenario_cost(o, r, ref, 2.0), (0.5 + 1.0) / 2.0);
  // No reward below the floor: 1e-9 rad costs what 1e-4 rad costs.
  RolloutResult better = r;
  better.metrics.joint_rmse = 1e-9;
  RolloutResult at_floor = r;
  at_floor.metrics.joint_rmse = 1e-4;
  EXPECT_EQ(scenario_cost(o, better, ref, 2.0), scenario_cost(o, at_floor, ref, 2.0));
}

TEST(Objective, APeriodTwoLimitCycleCostsMoreThanSmoothControlOfEqualTracking) {
  ObjectiveSpec o;  // default penalties: saturation (0.02, 1) and reversal (0.1, 1) hinges on
  RolloutResult smooth, cycling;
  smooth.metrics.joint_rmse = cycling.metrics.joint_rmse = 2e-4;
  smooth.metrics.lateral_rmse = cycling.metrics.lateral_rmse = 3e-4;
  cycling.metrics.reversal_fraction = 0.999;  // torque reverses at every step
  cycling.metrics.saturation_fraction = 0.33;
  const std::vector<double> ref = {1e-3, 1e-3};
  const double cs = scenario_cost(o, smooth, ref, 2.0), cc = scenario_cost(o, cycling, ref, 2.0);
  EXPECT_DOUBLE_EQ(cs, (0.2 + 0.3) / 2.0);
  EXPECT_DOUBLE_EQ(cc, cs + (0.999 / 0.1 - 1.0) + (0.33 / 0.02 - 1.0));
  EXPECT_GT(cc, 10.0 * cs);
}

TEST(Evaluator, CommonRandomNumbersWithinABatch) {
  const TuningProblem p = short_problem();
  Evaluator ev(p, 2);
  Eigen::MatrixXd X(3, 3);
  X.col(0) = ev.initial_point();
  X.col(1) = ev.initial_point();
  X.col(2) = ev.initial_point();
  Eigen::VectorXd c0, c1;
  ev.evaluate(X, 0, 0, &c0);
  EXPECT_EQ(c0(0), c0(1));  // same gains, same draws: identical cost
  EXPECT_EQ(c0(1), c0(2));
  ev.evaluate(X, 0, 1, &c1);
  EXPECT_NE(c0(0), c1(0));  // another batch draws other noise
}

void expect_same_run(const RunResult& a, const RunResult& b) {
  ASSERT_EQ(a.summary.history.size(), b.summary.history.size());
  for (size_t i = 0; i < a.summary.history.size(); ++i) {
    EXPECT_EQ(a.summary.history[i].first, b.summary.history[i].first);
    EXPECT_EQ(a.summary.history[i].second, b.summary.history[i].second);  // exact
  }
  ASSERT_EQ(a.best_x.size(), b.best_x.size());
  for (int i = 0; i < a.best_x.size(); ++i) EXPECT_EQ(a.best_x(i), b.best_x(i));
  EXPECT_EQ(a.tuning_cost, b.tuning_cost);
  EXPECT_EQ(a.validation_cost, b.validation_cost);
  EXPECT_EQ(a.stats.candidates, b.stats.candidates);
  EXPECT_EQ(a.stats.rollouts, b.stats.rollouts);
  EXPECT_EQ(a.stats.candidates, b.stats.candidates);
  EXPECT_EQ(a.stats.rollouts_stopped_early, b.stats.rollouts_stopped_early);
  EXPECT_EQ(a.stats.simulated_seconds, b.stats.simulated_seconds);  // exact
  EXPECT_EQ(a.stats.simulated_seconds_saved, b.stats.simulated_seconds_saved);
}

TEST(Campaign, BitIdenticalWhateverTheThreadCount) {
  const TuningProblem p = short_problem();
  std::vector<RunResult> runs;
  for (int threads : {1, 2, 4}) {
    Evaluator ev(p, threads);
    EXPECT_EQ(ev.threads_requested(), threads);
    EXPECT_EQ(ev.threads_used(),
              std::min(threads, static_cast<int>(tbb::global_control::active_value(
                                    tbb::global_control::max_allowed_parallelism))));
    runs.push_back(run_tuning(ev, small_pso(), 3, 0, 18));
  }
  expect_same_run(runs[0], runs[1]);
  expect_same_run(runs[0], runs[2]);
  EXPECT_EQ(runs[0].summary.evaluations, 18);
  EXPECT_TRUE(std::isfinite(runs[0].validation_cost));
}

TEST(Campaign, ResumedRunIsBitIdenticalToUninterrupted) {
  const TuningProblem p = short_problem();
  Evaluator ev_full(p, 2);
  const RunResult full = run_tuning(ev_full, small_pso(), 5, 0, 24);

  nlohmann::json checkpoint;
  std::atomic<bool> stop{false};
  RunControl ctl;
  ctl.stop = &stop;
  ctl.on_checkpoint = [&](const nlohmann::json& c) {
    checkpoint = nlohmann::json::parse(c.dump());  // through text, as on disk
    if (c["batch"].get<int>() == 2) stop = true;
  };
  Evaluator ev_a(p, 1);
  const RunResult part = run_tuning(ev_a, small_pso(), 5, 0, 24, ctl);
  EXPECT_TRUE(part.interrupted);
  ASSERT_EQ(checkpoint["batch"].get<int>(), 2);

  Evaluator ev_b(p, 4);  // a new process, another thread count
  RunControl resume;
  resume.resume_from = checkpoint;
  const RunResult rest = run_tuning(ev_b, small_pso(), 5, 0, 24, resume);
  EXPECT_FALSE(rest.interrupted);
  expect_same_run(full, rest);
}

TEST(Campaign, WorkCountersOfARunDoNotDependOnEarlierRuns) {
  // A campaign reuses one Evaluator; a resumed campaign starts the later runs on a fresh one.
  const TuningProblem p = short_problem();
  Evaluator reused(p, 2), fresh(p, 2);
  (void)run_tuning(reused, small_pso(), 1, 0, 12);
  const RunResult second = run_tuning(reused, small_pso(), 2, 1, 12);
  const RunResult alone = run_tuning(fresh, small_pso(), 2, 1, 12);
  expect_same_run(second, alone);
}

TEST(Campaign, EveryOptimizerTypeRunsOnTheSameBudget) {
  const TuningProblem p = short_problem();
  Evaluator ev(p, 2);
  for (const auto& [type, opts] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"pso", {{"population", 4}}},
           {"ssa", {{"population", 4}}},
           {"random", {{"batch", 4}}},
           {"nlopt", {{"algorithm", "LN_BOBYQA"}}}}) {
    OptimizerSpec s;
    s.type = type;
    s.options = opts;
    const RunResult r = run_tuning(ev, s, 1, 0, 12);
    EXPECT_LE(r.summary.evaluations, 12) << type;
    EXPECT_GE(r.summary.evaluations, 8) << type;
    EXPECT_TRUE(std::isfinite(r.tuning_cost)) << type;
  }
  OptimizerSpec bad;
  bad.type = "pso";
  bad.options = {{"populaton", 4}};
  try {
    run_tuning(ev, bad, 1, 0, 12);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pso.populaton: unknown option"), std::string::npos)
        << e.what();
  }
}

// PSO on a problem with a known optimum: the derivative gain of a PD loop on a double
// integrator x'' = u, u = -x - kd x', minimising ITAE of the unit initial condition response
// over 20 s. The optimum is computed independently from the closed-form response on a fine grid
// of kd; PSO only sees an RK4 simulation of the loop.
double itae_closed_form(double kd) {
  const double z = kd / 2.0;  // wn = 1
  double J = 0.0;
  const double h = 1e-3;
  for (int k = 1; k <= 20000; ++k) {
    const double t = k * h;
    double e;
    if (z < 1.0) {
      const double wd = std::sqrt(1 - z * z);
      e = std::exp(-z * t) * (std::cos(wd * t) + z / wd * std::sin(wd * t));
    } else if (z == 1.0) {
      e = std::exp(-t) * (1 + t);
    } else {
      const double r = std::sqrt(z * z - 1), s1 = -z + r, s2 = -z - r;
      e = (s2 * std::exp(s1 * t) - s1 * std::exp(s2 * t)) / (s2 - s1);
    }
    J += h * t * std::abs(e);
  }
  return J;
}

double itae_simulated(double kd) {
  double x = 1, v = 0, J = 0;
  const double h = 1e-3;
  auto f = [&](double xx, double vv) { return -xx - kd * vv; };
  for (int k = 0; k < 20000; ++k) {
    const double t = k * h;
    const double k1x = v, k1v = f(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = f(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = f(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = f(x + h * k3x, v + h * k3v);
    x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    J += h * (t + h) * std::abs(x);
  }
  return J;
}

TEST(Campaign, PsoFindsTheItaeOptimalDerivativeGain) {
  double best_kd = 0, best = 1e300;
  for (int i = 0; i <= 4000; ++i) {
    const double kd = 0.2 + i * (3.0 - 0.2) / 4000;
    const double J = itae_closed_form(kd);
    if (J < best) {
      best = J;
      best_kd = kd;
    }
  }
  PsoOptions o;
  o.population = 10;
  o.max_iterations = 15;
  o.seed = 4;
  PsoOptimizer pso(Bounds{Eigen::VectorXd::Constant(1, 0.2), Eigen::VectorXd::Constant(1, 3.0), {}},
                   o);
  const Summary s = minimize(pso, [](const Eigen::MatrixXd& X, Eigen::VectorXd* c) {
    c->resize(X.cols());
    for (int i = 0; i < X.cols(); ++i) (*c)(i) = itae_simulated(X(0, i));
  });
  EXPECT_NEAR(s.best_x(0), best_kd, 0.01) << "closed-form optimum kd = " << best_kd;
}

}  // namespace
}  // namespace tuner

namespace tuner {
namespace {

TEST(Evaluator, RbfFitPoolsTheSamplesOfEveryTuningScenario) {
  TuningProblem p = short_problem();  // nominal and noisy tuning scenarios, 0.3 s each
  p.controller_settings.rbf.enabled = true;
  p.controller_settings.rbf.weight_norm_bound = 1e6;  // compare unscaled fits
  p.rbf_fit = RbfFitMode::kFinal;
  Evaluator ev(p, 1);
  const controllers::Params start = ev.params_for(ev.initial_point());
  std::vector<RbfFitSummary> summaries;
  const controllers::Params fitted = ev.fit_rbf(start, &summaries);
  const int samples = rollout_samples(p.simulation);
  ASSERT_EQ(summaries.size(), static_cast<size_t>(ev.controller().num_channels()));
  // The same fit, computed independently: one rollout per scenario with the fit's draws, the
  // samples side by side, fit_rbf_weights on them.
  std::vector<Trace> traces(p.scenarios.size());
  const plant::Model nominal(p.plant);
  for (size_t s = 0; s < p.scenarios.size(); ++s) {
    traces[s].record_rbf = true;
    const Scenario d = scenario_with_draws(p.scenarios[s], p.job_seed, 0, ~std::uint64_t{0} - 1, s);
    rollout(nominal, ev.controller(), start, d, p.reference, p.simulation, &traces[s]);
  }
  int compared = 0;
  for (int c = 0; c < ev.controller().num_channels(); ++c) {
    EXPECT_EQ(summaries[static_cast<size_t>(c)].samples,
              static_cast<int>(p.scenarios.size()) * (samples - 1));
    Eigen::MatrixXd X0, X1;
    Eigen::VectorXd y0, y1;
    rbf_fit_samples(traces[0], c, &X0, &y0);
    rbf_fit_samples(traces[1], c, &X1, &y1);
    Eigen::MatrixXd X(X0.rows(), X0.cols() + X1.cols());
    X << X0, X1;
    Eigen::VectorXd y(y0.size() + y1.size());
    y << y0, y1;
    const controllers::RbfParams& r0 = fitted.rbf[static_cast<size_t>(c)];
    Eigen::MatrixXd centres = r0.centres;
    Eigen::VectorXd widths = r0.widths;
    Eigen::VectorXd weights = Eigen::VectorXd::Zero(r0.widths.size());
    const RbfFitSummary s = fit_rbf_weights(X, y, &centres, &widths, &weights, p.rbf_fit_options);
    ASSERT_TRUE(s.IsSolutionUsable());
    if (weights.norm() <= p.controller_settings.rbf.weight_norm_bound) {  // else scaled down
      EXPECT_EQ(weights, r0.initial_weights) << "channel " << c;
      ++compared;
    }
  }
  EXPECT_GT(compared, 0);
}

TEST(Evaluator, TheFinalRbfFitIsKeptOnlyWhenItDoesNotRaiseTheCost) {
  // The decision against the two costs computed here by score(): the returned params are the
  // cheaper of the given and the fitted ones (the fitted on a tie), and each cost is the one
  // its params score under the same draws.
  TuningProblem p = short_problem();
  p.controller_settings.rbf.enabled = true;
  p.rbf_fit = RbfFitMode::kFinal;
  Evaluator ev(p, 1);
  const controllers::Params start = ev.params_for(ev.initial_point());
  const Evaluator::RbfFitDecision d = ev.fit_rbf_if_not_worse(start, 3, kFinalScoreBatch, nullptr);
  const controllers::Params fitted = ev.fit_rbf(start, nullptr);
  double without = 0.0, with = 0.0, chosen = 0.0;
  (void)ev.score(start, p.scenarios, 3, kFinalScoreBatch, &without);
  (void)ev.score(fitted, p.scenarios, 3, kFinalScoreBatch, &with);
  (void)ev.score(d.params, p.scenarios, 3, kFinalScoreBatch, &chosen);
  EXPECT_EQ(d.cost_without, without);
  EXPECT_EQ(d.cost_with, with);
  EXPECT_EQ(d.kept, with <= without);
  EXPECT_EQ(chosen, std::min(with, without));
  EXPECT_EQ(d.cost(), chosen);
  // A run with rbf_fit final reports the decision and scores the params it chose.
  const RunResult r = run_tuning(ev, small_pso(), 1, 0, 8);
  ASSERT_TRUE(r.rbf_fit_decision.has_value());
  EXPECT_EQ(r.tuning_cost, r.rbf_fit_decision->kept ? r.rbf_fit_decision->cost_with
                                                    : r.rbf_fit_decision->cost_without);
}

}  // namespace
}  // namespace tuner
