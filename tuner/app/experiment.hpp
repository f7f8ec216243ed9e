// `tuner experiment FILE [--seeds N] [--budget-scale X] [--threads N] [--out DIR] [--json]`:
// one experiment of the seed paper's section 4 (jobs/paper/*.json, docs/paper.md). Every
// variant that is tuned is tuned with its optimizer at the same budget, once per seed; the
// final gains (or the untuned variant's values) are scored on every scenario of the base job
// under the final-scoring draws; the report folder gets report.md, report.html, results.json
// and the SVG plots of the file, written into a temporary folder renamed into place.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "jobs/experiment.hpp"

namespace tuner_cli {

struct ExperimentOptions {
  std::string file;
  std::optional<int> seeds;    ///< run the first N seeds of the file (1..N beyond its list)
  double budget_scale = 1.0;   ///< multiplies every tuned variant's evaluation budget
  std::optional<int> threads;  ///< evaluator threads (default: the base job's)
  std::string out_dir;         ///< report folder; default runs/paper/<experiment>/<run id>
  bool json_output = false;    ///< print results.json's summary on stdout
  std::string command;         ///< provenance
};

/// Exit codes: 0 done, 2 invalid experiment file (jobs::JobError / InputError), 1 other errors.
int run_experiment(const ExperimentOptions& options);

// ---- shared between experiment.cpp (runs) and experiment_report.cpp (writes) ----

/// Signals of one rollout for the plots (first seed), sampled at the control period.
struct ExperimentSeries {
  std::vector<double> t, feedback_error, x, x_ref, x_speed, x_speed_ref;
};

struct ExperimentSeedOutcome {
  std::uint64_t seed = 0;
  double tuning_cost = 0.0;  ///< NaN when not tuned
  /// The variant's default values (its untuned gains) under the same objective and draws as
  /// tuning_cost; for an untuned variant, the cost of the values it runs with.
  double untuned_cost = 0.0;
  nlohmann::json diagnostics;  ///< deployability diagnostics of the tuned gains (null: untuned)
  /// rbf_fit: {"kept", "cost_without_fit", "cost_with_fit"} of the final fit (null: no fit)
  nlohmann::json rbf_fit;
  std::int64_t evaluations = 0;
  double wall_time_s = 0.0;
  nlohmann::json gains;  ///< tuned (or used) parameter values by name
  /// scenario -> metric -> value (NaN: undefined or the rollout stopped early)
  std::map<std::string, std::map<std::string, double>> metrics;
  std::map<std::string, std::string> stop_reason;  ///< scenario -> "completed" | reason
};

struct ExperimentVariantOutcome {
  std::string name;
  bool tuned = false;
  nlohmann::json optimizer;  ///< as used (budget-scaled population), null when not tuned
  std::int64_t budget = 0;   ///< evaluations per seed (0 when not tuned)
  std::vector<ExperimentSeedOutcome> seeds;
  std::map<std::string, ExperimentSeries> series;  ///< scenario -> first seed's signals
};

struct ExperimentRun {
  const jobs::ExperimentSpec* spec = nullptr;
  std::string file, command, started_utc;
  double wall_time_s = 0.0;
  double budget_scale = 1.0;
  std::int64_t full_budget = 0;  ///< the base job's budget before scaling
  std::vector<std::uint64_t> seeds;
  std::vector<ExperimentVariantOutcome> variants;
  std::string feedback_error_unit;
};

/// results.json of a finished experiment (cells with medians, spreads, verdicts; orderings).
nlohmann::json experiment_results_json(const ExperimentRun& run);

/// Writes report.md, report.html, results.json and the plots into `folder` (which exists and
/// is empty). Returns results.json.
nlohmann::json write_experiment_report(const ExperimentRun& run, const std::string& folder);

}  // namespace tuner_cli
