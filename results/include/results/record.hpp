// Campaign record: what `tuner run` writes to result.json, and how compare/export read it
// back. The layout is documented field by field in docs/results.md ("Record layout").
//
// Thread safety: pure functions of their arguments.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "controllers/controller.hpp"
#include "tuner/campaign.hpp"

namespace results {

/// Record layout version written by campaign_record() and accepted by load_campaign().
/// 2: the controller's "settings" hold every structure setting. Version 1 records (read as
/// well) hold the job's settings as given; gain_set_from_record() completes them with
/// controllers::settings_of_version_1().
inline constexpr int kRecordSchemaVersion = 2;
/// Value of the record's "format" field.
inline constexpr const char* kRecordFormat = "tuner-campaign-record";

/// Where and how a campaign ran.
struct Provenance {
  std::string tool_version;  ///< e.g. "0.1.0"
  std::string job_hash;      ///< jobs::job_hash() of the resolved job
  std::string host;          ///< hostname
  int threads = 0;           ///< evaluator threads used (per process)
  int processes = 1;         ///< processes that ran rollouts (MPI ranks; 1 without MPI)
  std::string started_utc;   ///< ISO 8601, e.g. "2025-03-14T09:26:53Z"
  std::string finished_utc;  ///< ISO 8601
  std::string command;       ///< the command line, e.g. "tuner run jobs/examples/x.json"

  nlohmann::json to_json() const;
  /// Missing fields keep their defaults; wrong types throw std::invalid_argument naming them.
  static Provenance from_json(const nlohmann::json& j);
};

/// Names of the controller's channels: "wheel_r", "wheel_l" (mobile base), "joint_1" ...
std::vector<std::string> channel_names(const controllers::Controller& controller);

/// The "controller" object of the record (docs/results.md): type, parameter description
/// (ParamInfo fields), channel names, control period, the fractional operator settings at the
/// control period (h = control period; alpha as configured, overridden by a parameter named
/// "alpha" in the gain set), the RBF options, and "settings": every structure setting
/// (controllers::controller_settings_json), so that the record does not depend on defaults.
nlohmann::json controller_json(const controllers::Controller& controller);

/// JSON of one ParamInfo: {name, unit, description, default, lower, upper, log_scale}.
nlohmann::json param_info_json(const controllers::ParamInfo& info);

/// RBF constants of one channel: {"inputs": m, "hidden": n, "centres": [[c_1 per input],
/// ...] (m rows of n), "widths": [n], "weights": [n]}.
nlohmann::json rbf_params_json(const controllers::RbfParams& rbf);

/// result.json content. Each run is RunResult::to_json() plus "best_rbf" (rbf_params_json per
/// channel of best_params.rbf; empty = the default network of the RBF options). `extra` must
/// be an object; its members are copied to the top level. The members "controller"
/// (controller_json()) and "failure_penalty" are expected there (gain export and compare read
/// them). Throws std::invalid_argument if `extra` is not an object or uses a reserved key
/// (format, schema_version, job, job_resolved, provenance, runs).
nlohmann::json campaign_record(const nlohmann::json& job_as_given,
                               const nlohmann::json& job_resolved, const Provenance& provenance,
                               const std::vector<tuner::RunResult>& runs,
                               const nlohmann::json& extra = nlohmann::json::object());

/// history.csv: header "optimizer,seed,evaluations,best_cost", one row per history entry of
/// every run in order; best_cost in shortest round-trip form ("inf" for +inf).
std::string history_csv(const std::vector<tuner::RunResult>& runs);

/// Reads result.json (`path` is the file or a run folder holding result.json) and checks the
/// format and schema version. Throws std::runtime_error naming the path and the problem.
nlohmann::json load_campaign(const std::filesystem::path& path);

/// A number of a record: JSON numbers as is, "inf"/"-inf"/"nan" strings and null (= NaN) as
/// the special values. Throws std::invalid_argument otherwise.
double record_number(const nlohmann::json& j);

/// Index of the run with the lowest finite tuning cost (ties: first); if none is finite, the
/// lowest summary best cost. Throws std::invalid_argument if the record has no runs.
size_t best_run_index(const nlohmann::json& record);

/// Index of the run with this optimizer label and seed. Throws std::invalid_argument listing
/// the runs present if there is none.
size_t find_run(const nlohmann::json& record, const std::string& optimizer, std::uint64_t seed);

/// The failure penalty of a record: top-level "failure_penalty", else
/// job_resolved.objective.failure_penalty, else 100 (tuner::ObjectiveSpec default).
double record_failure_penalty(const nlohmann::json& record);

}  // namespace results
