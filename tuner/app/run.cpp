// `tuner run JOB.json [--threads N] [--seed S] [--budget N] [--out DIR] [--resume RUN_DIR]
//  [--json]`: the whole campaign (optimizers x seeds) of a job, with a progress bar on a
// terminal, a checkpoint after every batch, clean stop on Ctrl-C (resumable), and a run folder.
#include "run.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli_common.hpp"
#include "distributed.hpp"
#include "job_problem.hpp"
#include "jobs/job_spec.hpp"
#include "outputs.hpp"
#include "results/files.hpp"
#include "tuner/campaign.hpp"

namespace tuner_cli {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::atomic<bool> g_stop{false};
extern "C" void on_sigint(int) {
  g_stop.store(true);
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  const long t = std::lround(s);
  std::ostringstream os;
  if (t >= 3600)
    os << t / 3600 << "h" << std::setw(2) << std::setfill('0') << (t % 3600) / 60 << "m";
  else if (t >= 60)
    os << t / 60 << "m" << std::setw(2) << std::setfill('0') << t % 60 << "s";
  else
    os << t << "s";
  return os.str();
}

// Progress on stderr: a redrawn bar on a terminal, plain lines (at most one per second and
// one per finished run) otherwise.
class ProgressPrinter {
 public:
  ProgressPrinter() : tty_(::isatty(2) == 1) {}
  void update(const tuner::Progress& p, int run, int runs) {
    const auto now = std::chrono::steady_clock::now();
    const double frac =
        p.budget > 0 ? static_cast<double>(p.evaluations) / static_cast<double>(p.budget) : 0.0;
    const double eta = p.evaluations_per_s > 0
                           ? static_cast<double>(p.budget - p.evaluations) / p.evaluations_per_s
                           : NAN;
    std::ostringstream line;
    line << "[" << run << "/" << runs << "] " << p.optimizer << " seed " << p.seed << "  ";
    if (tty_) {
      const int width = 24, filled = static_cast<int>(std::lround(frac * width));
      line << "[" << std::string(static_cast<size_t>(filled), '#')
           << std::string(static_cast<size_t>(width - filled), '.') << "] ";
    }
    line << "it " << p.iteration << "  eval " << p.evaluations << "/" << p.budget << "  best "
         << std::setprecision(6) << p.best_cost << "  " << std::setprecision(4)
         << p.evaluations_per_s << " eval/s  left " << format_duration(eta);
    if (tty_) {
      std::cerr << "\r" << line.str() << "\033[K" << std::flush;
    } else if (now - last_ >= std::chrono::seconds(1) || p.evaluations >= p.budget) {
      std::cerr << line.str() << "\n";
      last_ = now;
    }
  }
  void finish_line() {
    if (tty_) std::cerr << "\n";
  }

 private:
  bool tty_;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace

int run_job(const RunOptions& opt) {
  // Under mpirun every rank runs this set-up (parse the job, build the Evaluator); rank 0 alone
  // touches the run folder. A failure on any rank is reported in the handshake, so that no rank
  // waits for another (distributed.hpp).
  const std::unique_ptr<Distributed> dist = Distributed::start_if_launched();
  const bool root = !dist || dist->is_root();
  json given, resolved, checkpoint = json::object();
  jobs::JobSpec job;
  tuner::TuningProblem problem;
  std::string hash;
  fs::path folder;
  std::unique_ptr<tuner::Evaluator> evaluator_owner;
  std::exception_ptr failure;
  try {
    given = read_json_file(opt.job_path);
    job = jobs::parse(given, opt.job_path);
    if (opt.seed) job.seeds = {*opt.seed};
    if (opt.threads) job.threads = *opt.threads;
    if (opt.budget) job.budget.evaluations = *opt.budget;
    if (!opt.out_dir.empty()) job.outputs.dir = opt.out_dir;
    problem = problem_from_job(job, opt.job_path);
    resolved = jobs::resolved_json(job);
    // The hash identifies what determines the numbers: thread count and output folder do not.
    jobs::JobSpec hashed = job;
    hashed.threads = 0;
    hashed.outputs.dir = jobs::OutputsSpec{}.dir;
    hash = jobs::job_hash(hashed);

    // Run folder: new, or the one being resumed.
    if (root && !opt.resume_dir.empty()) {
      folder = opt.resume_dir;
      const fs::path cp = folder / "checkpoint.json";
      if (!fs::exists(cp))
        throw std::runtime_error("cannot resume: " + cp.string() + " does not exist");
      checkpoint = read_json_file(cp.string());
      if (checkpoint.value("job_hash", std::string()) != hash)
        throw std::runtime_error(
            "cannot resume: " + folder.string() + " was started from a different job (hash " +
            checkpoint.value("job_hash", std::string("?")) + ", this job " + hash + ")");
    } else if (root) {
      folder = make_run_folder(job.outputs.dir, job.name);
      write_file_atomically((folder / "job.json").string(), given.dump(2) + "\n");
      write_file_atomically((folder / "job.resolved.json").string(), resolved.dump(2) + "\n");
    }
    evaluator_owner = std::make_unique<tuner::Evaluator>(problem, job.threads);
  } catch (...) {
    if (!dist) throw;
    failure = std::current_exception();
  }
  if (dist) {
    if (!dist->handshake(failure, hash, evaluator_owner ? evaluator_owner->threads_used() : 0))
      return 1;  // another rank failed; rank 0 reports it
    if (!root) {
      dist->serve(*evaluator_owner);
      return 0;
    }
    dist->attach(*evaluator_owner);
  }
  tuner::Evaluator& evaluator = *evaluator_owner;
  const std::string launcher =
      dist ? "mpirun -np " + std::to_string(dist->ranks()) + " " : std::string();
  const std::string resume_hint =
      launcher + "tuner run " + opt.job_path + " --resume " + folder.string();
  if (dist)
    dist->set_termination_message(
        "tuner: terminated by the MPI launcher (a rank died, or the job was cancelled); the run "
        "folder keeps the checkpoint of the last finished batch. Resume with:\n  " +
        resume_hint + "\n");
  std::cerr << "tuner: run folder " << folder.string() << "\n";
  std::cerr << "tuner: " << problem.controller_type << ", " << evaluator.bounds().dimension()
            << " tuned parameters, " << problem.scenarios.size() << " tuning + "
            << problem.validation.size() << " held-out scenarios, " << job.optimizers.size()
            << " optimizer(s) x " << job.seeds.size() << " seed(s), budget "
            << job.budget.evaluations << " evaluations each, " << evaluator.threads_used()
            << " thread(s)";
  if (dist) std::cerr << " x " << dist->ranks() << " MPI ranks";
  std::cerr << "\n";

  g_stop = false;
  auto previous = std::signal(SIGINT, on_sigint);
  ProgressPrinter progress;
  json completed = checkpoint.value("completed", json::array());
  const int runs = static_cast<int>(job.optimizers.size() * job.seeds.size());
  int run_no = 0;
  bool interrupted = false;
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
      ctl.stop = &g_stop;
      const json& current = checkpoint.contains("current") ? checkpoint["current"] : json();
      if (current.is_object() && current.value("optimizer", std::string()) == spec.display_name() &&
          current.value("seed", std::uint64_t{0}) == seed)
        ctl.resume_from = current;
      ctl.on_checkpoint = [&](const json& c) {
        json cp = {
            {"job_hash", hash}, {"started_utc", t_start}, {"completed", completed}, {"current", c}};
        write_file_atomically((folder / "checkpoint.json").string(), cp.dump() + "\n");
      };
      ctl.on_progress = [&](const tuner::Progress& p) { progress.update(p, run_no, runs); };
      // The seed is the run index: scenario draws and optimizer streams are keyed by it.
      tuner::RunResult r =
          tuner::run_tuning(evaluator, spec, seed, seed, job.budget.evaluations, ctl);
      progress.finish_line();
      if (r.interrupted) {
        interrupted = true;
        break;
      }
      completed.push_back(run_record_json(r));
      write_file_atomically(
          (folder / "checkpoint.json").string(),
          json{{"job_hash", hash}, {"started_utc", t_start}, {"completed", completed}}.dump() +
              "\n");
    }
    if (interrupted) break;
  }
  std::signal(SIGINT, previous);
  if (interrupted) {
    std::cerr << "tuner: interrupted; the run folder keeps a checkpoint. Resume with:\n  "
              << resume_hint << "\n";
    return 130;
  }
  OutputContext ctx{folder,  given,     resolved,  hash,    job,
                    problem, evaluator, completed, t_start, opt.command};
  const json summary = write_outputs(ctx);
  if (opt.json_output) {
    std::cout << summary.dump(2) << "\n";
  } else {
    std::cout << "run folder: " << folder.string() << "\n";
    std::cout << std::left << std::setw(22) << "optimizer" << std::setw(8) << "seed"
              << std::setw(14) << "best cost" << std::setw(14) << "tuning" << std::setw(14)
              << "held-out"
              << "evaluations\n";
    for (const auto& c : completed) {
      auto num = [](const json& v) { return v.is_number() ? v.get<double>() : NAN; };
      std::cout << std::left << std::setw(22) << c["optimizer"].get<std::string>() << std::setw(8)
                << c["seed"].get<std::uint64_t>() << std::setw(14) << std::setprecision(6)
                << num(c["summary"]["best_cost"]) << std::setw(14) << num(c["tuning_cost"])
                << std::setw(14) << num(c["validation_cost"]) << c["summary"]["evaluations"]
                << "\n";
    }
  }
  return 0;
}

}  // namespace tuner_cli
