#include "outputs.hpp"

#include <unistd.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "cli_common.hpp"
#include "controllers/runtime.hpp"
#include "results/export.hpp"
#include "results/files.hpp"
#include "results/record.hpp"
#include "results/report.hpp"
#include "tuner/campaign.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path make_run_folder(const std::string& runs_dir, const std::string& job_name) {
  fs::create_directories(runs_dir);
  fs::path folder = results::make_run_folder(runs_dir, job_name, results::default_run_id());
  fs::create_directories(folder);
  // runs/<job>/latest -> the newest run folder: a relative symlink made under a temporary name
  // and renamed over the old one (atomic). Best effort: a file system without symlinks, or a
  // real folder named "latest", leaves it alone.
  std::error_code ec;
  const fs::path link = folder.parent_path() / "latest";
  const fs::path tmp = folder.parent_path() / (".latest.tmp-" + folder.filename().string());
  fs::create_directory_symlink(folder.filename(), tmp, ec);
  if (!ec && (!fs::exists(fs::symlink_status(link)) || fs::is_symlink(fs::symlink_status(link))))
    fs::rename(tmp, link, ec);
  fs::remove(tmp, ec);
  return folder;
}

json run_record_json(const tuner::RunResult& run) {
  json r = run.to_json();
  json rbf = json::array();
  for (const auto& channel : run.best_params.rbf) rbf.push_back(results::rbf_params_json(channel));
  r["best_rbf"] = rbf;
  return r;
}

namespace {

// History of every run as CSV, from the run records (completed runs of a resumed campaign
// exist only as records).
std::string history_csv(const json& runs) {
  std::ostringstream csv;
  csv << "optimizer,seed,evaluations,best_cost\n";
  csv.precision(17);
  for (const auto& r : runs)
    for (const auto& h : r["summary"]["history"])
      csv << r["optimizer"].get<std::string>() << ',' << r["seed"].get<std::uint64_t>() << ','
          << h["evaluations"] << ',' << results::record_number(h["best_cost"]) << '\n';
  return csv.str();
}

}  // namespace

json write_outputs(const OutputContext& ctx) {
  char host[256] = "unknown";
  ::gethostname(host, sizeof host - 1);
  results::Provenance prov;
  prov.tool_version = TUNER_VERSION;
  prov.job_hash = ctx.job_hash;
  prov.host = host;
  prov.threads = ctx.evaluator.threads_used();
  prov.processes = ctx.evaluator.processes();
  prov.started_utc = ctx.started_utc;
  prov.finished_utc = results::utc_now_iso8601();
  prov.command = ctx.command;
  json record = results::campaign_record(
      ctx.given, ctx.resolved, prov, {},
      {{"controller", results::controller_json(ctx.evaluator.controller())},
       {"failure_penalty", ctx.job.objective.failure_penalty}});
  record["runs"] = ctx.runs;
  results::write_file_atomically(ctx.folder / "result.json", record.dump(2) + "\n");
  results::write_file_atomically(ctx.folder / "history.csv", history_csv(ctx.runs));

  json out = {
      {"run_folder", ctx.folder.string()}, {"job_hash", ctx.job_hash}, {"runs", json::array()}};
  for (const auto& r : ctx.runs)
    out["runs"].push_back({{"optimizer", r["optimizer"]},
                           {"seed", r["seed"]},
                           {"best_cost", r["summary"]["best_cost"]},
                           {"tuning_cost", r["tuning_cost"]},
                           {"validation_cost", r["validation_cost"]},
                           {"evaluations", r["summary"]["evaluations"]},
                           {"diagnostics", r.value("diagnostics", json())}});
  if (ctx.runs.empty()) return out;

  // Gain files of the best run (by tuning cost), in the job's formats; gains.json always.
  const results::GainSet gains =
      results::gain_set_from_record(record, "", std::nullopt, ctx.folder.string());
  std::vector<std::string> formats = ctx.job.outputs.gain_formats;
  if (std::find(formats.begin(), formats.end(), "json") == formats.end())
    formats.insert(formats.begin(), "json");
  json files = json::array();
  for (const auto& f : formats) {
    const results::GainFormat fmt = results::gain_format_from_string(f);
    const fs::path path = ctx.folder / results::gain_file_name(fmt);
    results::write_file_atomically(path,
                                   results::render_gains(gains, fmt, ros_node_name(ctx.job.name)));
    files.push_back(path.string());
  }
  out["gain_files"] = files;
  const json& best = ctx.runs[results::best_run_index(record)];
  out["best"] = {
      {"optimizer", best["optimizer"]}, {"seed", best["seed"]}, {"gains", best["best_tuned"]}};

  if (ctx.job.outputs.report) {
    // Traces of the best gains on every scenario, with the draws of the final scoring.
    const plant::Model nominal(ctx.problem.plant);
    const controllers::Params params =
        controllers::params_from_gain_file(gains, ctx.evaluator.controller());
    std::vector<tuner::Trace> traces;
    std::vector<std::pair<std::string, bool>> names;
    const std::uint64_t seed = best["seed"].get<std::uint64_t>();
    for (int held = 0; held < 2; ++held) {
      const auto& list = held ? ctx.problem.validation : ctx.problem.scenarios;
      for (size_t s = 0; s < list.size(); ++s) {
        const tuner::Scenario d = tuner::scenario_with_draws(list[s], ctx.problem.job_seed, seed,
                                                             tuner::kFinalScoreBatch, s);
        traces.emplace_back();
        tuner::rollout(nominal, ctx.evaluator.controller(), params, d, ctx.problem.reference,
                       ctx.problem.simulation, &traces.back());
        names.emplace_back(list[s].name, held == 1);
      }
    }
    results::ReportInputs in;
    in.run_folder = ctx.folder.string();
    for (size_t i = 0; i < traces.size(); ++i)
      in.traces.push_back({names[i].first, &traces[i], names[i].second});
    results::write_file_atomically(ctx.folder / "report.html",
                                   results::render_report_html(record, in));
    out["report"] = (ctx.folder / "report.html").string();
  }
  return out;
}

}  // namespace tuner_cli
