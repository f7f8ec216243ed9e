// One tuning run (an optimizer with a seed on a TuningProblem) and the campaign of runs
// (optimizers x seeds), DESIGN.md data flow: the optimizer asks for a batch, the Evaluator
// scores it, the costs are told back; after the run the best gains are re-scored on the tuning
// scenarios and on the held-out validation scenarios.
//
// Budget. Every optimizer of a campaign gets the same number of candidate evaluations
// (`budget`); PSO/SSA use whole iterations of their population within it.
//
// Checkpoints. After every told batch the run state (optimizer state, batch counter, work
// counters) is handed to `on_checkpoint` as a plain JSON value; passing it back as
// `resume_from` continues the run bit-identically (same costs, same final result), because
// each batch's scenario draws are keyed by its batch index and the optimizer state is exact.
//
// Thread safety: run_tuning() drives one Evaluator; call it from one thread per problem.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tuner/diagnostics.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/optimizer.hpp"

namespace tuner {

/// An optimizer of a campaign: type ("pso", "nlopt", "ssa", "random", and pagmo2's "cmaes",
/// "xnes", "sade", "pagmo_pso"), a label unique in the campaign, and its options as JSON (fields
/// per docs/optimizers.md; unknown fields rejected).
struct OptimizerSpec {
  std::string type = "pso";
  std::string label;  ///< default: type, or the NLopt algorithm name
  nlohmann::json options = nlohmann::json::object();
  std::string display_name() const;
};

/// Builds an optimizer on `bounds` with `budget` evaluations, `seed` and `run_index`, starting
/// (where the algorithm takes a start point) from `initial_point`. Throws std::invalid_argument
/// naming the option ("pso.population: must be >= 2, got 1").
std::unique_ptr<Optimizer> make_optimizer(const OptimizerSpec& spec, const Bounds& bounds,
                                          std::int64_t budget, std::uint64_t seed,
                                          std::uint64_t run_index,
                                          const Eigen::VectorXd& initial_point);

/// Progress of a run, reported after every batch.
struct Progress {
  std::string optimizer;
  std::uint64_t seed = 0;
  int iteration = 0;  ///< optimizer iterations so far
  std::int64_t evaluations = 0;
  std::int64_t budget = 0;
  double best_cost = 0.0;
  double elapsed_s = 0.0;  ///< wall time of this process for this run
  double evaluations_per_s = 0.0;
};

struct RunControl {
  std::function<void(const Progress&)> on_progress;
  std::function<void(const nlohmann::json&)> on_checkpoint;
  const std::atomic<bool>* stop = nullptr;  ///< set to true to stop after the current batch
  nlohmann::json resume_from;               ///< a checkpoint of the same run, or null
};

/// Result of one (optimizer, seed) run.
struct RunResult {
  std::string optimizer;  ///< label
  std::uint64_t seed = 0;
  std::uint64_t run_index = 0;
  Summary summary;           ///< termination, evaluations, wall time, threads, history
  bool interrupted = false;  ///< stopped by RunControl::stop (resumable from the checkpoint)
  controllers::Params best_params;
  std::vector<std::string> tuned_names;
  Eigen::VectorXd best_x;
  double tuning_cost = 0.0;      ///< best gains re-scored on the tuning scenarios
  double validation_cost = 0.0;  ///< on the held-out scenarios (NaN when there are none)
  std::vector<ScenarioScore> tuning, validation;
  std::vector<RbfFitSummary> rbf_fit;  ///< per channel, when the RBF fit ran
  /// rbf_fit final: whether the fitted weights were kept (Evaluator::fit_rbf_if_not_worse) and
  /// the tuning costs without and with them; empty otherwise.
  std::optional<Evaluator::RbfFitDecision> rbf_fit_decision;
  /// Deployability diagnostics of the final gains (tuner/diagnostics.hpp); empty when
  /// interrupted.
  std::optional<Diagnostics> diagnostics;
  EvaluationStats stats;
  nlohmann::json to_json() const;
};

/// {"kept", "cost_without_fit", "cost_with_fit"} (non-finite costs as null).
nlohmann::json rbf_fit_decision_json(const Evaluator::RbfFitDecision& d);

/// Batch key of the final re-scoring of a run's best gains (RunResult::tuning and ::validation):
/// the scenario draws of those metrics are scenario_with_draws(s, job_seed, run_index,
/// kFinalScoreBatch, index), so a re-simulation of the exported gains meets the same noise.
inline constexpr std::uint64_t kFinalScoreBatch = ~std::uint64_t{0} - 2;

/// Runs one optimizer with one seed on the problem of `evaluator`.
RunResult run_tuning(Evaluator& evaluator, const OptimizerSpec& spec, std::uint64_t seed,
                     std::uint64_t run_index, std::int64_t budget, const RunControl& control = {});

}  // namespace tuner
