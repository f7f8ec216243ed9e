#include "campaign_runner.hpp"

#include <algorithm>
#include <stdexcept>

#include "cli_common.hpp"
#include "common/read_file.hpp"
#include "job_problem.hpp"
#include "jobs/validate.hpp"
#include "outputs.hpp"
#include "resources.hpp"
#include "results/files.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The checks only the engine can make, so that a job `tuner validate` accepts runs: the
// resources within the job's caps (first: the other checks build objects of the job's sizes),
// the arm reference reachable, each optimizer's options consistent with the budget.
void preflight(PreparedJob& p, const std::string& file) {
  p.resources = estimate_resources(p.job, p.problem, p.job.threads);
  std::vector<jobs::JobIssue> issues = resource_issues(p.resources, p.job.limits);
  if (!issues.empty()) throw jobs::JobError(file, std::move(issues));
  const plant::Model nominal(p.problem.plant);
  try {
    tuner::prepare_reference(nominal, p.problem.reference, p.problem.simulation);
  } catch (const std::exception& e) {
    issues.push_back({"/reference/arm", e.what()});
  }
  const auto controller = controllers::make_controller(p.problem.controller_type, nominal,
                                                       p.problem.controller_settings);
  const Eigen::Index dim = static_cast<Eigen::Index>(
      p.problem.tuned.empty() ? controller->parameters().size() : p.problem.tuned.size());
  const tuner::Bounds unit{Eigen::VectorXd::Zero(dim), Eigen::VectorXd::Ones(dim),
                           std::vector<bool>(static_cast<size_t>(dim), false)};
  for (size_t i = 0; i < p.job.optimizers.size(); ++i) {
    tuner::OptimizerSpec spec;
    spec.type = p.job.optimizers[i].type;
    spec.label = p.job.optimizers[i].name;
    spec.options = p.job.optimizers[i].options;
    try {
      tuner::make_optimizer(spec, unit, p.job.budget.evaluations, 1, 0,
                            Eigen::VectorXd::Constant(dim, 0.5));
    } catch (const std::invalid_argument& e) {
      issues.push_back({"/optimizers/" + std::to_string(i), e.what()});
    }
  }
  if (!issues.empty()) throw jobs::JobError(file, std::move(issues));
}

}  // namespace

// The job with a relative plant.urdf.file made absolute (relative to the job file's folder),
// so that the run folder's job.json resumes from any working directory.
json with_absolute_urdf_path(const json& job, const std::string& file) {
  if (file.empty() || !job.is_object() || !job.contains("plant") || !job["plant"].is_object() ||
      !job["plant"].contains("urdf") || !job["plant"]["urdf"].is_object() ||
      !job["plant"]["urdf"].contains("file") || !job["plant"]["urdf"]["file"].is_string())
    return job;
  const fs::path urdf = job["plant"]["urdf"]["file"].get<std::string>();
  if (urdf.empty() || urdf.is_absolute()) return job;  // "": the validator says what is wrong
  json out = job;
  out["plant"]["urdf"]["file"] =
      fs::absolute(fs::path(file).parent_path() / urdf).lexically_normal().string();
  return out;
}

PreparedJob prepare_job(const json& given_as_read, const std::string& file, const JobOverrides& o) {
  PreparedJob p;
  const json given = with_absolute_urdf_path(given_as_read, file);
  p.given = given;
  p.job = jobs::parse(given, file);
  if (o.seed) p.job.seeds = {*o.seed};
  if (o.threads) p.job.threads = *o.threads;
  if (o.budget) p.job.budget.evaluations = *o.budget;
  const std::string job_dir = p.job.outputs.dir;
  if (!o.out_dir.empty()) p.job.outputs.dir = o.out_dir;
  if (o.max_memory_mib)
    p.job.limits.memory_mib = std::min(p.job.limits.memory_mib, *o.max_memory_mib);
  if (o.max_plant_steps)
    p.job.limits.plant_steps = std::min(p.job.limits.plant_steps, *o.max_plant_steps);
  p.problem = problem_from_job(p.job, file);
  preflight(p, file);
  // --out chooses where this run is written, not where a run of job.resolved.json would be:
  // the resolved job keeps the job's own outputs.dir, so that it stays a valid job file (a
  // job names a relative folder; --out may be absolute).
  jobs::JobSpec as_resolved = p.job;
  as_resolved.outputs.dir = job_dir;
  p.resolved = jobs::resolved_json(as_resolved);
  // The hash identifies what determines the numbers: thread count and output folder do not.
  jobs::JobSpec hashed = p.job;
  hashed.threads = 0;
  hashed.outputs.dir = jobs::OutputsSpec{}.dir;
  p.hash = jobs::job_hash(hashed);
  return p;
}

PreparedJob load_job_file(const std::string& path, const JobOverrides& overrides) {
  std::string why;
  const std::optional<std::string> text = common::read_bounded_file(path, &why);
  if (!text) throw jobs::JobError(path, {{"", why}});
  return prepare_job(jobs::parse_json_text(*text, path), path, overrides);
}

int validate_job_files(const std::vector<std::string>& files, std::ostream& err) {
  // The job layer's file loop with the whole check of load_job_file() (JobError issues go
  // through the loop).
  return jobs::validate_files(files, err, [](const std::string& text, const std::string& file) {
    std::vector<jobs::JobIssue> issues;
    try {
      prepare_job(jobs::parse_json_text(text, file), file);
    } catch (const InputError& e) {
      for (const auto& i : e.issues()) issues.push_back({i.pointer, i.message});
    } catch (const jobs::JobError&) {
      throw;
    } catch (const std::exception& e) {
      issues.push_back({"", e.what()});
    }
    return issues;
  });
}

void write_job_files(const PreparedJob& p, const fs::path& folder) {
  write_file_atomically((folder / "job.json").string(), p.given.dump(2) + "\n");
  write_file_atomically((folder / "job.resolved.json").string(), p.resolved.dump(2) + "\n");
}

CampaignOutcome run_campaign(const PreparedJob& pj, const fs::path& folder,
                             const CampaignControl& control) {
  const jobs::JobSpec& job = pj.job;
  CampaignOutcome out;
  json checkpoint = json::object();
  const fs::path cp_path = folder / "checkpoint.json";
  if (fs::exists(cp_path)) {
    checkpoint = read_json_file(cp_path.string());
    if (checkpoint.value("job_hash", std::string()) != pj.hash)
      throw std::runtime_error(
          "cannot resume: " + folder.string() + " was started from a different job (hash " +
          checkpoint.value("job_hash", std::string("?")) + ", this job " + pj.hash + ")");
    out.resumed = true;
  }

  std::unique_ptr<tuner::Evaluator> own;
  if (control.evaluator == nullptr)
    own = std::make_unique<tuner::Evaluator>(pj.problem, job.threads);
  tuner::Evaluator& evaluator = control.evaluator ? *control.evaluator : *own;
  if (control.on_start) control.on_start(evaluator);

  // Finished runs: each written once to completed/<n>.json when it ends; the checkpoint holds
  // how many there are and the live state of the current run only, so it does not grow with
  // the number of runs (older checkpoints listed the runs themselves: still read).
  const fs::path done_dir = folder / "completed";
  json completed = json::array();
  try {
    if (checkpoint.contains("completed")) {
      completed = checkpoint.at("completed");
      if (!completed.is_array()) throw std::runtime_error("completed: not an array");
    }
    const int n = checkpoint.value("completed_runs", 0);
    for (int k = 1; k <= n; ++k)
      completed.push_back(read_json_file((done_dir / (std::to_string(k) + ".json")).string()));
    // A checkpoint that lists its finished runs: each goes to completed/<k>.json here, before
    // the next checkpoint records only their number.
    if (checkpoint.contains("completed") && !completed.empty()) {
      fs::create_directories(done_dir);
      for (size_t k = 0; k < completed.size(); ++k)
        write_file_atomically((done_dir / (std::to_string(k + 1) + ".json")).string(),
                              completed[k].dump() + "\n");
    }
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot resume: " + cp_path.string() +
                             " or its completed/ runs are "
                             "damaged (" +
                             e.what() + "); remove the run folder to start over");
  }
  const int runs = static_cast<int>(job.optimizers.size() * job.seeds.size());
  int run_no = 0;
  const std::string t_start = checkpoint.value("started_utc", results::utc_now_iso8601());
  auto write_checkpoint = [&](const json* current) {
    json cp = {{"job_hash", pj.hash},
               {"started_utc", t_start},
               {"overrides", control.overrides},
               {"completed_runs", completed.size()}};
    if (current) cp["current"] = *current;
    write_file_atomically(cp_path.string(), cp.dump() + "\n");
  };
  // A new run folder gets its checkpoint at once: the overrides are recorded before the first
  // batch, so the folder alone resumes the run whenever it stops.
  if (!out.resumed) write_checkpoint(nullptr);
  for (const jobs::OptimizerSpec& os : job.optimizers) {
    for (std::uint64_t seed : job.seeds) {
      ++run_no;
      tuner::OptimizerSpec spec;
      spec.type = os.type;
      spec.label = os.name;
      spec.options = os.options;
      // Runs finish in order: the first completed.size() are done.
      if (run_no <= static_cast<int>(completed.size())) continue;
      tuner::RunControl ctl;
      ctl.stop = control.stop;
      const json& current = checkpoint.contains("current") ? checkpoint["current"] : json();
      if (current.is_object() && current.value("optimizer", std::string()) == spec.display_name() &&
          current.value("seed", std::uint64_t{0}) == seed)
        ctl.resume_from = current;
      ctl.on_checkpoint = [&](const json& c) { write_checkpoint(&c); };
      if (control.on_progress)
        ctl.on_progress = [&](const tuner::Progress& p) { control.on_progress(p, run_no, runs); };
      // The seed is the run index: scenario draws and optimizer streams are keyed by it.
      tuner::RunResult r =
          tuner::run_tuning(evaluator, spec, seed, seed, job.budget.evaluations, ctl);
      if (control.on_run_end) control.on_run_end();
      if (r.interrupted) {
        out.interrupted = true;
        out.completed = completed;
        return out;
      }
      completed.push_back(run_record_json(r));
      fs::create_directories(done_dir);
      write_file_atomically((done_dir / (std::to_string(completed.size()) + ".json")).string(),
                            completed.back().dump() + "\n");
      write_checkpoint(nullptr);
    }
  }
  OutputContext ctx{folder,     pj.given,  pj.resolved, pj.hash, job,
                    pj.problem, evaluator, completed,   t_start, control.command};
  out.summary = write_outputs(ctx);
  out.completed = completed;
  return out;
}

}  // namespace tuner_cli
