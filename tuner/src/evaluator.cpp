#include "tuner/evaluator.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <thread>

#include "common/random.hpp"
#include "tuner/pair_executor.hpp"
#include "tuner/pruning.hpp"

namespace tuner {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Scenario s's reference controller values (empty when the objective does not normalise).
std::span<const double> reference_of(const std::vector<std::vector<double>>& values, size_t s) {
  return values.empty() ? std::span<const double>() : std::span<const double>(values[s]);
}

}  // namespace

RbfFitMode rbf_fit_mode_from_string(const std::string& name) {
  if (name == "none") return RbfFitMode::kNone;
  if (name == "final") return RbfFitMode::kFinal;
  if (name == "every_evaluation") return RbfFitMode::kEveryEvaluation;
  throw std::invalid_argument("unknown RBF fit mode \"" + name +
                              "\": allowed values are none, final, every_evaluation");
}

std::string to_string(RbfFitMode m) {
  switch (m) {
    case RbfFitMode::kNone:
      return "none";
    case RbfFitMode::kFinal:
      return "final";
    case RbfFitMode::kEveryEvaluation:
      return "every_evaluation";
  }
  return "unknown";
}

Scenario scenario_with_draws(const Scenario& s, std::uint64_t seed, std::uint64_t run,
                             std::uint64_t batch, std::size_t index) {
  Scenario d = s;
  const std::uint64_t base = s.noise_seed;  // a scenario's own seed shifts its streams
  const auto place = static_cast<std::uint64_t>(s.stream_index >= 0 ? s.stream_index : index);
  auto key = [&](std::uint64_t stream) {
    if (s.draw == 0) return common::stream_key({seed, run, batch, place, base, stream});
    return common::stream_key(
        {seed, run, batch, place, base, stream, static_cast<std::uint64_t>(s.draw)});
  };
  d.noise_seed = key(1);
  d.env.wind.seed = key(2);
  return d;
}

void add_stats(EvaluationStats* total, const EvaluationStats& part) {
  total->candidates += part.candidates;
  total->rollouts += part.rollouts;
  total->rollouts_stopped_early += part.rollouts_stopped_early;
  total->rollouts_abandoned += part.rollouts_abandoned;
  total->rollouts_skipped += part.rollouts_skipped;
  total->simulated_seconds += part.simulated_seconds;
  total->simulated_seconds_saved += part.simulated_seconds_saved;
}

struct Evaluator::Impl {
  std::vector<plant::Model> true_plants;        // per tuning scenario
  std::vector<plant::Model> validation_plants;  // per validation scenario
  PreparedReference reference;
  std::unique_ptr<tbb::task_arena> arena;
  std::unique_ptr<controllers::Controller> reference_controller;
};

Evaluator::Evaluator(const TuningProblem& problem, int threads)
    : problem_(&problem),
      executor_(std::make_shared<LocalPairExecutor>()),
      impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!problem.objective.IsValid(&why)) throw std::invalid_argument("objective." + why);
  if (!problem.simulation.IsValid(&why)) throw std::invalid_argument("simulation." + why);
  if (problem.scenarios.empty())
    throw std::invalid_argument("scenarios: at least one tuning scenario is needed");
  for (size_t i = 0; i < problem.scenarios.size(); ++i)
    if (!problem.scenarios[i].IsValid(&why))
      throw std::invalid_argument("scenarios[" + std::to_string(i) + "]." + why);
  const plant::Model nominal(problem.plant);
  controllers::ControllerSettings cs = problem.controller_settings;
  cs.control_period = problem.simulation.control_period;
  controller_ = controllers::make_controller(problem.controller_type, nominal, cs);

  // Tuned parameters and their bounds.
  const auto& info = controller_->parameters();
  base_ = problem.base_params.values.empty() ? controller_->default_params() : problem.base_params;
  if (base_.values.size() != info.size())
    throw std::invalid_argument("base_params: expected " + std::to_string(info.size()) +
                                " values, got " + std::to_string(base_.values.size()));
  std::vector<std::string> names = problem.tuned;
  if (names.empty())
    for (const auto& p : info) names.push_back(p.name);
  Eigen::VectorXd lo(static_cast<Eigen::Index>(names.size())), hi(lo.size());
  std::vector<bool> logs;
  for (size_t k = 0; k < names.size(); ++k) {
    const int idx = controller_->parameter_index(names[k]);
    if (idx < 0)
      throw std::invalid_argument("tuned[" + std::to_string(k) + "]: \"" + names[k] +
                                  "\" is not a parameter of " + problem.controller_type);
    const auto& p = info[static_cast<size_t>(idx)];
    double l = p.lower, u = p.upper;
    bool lg = p.log_scale;
    for (const auto& o : problem.bounds)
      if (o.name == names[k]) {
        l = o.lower;
        u = o.upper;
        lg = o.log_scale;
      }
    lo(static_cast<Eigen::Index>(k)) = l;
    hi(static_cast<Eigen::Index>(k)) = u;
    logs.push_back(lg);
    tuned_index_.push_back(idx);
  }
  tuned_names_ = names;
  bounds_ = Bounds{lo, hi, logs};
  if (!bounds_.IsValid(&why)) throw std::invalid_argument(why);

  // Threads: an arena of the requested size; the count actually available is reported.
  const int cores = tbb::info::default_concurrency();
  threads_requested_ = threads;
  const int arena_size = threads <= 0 ? cores : threads;
  impl_->arena = std::make_unique<tbb::task_arena>(arena_size);
  // What can actually run at once: the arena, capped by TBB's global worker limit (the machine's
  // cores unless a global_control says otherwise).
  const int allowed = static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  threads_used_ = std::min(arena_size, allowed);

  for (const Scenario& s : problem.scenarios)
    impl_->true_plants.push_back(scenario_plant(nominal, s));
  for (const Scenario& s : problem.validation)
    impl_->validation_plants.push_back(scenario_plant(nominal, s));
  impl_->reference = prepare_reference(nominal, problem.reference, problem.simulation);

  if (problem.objective.normalise) {
    controllers::ControllerSettings rs = problem.reference_controller_settings;
    rs.control_period = problem.simulation.control_period;
    impl_->reference_controller =
        controllers::make_controller(problem.reference_controller_type, nominal, rs);
    const controllers::Params rp = impl_->reference_controller->default_params();
    auto values_for = [&](const std::vector<Scenario>& ss,
                          const std::vector<plant::Model>& plants) {
      for (size_t s = 0; s < ss.size(); ++s) {
        const Scenario d = scenario_with_draws(ss[s], problem.job_seed, 0, ~std::uint64_t{0}, s);
        const RolloutResult r = rollout_prepared(plants[s], *impl_->reference_controller, rp, d,
                                                 impl_->reference, problem.simulation, nullptr);
        std::vector<double> v;
        for (const auto& t : problem.objective.terms) {
          const double m = metric_value(r.metrics, t.metric);
          // A failed or undefined reference value falls back to 1 (the term is then absolute).
          v.push_back(r.completed() && std::isfinite(m) ? m : 1.0);
        }
        reference_values_.push_back(v);
      }
    };
    values_for(problem.scenarios, impl_->true_plants);
    values_for(problem.validation, impl_->validation_plants);
  }
}

Evaluator::~Evaluator() = default;

Eigen::VectorXd Evaluator::initial_point() const {
  Eigen::VectorXd x(static_cast<Eigen::Index>(tuned_index_.size()));
  for (size_t k = 0; k < tuned_index_.size(); ++k)
    x(static_cast<Eigen::Index>(k)) = std::clamp(base_.values[static_cast<size_t>(tuned_index_[k])],
                                                 bounds_.lower(static_cast<Eigen::Index>(k)),
                                                 bounds_.upper(static_cast<Eigen::Index>(k)));
  return x;
}

controllers::Params Evaluator::params_for(const Eigen::VectorXd& x) const {
  if (x.size() != static_cast<Eigen::Index>(tuned_index_.size()))
    throw std::invalid_argument("params_for: expected " + std::to_string(tuned_index_.size()) +
                                " values, got " + std::to_string(x.size()));
  controllers::Params p = base_;
  for (size_t k = 0; k < tuned_index_.size(); ++k)
    p.values[static_cast<size_t>(tuned_index_[k])] = x(static_cast<Eigen::Index>(k));
  return p;
}

PreparedBatch Evaluator::prepare_batch(const Eigen::MatrixXd& X, std::uint64_t run,
                                       std::uint64_t batch,
                                       const Eigen::VectorXd* prune_above) const {
  const TuningProblem& pb = *problem_;
  if (X.rows() != static_cast<Eigen::Index>(tuned_index_.size()))
    throw std::invalid_argument("evaluate: expected candidates with " +
                                std::to_string(tuned_index_.size()) + " rows, got " +
                                std::to_string(X.rows()));
  PreparedBatch b;
  b.run = run;
  b.batch = batch;
  b.candidates = static_cast<int>(X.cols());
  b.scenarios = static_cast<int>(pb.scenarios.size());
  for (int i = 0; i < b.candidates; ++i) b.params.push_back(params_for(X.col(i)));
  for (int s = 0; s < b.scenarios; ++s)
    b.draws.push_back(scenario_with_draws(pb.scenarios[static_cast<size_t>(s)], pb.job_seed, run,
                                          batch, static_cast<size_t>(s)));
  if (pb.rbf_fit == RbfFitMode::kEveryEvaluation) {
    b.unit = b.scenarios;
    b.fitted = std::make_unique<std::once_flag[]>(static_cast<size_t>(b.candidates));
  }
  if (prune_above != nullptr && prune_above->size() != X.cols())
    throw std::invalid_argument("evaluate: prune_above has " + std::to_string(prune_above->size()) +
                                " values for " + std::to_string(X.cols()) + " candidates");
  if (prune_above != nullptr && (prune_above->array() < kInf).any()) {
    b.thresholds.assign(prune_above->data(), prune_above->data() + prune_above->size());
    // NaN until run_pairs writes it: evaluate() checks that every candidate was costed.
    b.costs.assign(static_cast<size_t>(b.candidates), std::numeric_limits<double>::quiet_NaN());
    // Candidates two at a time (bounded_cost_pair(): each outcome as bounded_cost() alone),
    // unless that would leave threads idle (fewer than two candidates per thread).
    const int group = b.candidates >= 2 * threads_used_ * processes() ? 2 : 1;
    b.unit = group * b.scenarios;
  }
  return b;
}

namespace {

// run_pairs' poll inside a rollout: never abandons it, so the rollout is bit-identical to one
// without a monitor (tuner/rollout.hpp).
class PollMonitor final : public RolloutMonitor {
 public:
  explicit PollMonitor(const std::function<void()>& poll)
      : RolloutMonitor(Evaluator::kPollSamples), poll_(poll) {}
  bool abandon(const Trace& /*trace*/) override {
    poll_();
    return false;
  }

 private:
  const std::function<void()>& poll_;
};

}  // namespace

void Evaluator::run_pairs(PreparedBatch& b, const std::function<bool(int*, int*)>& take,
                          std::span<RolloutResult> out, const std::function<void()>& poll) {
  if (out.size() != static_cast<size_t>(b.pairs()))
    throw std::invalid_argument("run_pairs: expected " + std::to_string(b.pairs()) +
                                " result slots, got " + std::to_string(out.size()));
  // The arena runs execute()'s functor on this thread, which then runs tasks of the group in
  // wait() (the arena reserves its slot for it), so this thread runs pairs too. Were it to run
  // none, poll would just not be called until run_pairs returns: no result depends on it.
  const std::thread::id caller = std::this_thread::get_id();
  auto pull = [&] {
    const bool polls = poll && std::this_thread::get_id() == caller;
    PollMonitor monitor(poll);
    int k0 = 0, k1 = 0;
    // Pair k's rollout (candidate k / scenarios, scenario k % scenarios), its parameters fitted
    // first when the batch fits per candidate.
    auto spec = [&](int k) {
      const size_t i = static_cast<size_t>(k / b.scenarios),
                   s = static_cast<size_t>(k % b.scenarios);
      if (b.fitted)
        std::call_once(b.fitted[i], [&] { b.params[i] = fit_rbf(b.params[i], nullptr); });
      return RolloutSpec{&impl_->true_plants[s], controller_.get(),    &b.params[i], &b.draws[s],
                         &impl_->reference,      &problem_->simulation};
    };
    RolloutMonitor* m = polls ? &monitor : nullptr;
    const std::function<void()> none;
    // Candidates i0 <= i < i1 of a pruning batch, two at a time (the last one alone if odd).
    auto bounded = [&](int i0, int i1) {
      const int ns = b.scenarios;
      const int period = std::max(1, rollout_samples(problem_->simulation) / kPrunePeriods);
      thread_local std::vector<Trace> traces;  // reused: no allocation per candidate
      thread_local std::array<std::vector<RolloutResult>, 2> results;
      if (traces.size() < static_cast<size_t>(2 * ns)) traces.resize(static_cast<size_t>(2 * ns));
      for (int first = i0; first < i1; first += 2) {
        const int members = std::min(2, i1 - first);
        std::vector<std::unique_ptr<RolloutRun>> runs;
        std::vector<BoundedScenario> scenarios;  // candidate first + c: [c * ns, (c + 1) * ns)
        for (int c = 0; c < members; ++c) {
          const auto i = static_cast<size_t>(first + c);
          if (b.fitted)
            std::call_once(b.fitted[i], [&] { b.params[i] = fit_rbf(b.params[i], nullptr); });
          for (int s = 0; s < ns; ++s) {
            const auto u = static_cast<size_t>(s);
            const plant::Model& truth = impl_->true_plants[u];
            runs.push_back(std::make_unique<RolloutRun>(
                truth, *controller_, b.params[i], b.draws[u], impl_->reference,
                problem_->simulation, traces[static_cast<size_t>(c * ns + s)], false));
            scenarios.push_back(
                {runs.back().get(), &truth, reference_of(reference_values_, u), b.draws[u].weight});
          }
        }
        auto of = [&](int c) {
          return std::span<const BoundedScenario>(scenarios).subspan(static_cast<size_t>(c * ns),
                                                                     static_cast<size_t>(ns));
        };
        auto threshold = [&](int c) { return b.thresholds[static_cast<size_t>(first + c)]; };
        const std::function<void()>& step = polls ? poll : none;
        std::array<double, 2> cost{};
        if (members == 2) {
          const auto both = bounded_cost_pair(problem_->objective, problem_->simulation,
                                              {BoundedCandidate{of(0), threshold(0), &results[0]},
                                               BoundedCandidate{of(1), threshold(1), &results[1]}},
                                              period, step);
          cost = {both[0].cost, both[1].cost};
        } else {
          cost[0] = bounded_cost(problem_->objective, problem_->simulation, of(0), threshold(0),
                                 period, &results[0], step)
                        .cost;
        }
        for (int c = 0; c < members; ++c) {
          const auto i = static_cast<size_t>(first + c);
          b.costs[i] = cost[static_cast<size_t>(c)];
          for (int s = 0; s < ns; ++s)
            out[i * static_cast<size_t>(ns) + static_cast<size_t>(s)] =
                std::move(results[static_cast<size_t>(c)][static_cast<size_t>(s)]);
        }
        if (polls) poll();
      }
    };
    while (take(&k0, &k1)) {
      if (b.prunes()) {
        if (k0 % b.scenarios != 0 || (k1 % b.scenarios != 0 && k1 != b.pairs()))
          throw std::logic_error("run_pairs: a pruning batch takes whole candidates, got pairs " +
                                 std::to_string(k0) + " to " + std::to_string(k1));
        bounded(k0 / b.scenarios, k1 / b.scenarios);
        continue;
      }
      // Two pairs at a time, advanced together (rollout_pair_prepared(): the same results as
      // one at a time); an odd one out alone.
      int k = k0;
      for (; k + 1 < k1; k += 2) {
        const RolloutSpec x = spec(k), y = spec(k + 1);
        auto both = rollout_pair_prepared(x, y, m);
        out[static_cast<size_t>(k)] = std::move(both[0]);
        out[static_cast<size_t>(k + 1)] = std::move(both[1]);
        if (polls) poll();
      }
      if (k < k1) {
        const RolloutSpec x = spec(k);
        out[static_cast<size_t>(k)] =
            rollout_prepared(*x.true_plant, *x.controller, *x.params, *x.scenario, *x.reference,
                             *x.settings, nullptr, m);
        if (polls) poll();
      }
    }
  };
  impl_->arena->execute([&] {
    tbb::task_group group;
    for (int t = 0; t < threads_used_; ++t) group.run(pull);
    group.wait();
  });
}

void LocalPairExecutor::execute(Evaluator& evaluator, const Eigen::MatrixXd& /*X*/,
                                PreparedBatch& batch, std::span<RolloutResult> results) {
  std::atomic<int> next{0};
  const int total = batch.pairs(), unit = batch.unit;
  evaluator.run_pairs(
      batch,
      [&](int* k0, int* k1) {
        const int start = next.fetch_add(unit);
        if (start >= total) return false;
        *k0 = start;
        *k1 = std::min(total, start + unit);
        return true;
      },
      results);
}

void Evaluator::set_pair_executor(std::shared_ptr<PairExecutor> executor) {
  executor_ = executor ? std::move(executor) : std::make_shared<LocalPairExecutor>();
}

int Evaluator::processes() const {
  return executor_->processes();
}

void Evaluator::evaluate(const Eigen::MatrixXd& X, std::uint64_t run, std::uint64_t batch,
                         Eigen::VectorXd* costs, const Eigen::VectorXd* prune_above) {
  const TuningProblem& pb = *problem_;
  const int n = static_cast<int>(X.cols());
  const int ns = static_cast<int>(pb.scenarios.size());
  batch_stats_ = EvaluationStats{};
  PreparedBatch prepared = prepare_batch(X, run, batch, prune_above);
  costs->resize(n);
  // Work counters of this batch, summed in a fixed order; added to the totals at the end.
  EvaluationStats& st = batch_stats_;
  auto count = [&](const RolloutResult& r) {
    ++st.rollouts;
    st.simulated_seconds += r.stop_time;
    if (!r.completed()) {
      ++st.rollouts_stopped_early;
      if (r.reason == StopReason::kAbandoned) ++st.rollouts_abandoned;
      st.simulated_seconds_saved += std::max(0.0, pb.simulation.duration - r.stop_time);
    }
  };
  std::vector<RolloutResult> results(static_cast<size_t>(prepared.pairs()));
  executor_->execute(*this, X, prepared, results);
  for (size_t i = 0; i < prepared.costs.size(); ++i)
    if (std::isnan(prepared.costs[i]))
      throw std::logic_error("evaluate: the executor returned no cost for candidate " +
                             std::to_string(i) + " of a pruning batch");
  std::vector<double> per(static_cast<size_t>(ns));
  const std::vector<double> weights = scenario_weights(pb.scenarios);
  for (int i = 0; i < n; ++i) {
    for (int s = 0; s < ns; ++s) {
      const RolloutResult& r = results[static_cast<size_t>(i * ns + s)];
      per[static_cast<size_t>(s)] =
          scenario_cost(pb.objective, r, reference_of(reference_values_, static_cast<size_t>(s)),
                        pb.simulation.duration);
      count(r);
    }
    // A pruning batch's costs come from bounded_cost(): the aggregate of the same scenario
    // costs, or the bound that pruned the candidate (its abandoned rollouts have no metrics).
    (*costs)(i) = prepared.prunes() ? prepared.costs[static_cast<size_t>(i)]
                                    : aggregate_costs(pb.objective, per, weights);
    ++st.candidates;  // every scenario started: rollouts_skipped stays 0
  }
  add_stats(&stats_, batch_stats_);
}

std::vector<ScenarioScore> Evaluator::score(
    const controllers::Params& params, const std::vector<Scenario>& scenarios, std::uint64_t run,
    std::uint64_t batch, double* aggregate,
    std::vector<std::vector<ChannelDiagnostics>>* channels) {
  return score_one(*controller_, params, scenarios, run, batch, aggregate, channels);
}

std::vector<std::vector<ScenarioScore>> Evaluator::score_many(
    const std::vector<controllers::Params>& params, const std::vector<Scenario>& scenarios,
    std::uint64_t run, std::uint64_t batch, std::vector<double>* aggregates) {
  return score_with(*controller_, params, scenarios, run, batch, aggregates, nullptr);
}

std::vector<ScenarioScore> Evaluator::score_late_drives(const controllers::Params& params,
                                                        int extra_delay, std::uint64_t run,
                                                        std::uint64_t batch, double* aggregate) {
  if (extra_delay < 0)
    throw std::invalid_argument("score_late_drives: extra_delay must be >= 0, got " +
                                std::to_string(extra_delay));
  return score_one(*controller_, params, problem_->scenarios, run, batch, aggregate, nullptr,
                   extra_delay);
}

std::vector<ScenarioScore> Evaluator::score_excited(const controllers::Params& params,
                                                    double excitation, std::uint64_t run,
                                                    std::uint64_t batch, double* aggregate) {
  if (!(excitation > 0.0) || !std::isfinite(excitation))
    throw std::invalid_argument("score_excited: excitation must be finite and > 0, got " +
                                std::to_string(excitation));
  return score_one(*controller_, params, problem_->scenarios, run, batch, aggregate, nullptr, 0,
                   excitation);
}

std::vector<ScenarioScore> Evaluator::score_reference(const std::vector<Scenario>& scenarios,
                                                      std::uint64_t run, std::uint64_t batch,
                                                      double* aggregate) {
  if (!impl_->reference_controller)
    throw std::logic_error("score_reference: the objective does not normalise (no reference)");
  return score_one(*impl_->reference_controller, impl_->reference_controller->default_params(),
                   scenarios, run, batch, aggregate, nullptr);
}

std::vector<ScenarioScore> Evaluator::score_one(
    const controllers::Controller& controller, const controllers::Params& params,
    const std::vector<Scenario>& scenarios, std::uint64_t run, std::uint64_t batch,
    double* aggregate, std::vector<std::vector<ChannelDiagnostics>>* channels, int extra_delay,
    double excitation) {
  std::vector<double> aggregates;
  std::vector<std::vector<std::vector<ChannelDiagnostics>>> per;
  auto out =
      score_with(controller, std::span<const controllers::Params>(&params, 1), scenarios, run,
                 batch, &aggregates, channels ? &per : nullptr, extra_delay, excitation);
  if (aggregate) *aggregate = aggregates.front();
  if (channels) *channels = std::move(per.front());
  return std::move(out.front());
}

std::vector<std::vector<ScenarioScore>> Evaluator::score_with(
    const controllers::Controller& controller, std::span<const controllers::Params> params,
    const std::vector<Scenario>& scenarios, std::uint64_t run, std::uint64_t batch,
    std::vector<double>* aggregates,
    std::vector<std::vector<std::vector<ChannelDiagnostics>>>* channels, int extra_delay,
    double excitation) {
  const TuningProblem& pb = *problem_;
  const bool validation = &scenarios == &pb.validation;
  const auto& plants = validation ? impl_->validation_plants : impl_->true_plants;
  if (&scenarios != &pb.validation && &scenarios != &pb.scenarios)
    throw std::invalid_argument("score: pass problem().scenarios or problem().validation");
  const size_t ns = scenarios.size(), np = params.size();
  std::vector<std::vector<ScenarioScore>> out(np, std::vector<ScenarioScore>(ns));
  if (channels) channels->assign(np, std::vector<std::vector<ChannelDiagnostics>>(ns));
  std::vector<Scenario> draws;
  for (size_t u = 0; u < ns; ++u) {
    draws.push_back(scenario_with_draws(scenarios[u], pb.job_seed, run, batch, u));
    if (!scenarios[u].own_drives) {
      draws.back().actuation.wheels.delay += extra_delay;
      draws.back().actuation.joints.delay += extra_delay;
    }
    if (excitation > 0.0) {  // independent of the scenario's own noise: adds in quadrature
      plant::SensorNoise& n = draws.back().noise;
      n.wheel_angle = std::hypot(n.wheel_angle, excitation);
      n.joint_angle = std::hypot(n.joint_angle, excitation);
    }
  }
  impl_->arena->execute([&] {
    tbb::parallel_for(0, static_cast<int>(np * ns), [&](int k) {
      const size_t i = static_cast<size_t>(k) / std::max<size_t>(ns, 1),
                   u = static_cast<size_t>(k) % std::max<size_t>(ns, 1);
      ScenarioScore& sc = out[i][u];
      sc.scenario = scenarios[u].name;
      // What rollout_prepared() does without a caller trace, keeping the per-thread metric rows
      // long enough to read the actuator figures off them.
      thread_local Trace rows;
      RolloutRun r(plants[u], controller, params[i], draws[u], impl_->reference, pb.simulation,
                   rows, false);
      r.advance(rollout_samples(pb.simulation));
      sc.result = r.finish();
      if (channels) (*channels)[i][u] = channel_diagnostics(rows, plants[u]);
    });
  });
  const size_t offset = validation ? pb.scenarios.size() : 0;
  if (aggregates) aggregates->clear();
  const std::vector<double> weights = scenario_weights(scenarios);
  for (auto& scores : out) {
    std::vector<double> costs;
    for (size_t s = 0; s < ns; ++s) {
      scores[s].cost =
          scenario_cost(pb.objective, scores[s].result, reference_of(reference_values_, offset + s),
                        pb.simulation.duration);
      costs.push_back(scores[s].cost);
    }
    if (aggregates) aggregates->push_back(aggregate_costs(pb.objective, costs, weights));
  }
  return out;
}

Evaluator::RbfFitDecision Evaluator::fit_rbf_if_not_worse(const controllers::Params& params,
                                                          std::uint64_t run, std::uint64_t batch,
                                                          std::vector<RbfFitSummary>* summaries) {
  RbfFitDecision d;
  const controllers::Params fitted = fit_rbf(params, summaries);
  (void)score(params, problem_->scenarios, run, batch, &d.cost_without);
  (void)score(fitted, problem_->scenarios, run, batch, &d.cost_with);
  d.kept = std::isfinite(d.cost_with) && !(d.cost_with > d.cost_without);
  d.params = d.kept ? fitted : params;
  return d;
}

controllers::Params Evaluator::fit_rbf(const controllers::Params& params,
                                       std::vector<RbfFitSummary>* summaries) {
  const TuningProblem& pb = *problem_;
  const controllers::RbfOptions& ro = controller_->settings().rbf;
  if (!ro.enabled)
    throw std::invalid_argument(
        "rbf_fit: the controller has no RBF network (settings rbf.enabled is false)");
  // One rollout per tuning scenario (its own draws), in order: the fit pools their samples.
  std::vector<Trace> traces(pb.scenarios.size());
  std::string stopped;
  for (size_t s = 0; s < pb.scenarios.size(); ++s) {
    traces[s].record_rbf = true;
    const Scenario d =
        scenario_with_draws(pb.scenarios[s], pb.job_seed, 0, ~std::uint64_t{0} - 1, s);
    const RolloutResult r = rollout_prepared(impl_->true_plants[s], *controller_, params, d,
                                             impl_->reference, pb.simulation, &traces[s]);
    if (traces[s].samples < 3)
      stopped += (stopped.empty() ? "" : "; ") + pb.scenarios[s].name + " stopped after " +
                 std::to_string(traces[s].samples) + " samples (" + r.message + ")";
  }
  controllers::Params out = params;
  const int nv = controller_->num_channels();
  const int inputs = ro.input == controllers::RbfInput::kSlidingVariable ? 1 : 2;
  if (out.rbf.empty())
    out.rbf.assign(static_cast<size_t>(nv),
                   controllers::RbfParams::uniform(inputs, ro.hidden, -ro.centre_span,
                                                   ro.centre_span, ro.width));
  if (summaries) summaries->clear();
  size_t usable = 0;
  for (const Trace& t : traces) usable += t.samples >= 3 ? 1 : 0;
  if (usable == 0) {
    if (summaries) {
      RbfFitSummary s;
      s.message = "every rollout for the fit stopped early: " + stopped;
      summaries->push_back(s);
    }
    return params;
  }
  for (int c = 0; c < nv; ++c) {
    // The samples of every tuning scenario whose rollout recorded any, side by side.
    Eigen::MatrixXd X;
    Eigen::VectorXd y;
    for (const Trace& t : traces) {
      if (t.samples < 3) continue;
      Eigen::MatrixXd Xs;
      Eigen::VectorXd ys;
      rbf_fit_samples(t, c, &Xs, &ys);
      const Eigen::Index n0 = X.cols();
      X.conservativeResize(Xs.rows(), n0 + Xs.cols());
      X.rightCols(Xs.cols()) = Xs;
      y.conservativeResize(n0 + ys.size());
      y.tail(ys.size()) = ys;
    }
    controllers::RbfParams& rp = out.rbf[static_cast<size_t>(c)];
    Eigen::MatrixXd centres = rp.centres;
    Eigen::VectorXd widths = rp.widths, weights = rp.initial_weights;
    const RbfFitSummary s = fit_rbf_weights(X, y, &centres, &widths, &weights, pb.rbf_fit_options);
    if (s.IsSolutionUsable()) {
      // Keep the fitted weights inside the online law's norm bound.
      // Scaling by bound / norm can land one rounding above the bound (which the controller
      // rejects), so step the factor down until the norm is inside.
      const double norm = weights.norm();
      if (norm > ro.weight_norm_bound) {
        double factor = ro.weight_norm_bound / norm;
        Eigen::VectorXd scaled = weights * factor;
        while (scaled.norm() > ro.weight_norm_bound) {
          factor = std::nextafter(factor, 0.0);
          scaled = weights * factor;
        }
        weights = scaled;
      }
      rp.centres = centres;
      rp.widths = widths;
      rp.initial_weights = weights;
    }
    if (summaries) summaries->push_back(s);
  }
  return out;
}

}  // namespace tuner
