// `tuner verify RUN`: the deployment drift check. The run's gain file is loaded by the runtime
// library (controllers::RuntimeController, as a robot loads it) and every tuning and held-out
// scenario is re-simulated under the draws of the final scoring of the gain file's run, as the
// target would run it: constants rounded to float (--precision float32), extra samples of
// actuation delay (--delay N) and control-period jitter (--jitter S). Each metric is compared
// with the run's result.json; a change above the tolerance is flagged. Without options the
// re-simulation is the run's own arithmetic and every change is exactly zero.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli_common.hpp"
#include "controllers/runtime.hpp"
#include "job_problem.hpp"
#include "jobs/job_spec.hpp"
#include "results/record.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A change of a metric is flagged when |new - run| > tolerance |run| + kAbsoluteFloor: the floor
// keeps metrics that are numerically zero in the run (a lateral error of 1e-17 m) from being
// flagged for a change of the same size.
constexpr double kAbsoluteFloor = 1e-9;

std::string value(const json& v) {
  if (!v.is_number()) return "-";
  std::ostringstream os;
  os << std::setprecision(6) << v.get<double>();
  return os.str();
}

std::string percent(double change, double base) {
  if (change == 0.0) return "0";
  if (base == 0.0) return "new";
  std::ostringstream os;
  os << std::showpos << std::setprecision(3) << 100.0 * change / std::abs(base) << " %";
  return os.str();
}

}  // namespace

int run_verify(const VerifyOptions& o) {
  const fs::path folder =
      fs::is_regular_file(o.run) ? fs::path(o.run).parent_path() : fs::path(o.run);
  if (!fs::is_directory(folder)) throw InputError(o.run, {{"", "no such run folder"}});
  const json record = results::load_campaign(folder);
  const std::string gains_path =
      o.gains_path.empty() ? (folder / "gains.json").string() : o.gains_path;
  if (!(o.jitter >= 0.0) || !std::isfinite(o.jitter))
    throw InputError("--jitter", {{"", "must be a finite number of seconds >= 0"}});
  if (o.delay < 0) throw InputError("--delay", {{"", "must be >= 0 control periods"}});
  if (!(o.tolerance > 0.0)) throw InputError("--tolerance", {{"", "must be > 0"}});

  // The job as the run read it; its nominal plant and scenarios.
  const std::string job_file = (folder / "result.json").string() + "#/job";
  const jobs::JobSpec job = jobs::parse(record.at("job"), job_file);
  tuner::TuningProblem pb = problem_from_job(job, job_file);
  const plant::Model nominal(pb.plant);
  if (o.jitter >= pb.simulation.control_period)
    throw InputError("--jitter", {{"", "must be below the control period " +
                                           std::to_string(pb.simulation.control_period) + " s"}});
  pb.simulation.period_jitter = o.jitter;

  // The gain file through the runtime library, on the job's plant (checked against the file's).
  const controllers::GainPrecision precision =
      o.float32 ? controllers::GainPrecision::kFloat32 : controllers::GainPrecision::kDouble;
  controllers::GainFile file;
  std::optional<controllers::RuntimeController> rt;
  try {
    file = controllers::parse_gain_file(read_json_file(gains_path));
    rt.emplace(file, nominal, precision);
  } catch (const std::invalid_argument& e) {
    throw pointer_error(gains_path, e);
  }
  const std::string optimizer = file.provenance.value("optimizer", std::string());
  const json& seed_json = file.provenance.contains("seed") ? file.provenance["seed"] : json();
  if (optimizer.empty() || !seed_json.is_number_unsigned())
    throw InputError(gains_path, {{"/provenance", "names no optimizer and seed of a run"}});
  const json& run =
      record["runs"][results::find_run(record, optimizer, seed_json.get<std::uint64_t>())];
  const std::uint64_t run_index = run.value("run_index", seed_json.get<std::uint64_t>());

  json scenarios = json::array();
  int flagged = 0, compared = 0;
  for (int held = 0; held < 2; ++held) {
    const auto& list = held ? pb.validation : pb.scenarios;
    const json& scores = run.at(held ? "validation" : "tuning");
    for (size_t s = 0; s < list.size(); ++s) {
      tuner::Scenario d =
          tuner::scenario_with_draws(list[s], pb.job_seed, run_index, tuner::kFinalScoreBatch, s);
      d.actuation.wheels.delay += o.delay;
      d.actuation.joints.delay += o.delay;
      const tuner::RolloutResult r = tuner::rollout(nominal, rt->controller(), rt->params(), d,
                                                    pb.reference, pb.simulation, nullptr);
      const json* score = nullptr;
      for (const auto& sc : scores)
        if (sc.value("scenario", std::string()) == list[s].name) score = &sc;
      if (!score)
        throw InputError(folder.string(), {{"/runs", "no score of scenario " + list[s].name}});
      json metrics = json::array();
      int scenario_flags = 0;
      const bool was_complete = score->value("completed", true);
      if (was_complete != r.completed()) ++scenario_flags;
      for (const auto& [name, value] : r.metrics.to_map()) {
        const json& want =
            score->at("metrics").contains(name) ? score->at("metrics")[name] : json();
        const bool had = want.is_number();
        const double before = had ? want.get<double>() : NAN;
        const double change = value - before;
        bool flag;
        if (!had || !std::isfinite(value))
          flag = had != std::isfinite(value);
        else
          flag = std::abs(change) > o.tolerance * std::abs(before) + kAbsoluteFloor;
        ++compared;
        scenario_flags += flag;
        metrics.push_back({{"metric", name},
                           {"run", had ? json(before) : json()},
                           {"verify", std::isfinite(value) ? json(value) : json()},
                           {"change", had && std::isfinite(value) ? json(change) : json()},
                           {"flagged", flag}});
      }
      flagged += scenario_flags;
      scenarios.push_back({{"scenario", list[s].name},
                           {"held_out", held == 1},
                           {"completed", r.completed()},
                           {"run_completed", was_complete},
                           {"stop_reason", tuner::to_string(r.reason)},
                           {"flagged", scenario_flags},
                           {"metrics", metrics}});
    }
  }

  const json conditions = {{"precision", o.float32 ? "float32" : "double"},
                           {"extra_delay_periods", o.delay},
                           {"period_jitter_s", o.jitter},
                           {"tolerance", o.tolerance},
                           {"absolute_floor", kAbsoluteFloor}};
  if (o.json_output) {
    std::cout << json{{"run_folder", folder.string()},
                      {"gains", gains_path},
                      {"optimizer", optimizer},
                      {"seed", seed_json},
                      {"conditions", conditions},
                      {"compared", compared},
                      {"flagged", flagged},
                      {"scenarios", scenarios}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << "verify " << gains_path << " (" << file.controller_type << ", " << optimizer
              << " seed " << seed_json.dump()
              << ") as deployed: " << (o.float32 ? "float32 constants" : "double constants")
              << ", +" << o.delay << " period(s) of delay, jitter " << o.jitter << " s; tolerance "
              << 100.0 * o.tolerance << " %\n";
    // The objective's metrics always, the others when flagged.
    std::vector<std::string> shown;
    for (const auto& t : pb.objective.terms) shown.push_back(t.metric);
    for (const auto& sc : scenarios) {
      std::cout << "  " << sc["scenario"].get<std::string>()
                << (sc["held_out"].get<bool>() ? " (held out)" : "") << ": "
                << (sc["completed"].get<bool>() ? "completed"
                                                : sc["stop_reason"].get<std::string>())
                << (sc["completed"] != sc["run_completed"] ? "  [the run's rollout did not]" : "")
                << "\n";
      for (const auto& m : sc["metrics"]) {
        const std::string name = m["metric"].get<std::string>();
        const bool objective = std::find(shown.begin(), shown.end(), name) != shown.end();
        if (!objective && !m["flagged"].get<bool>()) continue;
        std::cout << "    " << std::left << std::setw(28) << name << std::setw(12)
                  << value(m["run"]) << " -> " << std::setw(12) << value(m["verify"])
                  << (m["change"].is_number()
                          ? percent(m["change"].get<double>(), m["run"].get<double>())
                          : "")
                  << (m["flagged"].get<bool>() ? "  FLAGGED" : "") << "\n";
      }
    }
    std::cout << (flagged ? std::to_string(flagged) + " of " + std::to_string(compared) +
                                " metrics changed beyond the tolerance"
                          : "every one of " + std::to_string(compared) +
                                " metrics within the tolerance")
              << "\n";
  }
  return flagged ? 4 : 0;
}

}  // namespace tuner_cli
