#include "tuner/campaign.hpp"

#include <chrono>
#include <cmath>
#include <set>
#include <stdexcept>

#include "tuner/nlopt_optimizer.hpp"
#include "tuner/pagmo_optimizer.hpp"
#include "tuner/pso.hpp"
#include "tuner/random_search.hpp"
#include "tuner/ssa.hpp"

namespace tuner {
namespace {

using nlohmann::json;

// Reads typed options from JSON, rejecting unknown fields with the list of known ones.
struct OptionReader {
  const json& j;
  std::string prefix;
  std::set<std::string> known;

  void check_unknown() const {
    if (!j.is_object()) throw std::invalid_argument(prefix + ": options must be an object");
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!known.count(it.key())) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        throw std::invalid_argument(prefix + "." + it.key() + ": unknown option; allowed: " + list);
      }
    }
  }
  template <typename T>
  void get(const char* key, T* out) {
    known.insert(key);
    if (!j.is_object() || !j.contains(key)) return;
    try {
      *out = j.at(key).get<T>();
    } catch (const json::exception&) {
      throw std::invalid_argument(prefix + "." + key + ": wrong type");
    }
  }
};

template <typename Options>
void require_valid(const Options& o, const std::string& prefix) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(prefix + "." + why);
}

// Work counters as JSON (checkpoints and result records use the same keys).
json stats_json(const EvaluationStats& s) {
  return {{"candidates", s.candidates},
          {"rollouts", s.rollouts},
          {"rollouts_stopped_early", s.rollouts_stopped_early},
          {"rollouts_abandoned", s.rollouts_abandoned},
          {"rollouts_skipped", s.rollouts_skipped},
          {"simulated_seconds", s.simulated_seconds},
          {"simulated_seconds_saved", s.simulated_seconds_saved}};
}

EvaluationStats stats_from_json(const json& j) {
  EvaluationStats s;
  s.candidates = j.value("candidates", std::int64_t{0});
  s.rollouts = j.value("rollouts", std::int64_t{0});
  s.rollouts_stopped_early = j.value("rollouts_stopped_early", std::int64_t{0});
  s.rollouts_abandoned = j.value("rollouts_abandoned", std::int64_t{0});
  s.rollouts_skipped = j.value("rollouts_skipped", std::int64_t{0});
  s.simulated_seconds = j.value("simulated_seconds", 0.0);
  s.simulated_seconds_saved = j.value("simulated_seconds_saved", 0.0);
  return s;
}

// A number, or null when it is not finite.
json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

}  // namespace

std::string OptimizerSpec::display_name() const {
  if (!label.empty()) return label;
  if (type == "nlopt" && options.is_object() && options.contains("algorithm") &&
      options["algorithm"].is_string())
    return options["algorithm"].get<std::string>();
  return type;
}

std::unique_ptr<Optimizer> make_optimizer(const OptimizerSpec& spec, const Bounds& bounds,
                                          std::int64_t budget, std::uint64_t seed,
                                          std::uint64_t run_index,
                                          const Eigen::VectorXd& initial_point) {
  if (budget < 1)
    throw std::invalid_argument("budget: must be >= 1, got " + std::to_string(budget));
  OptionReader r{spec.options.is_null() ? json::object() : spec.options, spec.type, {}};
  if (spec.type == "pso") {
    PsoOptions o;
    std::string form = "seed_eq9", boundary = "clamp";
    bool inject = true;
    r.get("population", &o.population);
    int iterations = -1;
    r.get("iterations", &iterations);
    r.get("c1", &o.c1);
    r.get("c2", &o.c2);
    r.get("w_max", &o.w_max);
    r.get("w_min", &o.w_min);
    r.get("inertia_form", &form);
    r.get("velocity_clamp", &o.vmax);
    r.get("boundary", &boundary);
    r.get("target_cost", &o.target_cost);
    r.get("stagnation_iterations", &o.stagnation_iterations);
    r.get("stagnation_tolerance", &o.stagnation_tolerance);
    r.get("inject_initial_point", &inject);
    r.get("prune", &o.prune);
    r.check_unknown();
    if (form == "seed_eq9")
      o.form = InertiaForm::kSeedEq9;
    else if (form == "standard")
      o.form = InertiaForm::kStandard;
    else
      throw std::invalid_argument("pso.inertia_form: allowed values are seed_eq9, standard");
    if (boundary == "clamp")
      o.boundary = BoundaryRule::kClampZeroVelocity;
    else if (boundary == "reflect")
      o.boundary = BoundaryRule::kReflect;
    else
      throw std::invalid_argument("pso.boundary: allowed values are clamp, reflect");
    // Iterations: as given, else as many as the budget allows; the budget caps both.
    o.max_iterations = iterations > 0
                           ? iterations
                           : static_cast<int>(std::max<std::int64_t>(
                                 1, (budget + o.population - 1) / std::max(1, o.population)));
    o.max_evaluations = budget;
    o.seed = seed;
    o.run_index = run_index;
    if (inject && initial_point.size() == bounds.dimension()) o.initial_points = {initial_point};
    require_valid(o, "pso");
    return std::make_unique<PsoOptimizer>(bounds, o);
  }
  if (spec.type == "nlopt") {
    NloptOptions o;
    r.get("algorithm", &o.algorithm);
    r.get("xtol_rel", &o.xtol_rel);
    r.get("ftol_rel", &o.ftol_rel);
    r.get("ftol_abs", &o.ftol_abs);
    r.get("initial_step", &o.initial_step);
    r.get("population", &o.population);
    r.get("multistart_runs", &o.multistart_runs);
    r.get("target_cost", &o.target_cost);
    r.check_unknown();
    o.max_evaluations = budget;
    o.seed = seed;
    o.run_index = run_index;
    if (initial_point.size() == bounds.dimension()) o.initial_point = initial_point;
    require_valid(o, "nlopt");
    return std::make_unique<NloptOptimizer>(bounds, o);
  }
  if (spec.type == "ssa") {
    SsaOptions o;
    r.get("population", &o.population);
    int iterations = -1;
    r.get("iterations", &iterations);
    r.get("producer_fraction", &o.producer_fraction);
    r.get("scout_fraction", &o.scout_fraction);
    r.get("safety_threshold", &o.safety_threshold);
    r.get("target_cost", &o.target_cost);
    r.check_unknown();
    o.max_iterations = iterations > 0 ? iterations : 1000000;  // the budget decides
    o.max_evaluations = budget;
    o.seed = seed;
    o.run_index = run_index;
    if (initial_point.size() == bounds.dimension()) o.initial_points = {initial_point};
    require_valid(o, "ssa");
    return std::make_unique<SsaOptimizer>(bounds, o);
  }
  if (spec.type == "random") {
    RandomSearchOptions o;
    r.get("batch", &o.batch_size);
    r.get("target_cost", &o.target_cost);
    r.get("prune", &o.prune);
    r.check_unknown();
    o.max_evaluations = budget;
    o.seed = seed;
    o.run_index = run_index;
    if (initial_point.size() == bounds.dimension()) o.initial_point = initial_point;
    require_valid(o, "random");
    return std::make_unique<RandomSearch>(bounds, o);
  }
  const std::pair<const char*, PagmoAlgorithm> pagmo_types[] = {
      {"cmaes", PagmoAlgorithm::kCmaes},
      {"xnes", PagmoAlgorithm::kXnes},
      {"sade", PagmoAlgorithm::kSade},
      {"pagmo_pso", PagmoAlgorithm::kPsoGen}};
  for (const auto& [type, algorithm] : pagmo_types) {
    if (spec.type != type) continue;
    PagmoOptions o;
    o.algorithm = algorithm;
    o.population = PagmoOptions::default_population(algorithm);
    r.get("population", &o.population);
    int iterations = -1;
    r.get("iterations", &iterations);
    r.get("target_cost", &o.target_cost);
    if (algorithm == PagmoAlgorithm::kCmaes || algorithm == PagmoAlgorithm::kXnes)
      r.get("sigma0", &o.sigma0);
    if (algorithm == PagmoAlgorithm::kPsoGen) {
      r.get("omega", &o.omega);
      r.get("eta1", &o.eta1);
      r.get("eta2", &o.eta2);
      r.get("max_vel", &o.max_vel);
      r.get("variant", &o.variant);
      r.get("neighb_type", &o.neighb_type);
      r.get("neighb_param", &o.neighb_param);
    }
    r.check_unknown();
    // Generations: as given, else as many as the budget allows.
    o.max_iterations = iterations > 0 ? iterations : 0;
    o.max_evaluations = budget;
    o.seed = seed;
    o.run_index = run_index;
    if (initial_point.size() == bounds.dimension()) o.initial_point = initial_point;
    require_valid(o, spec.type);
    try {
      return std::make_unique<PagmoOptimizer>(bounds, o);
    } catch (const std::invalid_argument& e) {
      // What only pagmo itself checks (a trial generation), named like the options above.
      const std::string what = e.what();
      if (what.rfind("population:", 0) == 0) throw std::invalid_argument(spec.type + "." + what);
      throw;
    }
  }
  throw std::invalid_argument("type: unknown optimizer \"" + spec.type +
                              "\"; allowed: pso, nlopt, ssa, random, cmaes, xnes, sade, pagmo_pso");
}

RunResult run_tuning(Evaluator& ev, const OptimizerSpec& spec, std::uint64_t seed,
                     std::uint64_t run_index, std::int64_t budget, const RunControl& control) {
  auto opt = make_optimizer(spec, ev.bounds(), budget, seed, run_index, ev.initial_point());
  RunResult res;
  res.optimizer = spec.display_name();
  res.seed = seed;
  res.run_index = run_index;
  res.tuned_names = ev.tuned_names();
  std::uint64_t batch = 0;
  EvaluationStats resumed{};
  if (!control.resume_from.is_null()) {
    const json& c = control.resume_from;
    if (c.value("optimizer", std::string()) != res.optimizer ||
        c.value("seed", std::uint64_t{0}) != seed)
      throw std::invalid_argument("resume: the checkpoint belongs to another run (optimizer " +
                                  c.value("optimizer", std::string("?")) + ", seed " +
                                  std::to_string(c.value("seed", std::uint64_t{0})) + ")");
    opt->restore_state(c.at("optimizer_state"));
    batch = c.at("batch").get<std::uint64_t>();
    resumed = stats_from_json(c.value("work", json::object()));
  }
  // Work of this run: the checkpointed totals plus every batch's own sums, added in batch
  // order, so a resumed run adds the same numbers in the same order as an uninterrupted one.
  EvaluationStats run_stats = resumed;
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t evals_at_start = opt->summary().evaluations;
  Eigen::MatrixXd X;
  Eigen::VectorXd costs, thresholds;
  while (!opt->done()) {
    if (control.stop && control.stop->load()) {
      res.interrupted = true;
      break;
    }
    opt->ask(&X);
    const bool prune = opt->prune_thresholds(&thresholds);
    ev.evaluate(X, run_index, batch, &costs, prune ? &thresholds : nullptr);
    add_stats(&run_stats, ev.last_batch_stats());
    opt->tell(costs);
    ++batch;
    const Summary s = opt->summary();
    if (control.on_checkpoint) {
      const EvaluationStats& st = run_stats;
      control.on_checkpoint(json{{"optimizer", res.optimizer},
                                 {"seed", seed},
                                 {"run_index", run_index},
                                 {"batch", batch},
                                 {"evaluations", s.evaluations},
                                 {"best_cost", s.best_cost},
                                 {"work", stats_json(st)},
                                 {"optimizer_state", opt->save_state()}});
    }
    if (control.on_progress) {
      Progress p;
      p.optimizer = res.optimizer;
      p.seed = seed;
      p.iteration = s.iterations;
      p.evaluations = s.evaluations;
      p.budget = budget;
      p.best_cost = s.best_cost;
      p.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      p.evaluations_per_s =
          p.elapsed_s > 0 ? static_cast<double>(s.evaluations - evals_at_start) / p.elapsed_s : 0.0;
      control.on_progress(p);
    }
  }
  res.summary = opt->summary();
  res.summary.threads_requested = ev.threads_requested();
  res.summary.threads_used = ev.threads_used();
  res.best_x = res.summary.best_x;
  if (res.best_x.size() == 0) res.best_x = ev.initial_point();
  res.best_params = ev.params_for(res.best_x);
  if (!res.interrupted) {
    const TuningProblem& pb = ev.problem();
    // Final scores use the draws of a batch index no optimizer batch uses.
    const std::uint64_t final_batch = kFinalScoreBatch;
    if (pb.rbf_fit == RbfFitMode::kEveryEvaluation) {
      res.best_params = ev.fit_rbf(res.best_params, &res.rbf_fit);  // as every evaluation did
    } else if (pb.rbf_fit == RbfFitMode::kFinal) {
      res.rbf_fit_decision =
          ev.fit_rbf_if_not_worse(res.best_params, run_index, final_batch, &res.rbf_fit);
      res.best_params = res.rbf_fit_decision->params;
    }
    std::vector<std::vector<ChannelDiagnostics>> channels, held;
    res.tuning = ev.score(res.best_params, pb.scenarios, run_index, final_batch, &res.tuning_cost,
                          &channels);
    res.validation_cost = std::numeric_limits<double>::quiet_NaN();
    if (!pb.validation.empty())
      res.validation = ev.score(res.best_params, pb.validation, run_index, final_batch,
                                &res.validation_cost, &held);
    channels.insert(channels.end(), held.begin(), held.end());
    res.diagnostics = diagnose(ev, res.best_x, res.best_params, res.tuning, res.validation,
                               channels, run_index, final_batch);
  }
  res.stats = run_stats;
  return res;
}

json rbf_fit_decision_json(const Evaluator::RbfFitDecision& d) {
  return json{{"kept", d.kept},
              {"cost_without_fit", num(d.cost_without)},
              {"cost_with_fit", num(d.cost_with)}};
}

json RunResult::to_json() const {
  auto scores = [&](const std::vector<ScenarioScore>& ss) {
    json a = json::array();
    for (const auto& s : ss) {
      json m = json::object();
      for (const auto& [k, v] : s.result.metrics.to_map()) m[k] = num(v);
      a.push_back({{"scenario", s.scenario},
                   {"cost", num(s.cost)},
                   {"completed", s.result.completed()},
                   {"stop_reason", tuner::to_string(s.result.reason)},
                   {"stop_time_s", s.result.stop_time},
                   {"controller_fallbacks", s.result.controller_fallbacks},
                   {"message", s.result.message},
                   {"metrics", m}});
    }
    return a;
  };
  json gains = json::object();
  for (size_t i = 0; i < tuned_names.size(); ++i)
    gains[tuned_names[i]] = best_x(static_cast<Eigen::Index>(i));
  json fits = json::array();
  for (const auto& f : rbf_fit)
    fits.push_back({{"termination", to_string(f.termination)},
                    {"message", f.message},
                    {"rmse_before", num(f.rmse_before)},
                    {"rmse_after", num(f.rmse_after)},
                    {"samples", f.samples}});
  return json{{"optimizer", optimizer},
              {"seed", seed},
              {"run_index", run_index},
              {"interrupted", interrupted},
              {"summary", summary.to_json()},
              {"best_tuned", gains},
              {"best_values", best_params.values},
              {"tuning_cost", num(tuning_cost)},
              {"validation_cost", num(validation_cost)},
              {"tuning", scores(tuning)},
              {"validation", scores(validation)},
              {"rbf_fit", fits},
              {"rbf_fit_decision",
               rbf_fit_decision ? rbf_fit_decision_json(*rbf_fit_decision) : json(nullptr)},
              {"diagnostics", diagnostics ? diagnostics->to_json() : json(nullptr)},
              {"work", stats_json(stats)}};
}

}  // namespace tuner
