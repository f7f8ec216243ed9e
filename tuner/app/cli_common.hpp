// Shared helpers of the `tuner` command: input errors with JSON pointers, atomic file writes.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>
#include "plant/model.hpp"
#include "results/export.hpp"

namespace tuner_cli {

/// One problem with user input: where (a JSON pointer) and what is wrong / allowed.
struct InputIssue {
  std::string pointer;
  std::string message;
};

/// Thrown when a job is rejected; the command prints "FILE: POINTER: MESSAGE" per issue and
/// exits with status 2.
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::vector<InputIssue> issues);
  const std::string& file() const { return file_; }
  const std::vector<InputIssue>& issues() const { return issues_; }

 private:
  std::string file_;
  std::vector<InputIssue> issues_;
};

/// The InputError of `file` for a std::invalid_argument("<pointer>: <rule>") of a parser (the
/// whole message as one issue when it does not start with a pointer).
InputError pointer_error(const std::string& file, const std::invalid_argument& e);

/// Reads and parses a JSON file; a missing file or malformed JSON becomes an InputError.
nlohmann::json read_json_file(const std::string& path);

/// Writes `content` to `path` atomically: a temporary file in the same folder, flushed and
/// renamed into place. Throws std::runtime_error on failure (nothing half-written remains).
void write_file_atomically(const std::string& path, const std::string& content);

struct SimulateOptions {
  std::string job_path, trace_path, gains_path, scenario;
  /// Meet the scenario draws (noise, gusts) of the final scoring of the runs with this seed;
  /// default: the gain file's provenance seed, else the scenario as written.
  std::optional<std::uint64_t> seed;
  bool json_output = false;
  /// Use --gains tuned on another plant than the job's (else refused: "/plant: ...").
  bool allow_other_plant = false;
};
/// `tuner simulate`: open loop for controller "none"/"constant" jobs, else one closed-loop
/// rollout of the job's controller (gains from --gains or the job) on one scenario.
int run_simulate(const SimulateOptions& options);
struct VerifyOptions {
  std::string run;          ///< run folder (or its result.json)
  std::string gains_path;   ///< default: <run>/gains.json
  bool float32 = false;     ///< constants rounded to float (GainPrecision::kFloat32)
  int delay = 0;            ///< extra control periods of actuation delay on every channel
  double jitter = 0.0;      ///< s, control-period jitter (SimulationSettings::period_jitter)
  double tolerance = 0.05;  ///< relative change of a metric that is flagged
  bool json_output = false;
};
/// `tuner verify`: re-simulates a run's gain file through the runtime library as the target
/// runs it and compares every metric with the run's. Exit 0 within the tolerance, 4 when a
/// metric changed beyond it (or a rollout stopped that did not), 2 for bad input.
int run_verify(const VerifyOptions& options);

struct EvaluateOptions {
  std::string job_path;
  std::optional<std::uint64_t> seed;  ///< draws of this seed's final scoring (default: first)
  std::optional<int> threads;
  bool held_out = false;  ///< also score the held-out scenarios
  int batch = 256;        ///< most candidates scored together (those already on stdin)
};
/// `tuner evaluate JOB`: reads candidates (JSON objects by tuned-parameter name, one per line)
/// on stdin and writes one JSON line per candidate: {line, cost, scenarios: [{scenario, cost,
/// completed, stop_reason, metrics}], held_out_cost, held_out} or {line, error}. The draws are
/// those of the final scoring of the run with the seed, so a run's best gains get its
/// tuning_cost exactly. Lines that have arrived together (up to `batch`) are scored together,
/// every (candidate, scenario) pair in parallel; a line is answered without waiting for more.
/// Exit 0 (a bad line is an error line), 2 for a bad job.
int run_evaluate(const EvaluateOptions& options);

/// A ROS 2 node name from a job name: characters outside [A-Za-z0-9_] become '_', and a
/// leading digit gets a '_' prefix ("optimizer-comparison" -> "optimizer_comparison").
std::string ros_node_name(const std::string& job_name);

/// Trace CSV column names with their unit as a suffix (docs/results.md, Trace CSV): the
/// coordinates (x_m, y_m, phi_rad, theta_R_rad, q1_rad, ...), the velocities
/// (theta_R_dot_rad_s, ...) and the torques (tau_R_Nm, ...) of `model`.
std::vector<std::string> q_columns(const plant::Model& model);
std::vector<std::string> v_columns(const plant::Model& model);
std::vector<std::string> tau_columns(const plant::Model& model);

/// `tuner compare RUN...`: per optimizer over seeds, pairwise Mann-Whitney U, anytime curves.
int run_compare(const std::vector<std::string>& runs, double target, bool json_output,
                const std::string& html_path, bool allow_mixed = false);
/// `tuner export RUN --format F`: the gain file on stdout.
int run_export(const std::string& run, const std::string& format, const std::string& optimizer,
               std::optional<std::uint64_t> seed, const std::string& node_name = "",
               const results::HeaderOptions& header = {});
int run_simulate_closed_loop(const SimulateOptions& options, const nlohmann::json& job);

}  // namespace tuner_cli
