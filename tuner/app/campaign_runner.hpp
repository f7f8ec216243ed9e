// One job's campaign (every optimizer x seed) run into a given run folder, shared by `tuner run`
// and the service workers (`tuner serve`): the only campaign loop of the command.
//
// The folder holds job.json, job.resolved.json, checkpoint.json (rewritten atomically after
// every optimizer batch, i.e. every PSO / SSA iteration) and, when the campaign finishes, the
// outputs of write_outputs() (result.json, history.csv, gains.*, report.html). When the folder
// already holds a checkpoint.json of the same job (hash checked), the campaign continues from it
// and finishes bit-identical to an uninterrupted run.
//
// Thread safety: run_campaign() may run concurrently for different folders (each call owns its
// Evaluator); two calls on the same folder race on its files.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "jobs/job_spec.hpp"
#include "resources.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"

namespace tuner_cli {

/// What the command line may replace in a job before it runs.
struct JobOverrides {
  std::optional<int> threads;
  std::optional<std::uint64_t> seed;
  std::optional<std::int64_t> budget;
  std::string out_dir;  ///< empty = the job's outputs.dir
  /// Caps above the job's own /limits (a server's): the job's limits are lowered to them.
  std::optional<std::int64_t> max_memory_mib;
  std::optional<double> max_plant_steps;
};

/// A validated job with everything derived from it.
struct PreparedJob {
  nlohmann::json given;     ///< the job as submitted
  jobs::JobSpec job;        ///< overrides applied
  nlohmann::json resolved;  ///< jobs::resolved_json(job) with the job's own outputs.dir (not --out)
  std::string hash;         ///< jobs::job_hash of the job without threads and outputs.dir
  tuner::TuningProblem problem;
  ResourceEstimate resources;  ///< estimate_resources() of the job, checked against its limits
};

/// Parses, validates and maps a job. Throws jobs::JobError (every issue, `file` in messages).
PreparedJob prepare_job(const nlohmann::json& given, const std::string& file,
                        const JobOverrides& overrides = {});

/// The one way a job file enters the tuner (validate, run, the paper experiments' jobs; the
/// service does the same with a request body): read with the input size limit, parsed strictly
/// (jobs::parse_json_text: malformed JSON, duplicate keys and numbers out of range are issues
/// with their pointer), then prepare_job(), which also makes the checks only the engine can
/// make (resources within /limits, the arm reference reachable, optimizer options against the
/// budget). Throws jobs::JobError with every issue.
PreparedJob load_job_file(const std::string& path, const JobOverrides& overrides = {});

/// `tuner validate FILE...`: load_job_file() of each file, every issue printed as
/// "FILE: POINTER: MESSAGE" ("(document)" for the whole file); 0 when every file is valid, 2
/// otherwise.
int validate_job_files(const std::vector<std::string>& files, std::ostream& err);

/// Writes job.json and job.resolved.json into an existing folder (atomically).
void write_job_files(const PreparedJob& job, const std::filesystem::path& folder);

/// Callbacks and stop flag of a campaign. Every callback runs on the calling thread.
struct CampaignControl {
  const std::atomic<bool>* stop = nullptr;  ///< true: stop after the current batch (resumable)
  /// After every batch: progress of run `run` (1-based) of `runs`.
  std::function<void(const tuner::Progress&, int run, int runs)> on_progress;
  /// When a run ends (finished or interrupted), e.g. to end a progress line.
  std::function<void()> on_run_end;
  /// Once, after the evaluator is built (before the first batch).
  std::function<void(const tuner::Evaluator&)> on_start;
  std::string command;  ///< provenance: the command that started the campaign
  /// The command-line overrides the run started with ({"seed": S, "budget": N}), kept in the
  /// checkpoint so that `tuner run --resume DIR` alone continues it.
  nlohmann::json overrides = nlohmann::json::object();
  /// Evaluator to use (e.g. one with an MPI pair executor attached); null: build one.
  tuner::Evaluator* evaluator = nullptr;
};

struct CampaignOutcome {
  bool interrupted = false;  ///< stopped by the stop flag; checkpoint.json allows resuming
  bool resumed = false;      ///< started from an existing checkpoint.json
  nlohmann::json completed;  ///< run_record_json() of every finished run
  nlohmann::json summary;    ///< write_outputs() summary (null when interrupted)
};

/// Runs, or continues from folder/checkpoint.json, the campaign of `job` in `folder` (which
/// must exist and hold the job files). Throws std::runtime_error when the checkpoint belongs to
/// another job (different hash) and on file errors; jobs::JobError is impossible here.
CampaignOutcome run_campaign(const PreparedJob& job, const std::filesystem::path& folder,
                             const CampaignControl& control);

}  // namespace tuner_cli
