// `tuner evaluate JOB`: the job's objective as a service for outside optimizers (Optuna,
// scripts): candidate parameter sets in, costs out, one JSON line each (docs/optimizers.md
// "Outside optimizers").
#include <iostream>
#include <string>

#include "campaign_runner.hpp"
#include "cli_common.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {

using nlohmann::json;

namespace {

json scores_json(const std::vector<tuner::ScenarioScore>& scores) {
  json a = json::array();
  for (const auto& s : scores)
    a.push_back({{"scenario", s.scenario},
                 {"cost", s.cost},
                 {"completed", s.result.completed()},
                 {"stop_reason", tuner::to_string(s.result.reason)},
                 {"metrics", json::parse(tuner::to_json(s.result))["metrics"]}});
  return a;
}

// The tuned vector of one candidate line: every tuned parameter by name, within its bounds.
Eigen::VectorXd candidate(const json& j, const tuner::Evaluator& ev) {
  if (!j.is_object())
    throw std::invalid_argument("a candidate is a JSON object {\"name\": value, ...}");
  const auto& names = ev.tuned_names();
  Eigen::VectorXd x(static_cast<Eigen::Index>(names.size()));
  for (const auto& [key, value] : j.items()) {
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      throw std::invalid_argument("\"" + key + "\" is not a tuned parameter of the job (" + list +
                                  ")");
    }
  }
  for (size_t k = 0; k < names.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    if (!j.contains(names[k])) throw std::invalid_argument("\"" + names[k] + "\" is missing");
    const json& v = j[names[k]];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw std::invalid_argument("\"" + names[k] + "\" must be a finite number, got " + v.dump());
    x(i) = v.get<double>();
    if (x(i) < ev.bounds().lower(i) || x(i) > ev.bounds().upper(i))
      throw std::invalid_argument("\"" + names[k] + "\" = " + v.dump() +
                                  " is outside its bounds [" + json(ev.bounds().lower(i)).dump() +
                                  ", " + json(ev.bounds().upper(i)).dump() + "]");
  }
  return x;
}

}  // namespace

int run_evaluate(const EvaluateOptions& o) {
  JobOverrides over;
  over.threads = o.threads;
  const PreparedJob pj = load_job_file(o.job_path, over);
  tuner::Evaluator ev(pj.problem, pj.job.threads);
  // The draws of the final scoring of the run with this seed: a run's best gains get exactly
  // its tuning_cost (and validation_cost).
  const std::uint64_t run = o.seed ? *o.seed : pj.job.seeds.front();
  if (pj.job.rbf_fit.mode != jobs::RbfFitSpec::Mode::kNone)
    std::cerr << "tuner evaluate: note: the job fits the RBF weights (rbf_fit), which a run's "
                 "final scoring uses; candidates here run with the job's initial networks\n";
  std::cerr << "tuner evaluate: " << pj.problem.controller_type << ", tuned parameters";
  for (const auto& n : ev.tuned_names()) std::cerr << " " << n;
  std::cerr << "; draws of the final scoring of seed " << run
            << "; one JSON object per line on stdin\n";
  std::string line;
  long n = 0;
  while (std::getline(std::cin, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json out = {{"line", n}};
    try {
      const json given = json::parse(line);
      const Eigen::VectorXd x = candidate(given, ev);
      const controllers::Params params = ev.params_for(x);
      double cost = 0.0;
      out["cost"] = 0.0;
      out["scenarios"] =
          scores_json(ev.score(params, pj.problem.scenarios, run, tuner::kFinalScoreBatch, &cost));
      out["cost"] = cost;
      if (o.held_out && !pj.problem.validation.empty()) {
        double held = 0.0;
        out["held_out"] = scores_json(
            ev.score(params, pj.problem.validation, run, tuner::kFinalScoreBatch, &held));
        out["held_out_cost"] = held;
      }
    } catch (const json::parse_error& e) {
      out = {{"line", n}, {"error", std::string("malformed JSON: ") + e.what()}};
    } catch (const std::invalid_argument& e) {
      out = {{"line", n}, {"error", e.what()}};
    }
    std::cout << out.dump(-1, ' ', false, json::error_handler_t::replace) << "\n" << std::flush;
  }
  return 0;
}

}  // namespace tuner_cli
