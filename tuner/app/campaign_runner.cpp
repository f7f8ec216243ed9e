#include "campaign_runner.hpp"

#include <stdexcept>

#include "cli_common.hpp"
#include "job_problem.hpp"
#include "outputs.hpp"
#include "results/files.hpp"

namespace tuner_cli {

namespace fs = std::filesystem;
using nlohmann::json;

PreparedJob prepare_job(const json& given, const std::string& file, const JobOverrides& o) {
  PreparedJob p;
  p.given = given;
  p.job = jobs::parse(given, file);
  if (o.seed) p.job.seeds = {*o.seed};
  if (o.threads) p.job.threads = *o.threads;
  if (o.budget) p.job.budget.evaluations = *o.budget;
  if (!o.out_dir.empty()) p.job.outputs.dir = o.out_dir;
  p.problem = problem_from_job(p.job, file);
  p.resolved = jobs::resolved_json(p.job);
  // The hash identifies what determines the numbers: thread count and output folder do not.
  jobs::JobSpec hashed = p.job;
  hashed.threads = 0;
  hashed.outputs.dir = jobs::OutputsSpec{}.dir;
  p.hash = jobs::job_hash(hashed);
  return p;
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

  json completed = checkpoint.value("completed", json::array());
  const int runs = static_cast<int>(job.optimizers.size() * job.seeds.size());
  int run_no = 0;
  const std::string t_start = checkpoint.value("started_utc", results::utc_now_iso8601());
  for (const jobs::OptimizerSpec& os : job.optimizers) {
    for (std::uint64_t seed : job.seeds) {
      ++run_no;
      tuner::OptimizerSpec spec;
      spec.type = os.type;
      spec.label = os.name;
      spec.options = os.options;
      bool done_before = false;
      for (const auto& c : completed)
        if (c.value("optimizer", std::string()) == spec.display_name() &&
            c.value("seed", std::uint64_t{0}) == seed)
          done_before = true;
      if (done_before) continue;
      tuner::RunControl ctl;
      ctl.stop = control.stop;
      const json& current = checkpoint.contains("current") ? checkpoint["current"] : json();
      if (current.is_object() && current.value("optimizer", std::string()) == spec.display_name() &&
          current.value("seed", std::uint64_t{0}) == seed)
        ctl.resume_from = current;
      ctl.on_checkpoint = [&](const json& c) {
        json cp = {{"job_hash", pj.hash},
                   {"started_utc", t_start},
                   {"completed", completed},
                   {"current", c}};
        write_file_atomically(cp_path.string(), cp.dump() + "\n");
      };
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
      write_file_atomically(
          cp_path.string(),
          json{{"job_hash", pj.hash}, {"started_utc", t_start}, {"completed", completed}}.dump() +
              "\n");
    }
  }
  OutputContext ctx{folder,     pj.given,  pj.resolved, pj.hash, job,
                    pj.problem, evaluator, completed,   t_start, control.command};
  out.summary = write_outputs(ctx);
  out.completed = completed;
  return out;
}

}  // namespace tuner_cli
