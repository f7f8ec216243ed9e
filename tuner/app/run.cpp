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

#include "campaign_runner.hpp"
#include "cli_common.hpp"
#include "distributed.hpp"
#include "outputs.hpp"
#include "resources.hpp"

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

int run_job(const RunOptions& given_options) {
  // `tuner run --resume DIR` alone: the job of the folder with the overrides its checkpoint
  // recorded (a --seed or --budget given now wins, and the job hash says whether it fits).
  RunOptions opt = given_options;
  if (opt.job_path.empty()) {
    if (opt.resume_dir.empty())
      throw InputError("tuner run", {{"", "give a job file, or --resume RUN_DIR"}});
    opt.job_path = (fs::path(opt.resume_dir) / "job.json").string();
  }
  if (!opt.resume_dir.empty()) {
    const fs::path cp = fs::path(opt.resume_dir) / "checkpoint.json";
    if (fs::exists(cp)) {
      const json recorded = read_json_file(cp.string()).value("overrides", json::object());
      if (!opt.seed && recorded.contains("seed") && recorded["seed"].is_number_unsigned())
        opt.seed = recorded["seed"].get<std::uint64_t>();
      if (!opt.budget && recorded.contains("budget") && recorded["budget"].is_number_integer())
        opt.budget = recorded["budget"].get<std::int64_t>();
    }
  }
  // Under mpirun every rank runs this set-up (parse the job, build the Evaluator); rank 0 alone
  // touches the run folder and runs the campaign. A failure on any rank is reported in the
  // handshake, so that no rank waits for another (distributed.hpp).
  const std::unique_ptr<Distributed> dist = Distributed::start_if_launched();
  const bool root = !dist || dist->is_root();
  PreparedJob pj;
  fs::path folder;
  std::unique_ptr<tuner::Evaluator> evaluator_owner;
  std::exception_ptr failure;
  try {
    JobOverrides overrides;
    overrides.threads = opt.threads;
    overrides.seed = opt.seed;
    overrides.budget = opt.budget;
    overrides.out_dir = opt.out_dir;
    pj = load_job_file(opt.job_path, overrides);
    const json& given = pj.given;
    // Run folder: new, or the one being resumed.
    if (root && !opt.resume_dir.empty()) {
      folder = opt.resume_dir;
      if (!fs::is_directory(folder) ||
          !(fs::exists(folder / "checkpoint.json") || fs::exists(folder / "job.json")))
        throw std::runtime_error("cannot resume: " + folder.string() +
                                 " is not a run folder (it has neither checkpoint.json nor "
                                 "job.json)");
      // Temporary files of writes a kill interrupted (".checkpoint.json.tmp-<pid>-<n>").
      for (const auto& entry : fs::directory_iterator(folder)) {
        const std::string name = entry.path().filename().string();
        if (name.size() > 1 && name[0] == '.' && name.find(".tmp-") != std::string::npos)
          fs::remove(entry.path());
      }
      if (!fs::exists(folder / "checkpoint.json")) {
        // Only this job's folder: job.json holds the job as it was given.
        if (read_json_file((folder / "job.json").string()) != given)
          throw std::runtime_error("cannot resume: " + (folder / "job.json").string() +
                                   " is another job than " + opt.job_path);
        // Stopped before its first checkpoint: nothing to continue, so start it over here.
        std::cerr << "tuner: " << (folder / "checkpoint.json").string()
                  << " does not exist (the run stopped before its first batch ended): starting "
                     "the run from the beginning in this folder\n";
        write_job_files(pj, folder);
      }
    } else if (root) {
      folder = make_run_folder(pj.job.outputs.dir, pj.job.name);
      write_job_files(pj, folder);
    }
    evaluator_owner = std::make_unique<tuner::Evaluator>(pj.problem, pj.job.threads);
  } catch (...) {
    if (!dist) throw;
    failure = std::current_exception();
  }
  if (dist) {
    if (!dist->handshake(failure, pj.hash, evaluator_owner ? evaluator_owner->threads_used() : 0))
      return 1;  // another rank failed; rank 0 reports it
    if (!root) {
      dist->serve(*evaluator_owner);
      return 0;
    }
    dist->attach(*evaluator_owner);
  }
  const jobs::JobSpec& job = pj.job;
  const std::string launcher =
      dist ? "mpirun -np " + std::to_string(dist->ranks()) + " " : std::string();
  // The checkpoint records the overrides, so the folder alone resumes the run.
  const std::string resume_hint = launcher + "tuner run --resume " + folder.string();
  if (dist)
    dist->set_termination_message(
        "tuner: terminated by the MPI launcher (a rank died, or the job was cancelled); the run "
        "folder keeps the checkpoint of the last finished batch. Resume with:\n  " +
        resume_hint + "\n");
  std::cerr << "tuner: run folder " << folder.string() << "\n";

  g_stop = false;
  auto previous = std::signal(SIGINT, on_sigint);
  ProgressPrinter progress;
  CampaignControl control;
  control.stop = &g_stop;
  control.command = opt.command;
  if (opt.seed) control.overrides["seed"] = *opt.seed;
  if (opt.budget) control.overrides["budget"] = *opt.budget;
  control.evaluator = evaluator_owner.get();
  control.on_start = [&](const tuner::Evaluator& evaluator) {
    std::cerr << "tuner: " << pj.problem.controller_type << ", " << evaluator.bounds().dimension()
              << " tuned parameters, " << pj.problem.scenarios.size() << " tuning + "
              << pj.problem.validation.size() << " held-out scenarios, " << job.optimizers.size()
              << " optimizer(s) x " << job.seeds.size() << " seed(s), budget "
              << job.budget.evaluations << " evaluations each, " << evaluator.threads_used()
              << " thread(s)";
    if (dist) std::cerr << " x " << dist->ranks() << " MPI ranks";
    std::cerr << "; at most " << human_bytes(pj.resources.peak_bytes) << " of memory (limit "
              << job.limits.memory_mib << " MiB)\n";
  };
  // The memory cap at run time: checked after every batch; above it the run stops as after
  // Ctrl-C (the checkpoint of the last batch stays) and says why.
  const double memory_cap = static_cast<double>(job.limits.memory_mib) * 1024.0 * 1024.0;
  double memory_seen = 0.0;
  control.on_progress = [&](const tuner::Progress& p, int run, int runs) {
    progress.update(p, run, runs);
    const double rss = resident_bytes();
    if (rss > memory_cap && memory_seen == 0.0) {
      memory_seen = rss;
      g_stop = true;
    }
  };
  control.on_run_end = [&] { progress.finish_line(); };
  CampaignOutcome outcome;
  try {
    outcome = run_campaign(pj, folder, control);
  } catch (...) {
    std::signal(SIGINT, previous);
    throw;
  }
  std::signal(SIGINT, previous);
  if (outcome.interrupted && memory_seen > 0.0) {
    std::cerr << "tuner: error: the run used " << human_bytes(memory_seen)
              << " of memory, above /limits/memory_mib = " << job.limits.memory_mib
              << " MiB (the estimate was " << human_bytes(pj.resources.peak_bytes)
              << "); it stopped after its last batch, and the run folder keeps that checkpoint. "
                 "Raise /limits/memory_mib in "
              << (folder / "job.json").string() << " and resume with:\n  " << resume_hint << "\n";
    return 1;
  }
  if (outcome.interrupted) {
    std::cerr << "tuner: interrupted; the run folder keeps a checkpoint. Resume with:\n  "
              << resume_hint << "\n";
    return 130;
  }
  const json& completed = outcome.completed;
  outcome.summary["memory"] = {{"estimated_peak_bytes", pj.resources.peak_bytes},
                               {"peak_resident_bytes", peak_resident_bytes()},
                               {"limit_bytes", memory_cap}};
  if (dist)  // how much of the ranks' time went unused (docs/mpi.md)
    outcome.summary["mpi"] = {{"ranks", dist->ranks()}, {"idle_fraction", dist->idle_fraction()}};
  if (opt.json_output) {
    std::cout << outcome.summary.dump(2) << "\n";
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
    // Deployability diagnostics of every run's final gains: a line per flag.
    for (const auto& c : completed) {
      const json& d = c.value("diagnostics", json());
      if (!d.is_object()) continue;
      const std::string who = c["optimizer"].get<std::string>() + " seed " +
                              std::to_string(c["seed"].get<std::uint64_t>());
      if (d.value("pass", false))  // information lines may follow
        std::cout << "ok: " << who << ": the tuned gains pass every deployability check\n";
      for (const auto& f : d["flags"])
        std::cout << f["severity"].get<std::string>() << ": " << who << ": "
                  << f["message"].get<std::string>() << "; " << f["advice"].get<std::string>()
                  << "\n";
    }
  }
  return 0;
}

}  // namespace tuner_cli
