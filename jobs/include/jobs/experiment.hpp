// Experiment files of the seed paper's section 4 (jobs/paper/*.json, schema
// jobs/schema/experiment.schema.json, fields in docs/paper.md): one base job shared by every
// variant (plant, reference, scenarios, objective, budget, simulation), the variants (a
// controller, and whether and how it is tuned), the paper's number for every cell it reports,
// the orderings it claims, the plots that correspond to its figures, and the choices the paper
// leaves open with the reason for each.
//
// parse_experiment() reports EVERY problem at once, each named by its JSON pointer in the
// experiment file: its own fields, and the problems jobs::validate() finds in the job of each
// variant (base_job + the variant's controller / optimizer / rbf_fit), mapped back to where the
// field is written (/base_job/..., /variants/2/controller/...).
//
// Thread safety: reentrant.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "jobs/validate.hpp"

namespace jobs {

/// A metric the experiment command computes per (variant, scenario) rollout.
struct ExperimentMetricInfo {
  std::string_view name;         ///< e.g. "error_band"
  std::string_view unit;         ///< e.g. "m"
  std::string_view description;  ///< definition (docs/paper.md "Metrics")
  /// A seed without a value (the rollout stopped early, the error never settled, the step was
  /// never completed) is worse than any value: true for the errors, times and overshoot (lower
  /// is better), false for the speeds.
  bool missing_ranks_last = true;
};
/// Every metric a cell, claim or bar plot may name, in a fixed order.
std::span<const ExperimentMetricInfo> experiment_metrics();
const ExperimentMetricInfo* find_experiment_metric(std::string_view name);

struct ExperimentVariant {
  std::string name;           ///< label in the report, e.g. "PSO-RBF-FOSMC"
  std::string description;    ///< what it is, in the paper's words
  nlohmann::json controller;  ///< a job "controller" object
  nlohmann::json optimizer;   ///< a job optimizer object; null = not tuned (its values)
  nlohmann::json rbf_fit;     ///< a job "rbf_fit" object; null = the base job's
  bool tuned() const { return !optimizer.is_null(); }
};

/// One number of the paper beside ours: (variant, scenario, metric).
struct ExperimentCell {
  std::string variant, scenario, metric;
  std::optional<double> paper;  ///< nullopt: the paper does not report this cell
  std::string source;           ///< where the paper says it ("Figure 7a, section 4.1 text")
  std::string note;             ///< how the number was read (e.g. derived from a difference)
};

/// A ranking the paper claims without (all) numbers: `best` has the lowest ("lowest") or
/// highest ("highest") value of `metric` on `scenario` among the variants of its cells.
struct ExperimentClaim {
  std::string scenario, metric, best, direction, source;
};

struct ExperimentPlot {
  std::string file;    ///< SVG file name in the report folder
  std::string figure;  ///< the paper's figure it corresponds to ("Figure 7")
  std::string kind;    ///< "error" | "position" | "x_speed" | "bars"
  std::string title;
  std::vector<std::string> scenarios;  ///< error/position/x_speed: exactly one; bars: >= 1
  std::string metric;                  ///< bars only
  bool log_y = false;                  ///< bars: log10 value axis
};

struct ExperimentChoice {
  std::string what, choice, reason;
};

struct ExperimentSpec {
  std::string name;  ///< folder-safe, e.g. "robustness"
  std::string title;
  std::string paper;  ///< the part of the paper it reproduces
  std::vector<std::uint64_t> seeds{1, 2, 3};
  nlohmann::json base_job;
  /// Signal whose band / settling the cells "error_band" and "error_settling_time" measure:
  /// "along_track" (m), "lateral" (m) or "joint1" (rad).
  std::string feedback_error = "along_track";
  double steady_window = 0.5;     ///< s, final window of error_band and final_x_speed
  double settle_fraction = 0.02;  ///< error_settling_time band as a fraction of the peak
  std::vector<ExperimentVariant> variants;
  std::vector<ExperimentCell> cells;
  std::vector<ExperimentClaim> claims;
  std::vector<ExperimentPlot> plots;
  std::vector<ExperimentChoice> choices;

  /// Names of the scenarios of the base job (tuning then validation), in order.
  std::vector<std::string> scenario_names() const;
  /// The job of variant i: base_job with the variant's controller, optimizer (when tuned) and
  /// rbf_fit, named "<experiment>-<variant slug>", with the experiment's seeds.
  nlohmann::json variant_job(std::size_t i) const;
};

/// Validates and converts an experiment file. Throws JobError with every issue.
ExperimentSpec parse_experiment(const nlohmann::json& file_json, const std::string& file = "");

}  // namespace jobs
