// Batch evaluation of candidate gain vectors: every (candidate, scenario) pair is one rollout,
// run with TBB over all pairs of the batch (pagmo2's batch evaluator idea).
//
// Determinism: results are written into slots indexed by (candidate, scenario), and the
// aggregation runs afterwards in a fixed order, so the costs are bit-identical whatever the
// number of threads. Random scenario draws (sensor noise, random gusts) come from streams keyed
// by (job seed, run, batch, scenario), never from the thread: common random numbers, every
// candidate of one batch meets the same draws.
//
// Where the pairs run is the PairExecutor's business (tuner/pair_executor.hpp): this process's
// TBB threads by default, MPI ranks with tuner/mpi_executor.hpp. The Evaluator prepares each
// batch (prepare_batch), runs pairs when asked (run_pairs) and aggregates; an executor that
// sends pairs to another process has it build the same Evaluator from the same problem and call
// prepare_batch / run_pairs there.
//
// Thread safety: an Evaluator is driven by one thread; it parallelises internally. The
// TuningProblem it points to must outlive it and stay unchanged.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "controllers/controller.hpp"
#include "tuner/diagnostics.hpp"
#include "tuner/objective.hpp"
#include "tuner/optimizer.hpp"
#include "tuner/rbf_fit.hpp"
#include "tuner/rollout.hpp"

namespace tuner {

/// RBF weight fitting by least squares (seed section 3.1: "least squares method").
enum class RbfFitMode {
  kNone,            ///< online adaptation only, from the loaded/default initial weights
  kFinal,           ///< fit once for the final gains (every tuning scenario), then re-score
  kEveryEvaluation  ///< two-level tuning: fit for every candidate before scoring it
};
RbfFitMode rbf_fit_mode_from_string(const std::string& name);  ///< none | final | every_evaluation
std::string to_string(RbfFitMode m);

/// Everything that defines the cost of a gain vector. Plain value.
struct TuningProblem {
  plant::ModelDescription plant = plant::default_description();  ///< the nominal plant
  std::string controller_type = "fosmc";
  controllers::ControllerSettings controller_settings{};
  controllers::Params
      base_params{};  ///< values of the parameters that are not tuned (empty = defaults)
  std::vector<std::string> tuned;  ///< names of the tuned parameters (empty = all)
  /// Optional bound overrides for tuned parameters, by name (lower, upper, log_scale).
  struct BoundOverride {
    std::string name;
    double lower = 0, upper = 0;
    bool log_scale = false;
  };
  std::vector<BoundOverride> bounds;
  std::vector<Scenario> scenarios{Scenario{}};  ///< tuning scenarios
  std::vector<Scenario> validation;             ///< held out: scored for the final gains only
  ReferenceSpec reference = default_reference();
  SimulationSettings simulation{};
  ObjectiveSpec objective{};
  std::string reference_controller_type = "pid";  ///< for normalisation
  controllers::ControllerSettings reference_controller_settings{};
  RbfFitMode rbf_fit = RbfFitMode::kNone;
  RbfFitOptions rbf_fit_options{};
  std::uint64_t job_seed = 1;
};

/// Per-scenario outcome of one parameter set.
struct ScenarioScore {
  std::string scenario;
  double cost = 0.0;
  RolloutResult result;
};

/// Counters of the work done (for reports and benchmarks).
struct EvaluationStats {
  std::int64_t candidates = 0;
  std::int64_t rollouts = 0;
  std::int64_t rollouts_stopped_early = 0;  ///< failed (diverged, saturated) or abandoned
  std::int64_t rollouts_abandoned = 0;      ///< stopped by pruning (tuner/pruning.hpp)
  /// Never started because the candidate was already pruned. Always 0 since pruning runs a
  /// candidate's scenarios side by side (every one starts); kept for result.json's format.
  std::int64_t rollouts_skipped = 0;
  double simulated_seconds = 0.0;  ///< sum of simulated time over rollouts
  /// Time not simulated thanks to early stopping: failed, abandoned and skipped rollouts.
  double simulated_seconds_saved = 0.0;
};

/// total += part, field by field.
void add_stats(EvaluationStats* total, const EvaluationStats& part);

class PairExecutor;

/// The (candidate, scenario) pairs of one batch, ready to run: pair k is candidate
/// k / scenarios on scenario k % scenarios. Built by Evaluator::prepare_batch from (X, run,
/// batch, thresholds) alone, so any process holding the same problem builds the same batch.
struct PreparedBatch {
  std::uint64_t run = 0, batch = 0;
  int candidates = 0, scenarios = 0;
  /// Pairs that belong together: whole candidates (a multiple of `scenarios` pairs) when the
  /// batch prunes (a candidate's scenarios run side by side, bounded_cost()) or the RBF is
  /// fitted for every evaluation (the fit is shared by the candidate's pairs), else 2
  /// (run_pairs runs two rollouts at a time, side by side). Executors hand out pairs in
  /// multiples of it, starting at multiples of it; ranges are then whole candidates.
  int unit = 2;
  std::vector<controllers::Params> params;   ///< per candidate (fitted on first use if fitting)
  std::vector<Scenario> draws;               ///< per scenario, with the draws of (run, batch)
  std::unique_ptr<std::once_flag[]> fitted;  ///< per candidate, when fitting every evaluation
  /// Per candidate: its pruning threshold (tuner/pruning.hpp); empty when the batch does not
  /// prune (no threshold given, or all +inf).
  std::vector<double> thresholds;
  /// Per candidate, when the batch prunes: the cost bounded_cost() found (the exact cost, or
  /// the lower bound >= its threshold that pruned it), written by run_pairs with the results.
  std::vector<double> costs;
  int pairs() const { return candidates * scenarios; }
  bool prunes() const { return !thresholds.empty(); }
};

class Evaluator {
 public:
  /// Builds the controller, the true plants of every scenario, the prepared reference and
  /// (when normalising) the reference controller's metrics per scenario. threads: 0 = all
  /// cores. Throws std::invalid_argument naming the problem field when invalid.
  Evaluator(const TuningProblem& problem, int threads);
  ~Evaluator();

  const TuningProblem& problem() const { return *problem_; }
  const controllers::Controller& controller() const { return *controller_; }
  /// Bounds of the tuned parameters (from the controller's description and overrides).
  const Bounds& bounds() const { return bounds_; }
  /// Names of the tuned parameters in the order of the candidate vector.
  const std::vector<std::string>& tuned_names() const { return tuned_names_; }
  /// Start point: the tuned parameters' current values (defaults or base_params).
  Eigen::VectorXd initial_point() const;
  int threads_requested() const { return threads_requested_; }
  int threads_used() const { return threads_used_; }

  /// Full controller parameters for a tuned vector x (size = tuned dimension).
  controllers::Params params_for(const Eigen::VectorXd& x) const;

  /// Costs (size n) of the candidates in the columns of X (d x n) on the tuning scenarios.
  /// `run` and `batch` key the scenario draws (common random numbers within a batch).
  /// prune_above (size n, optional; Optimizer::prune_thresholds()): candidate i's scenarios run
  /// side by side and it is abandoned as soon as its cost is known to be >= prune_above(i)
  /// (tuner/pruning.hpp); its reported cost is then that lower bound (>= the threshold), every
  /// other cost is exactly the unpruned one. Candidates run in parallel on whatever the
  /// executor offers (threads, MPI ranks), with the same decisions, costs and work counters.
  /// Null or all +inf: no pruning, and every (candidate, scenario) pair runs in parallel.
  void evaluate(const Eigen::MatrixXd& X, std::uint64_t run, std::uint64_t batch,
                Eigen::VectorXd* costs, const Eigen::VectorXd* prune_above = nullptr);

  /// The pairs of the batch (X: d x n candidates in columns) with the draws of (run, batch).
  /// prune_above (size n, optional): evaluate()'s pruning thresholds; the batch prunes when one
  /// of them is finite. Throws std::invalid_argument if X has the wrong number of rows or
  /// prune_above the wrong size.
  PreparedBatch prepare_batch(const Eigen::MatrixXd& X, std::uint64_t run, std::uint64_t batch,
                              const Eigen::VectorXd* prune_above = nullptr) const;
  /// Runs pairs of `batch` with this Evaluator's threads: each thread calls take(&k0, &k1)
  /// until it returns false and runs pairs k0 <= k < k1 into out[k] (out.size() =
  /// batch.pairs()). `take` is called concurrently and must be thread-safe; the ranges it hands
  /// out must be disjoint. Called by executors, from one thread at a time. In a pruning batch
  /// the ranges are whole candidates (batch.unit); each candidate runs under bounded_cost()
  /// with its threshold and its cost goes to batch.costs.
  /// poll (optional): called by the calling thread alone, which is one of the threads that run
  /// pairs: after each of its pairs (or two pairs run side by side) and every kPollSamples
  /// recorded samples inside its
  /// rollouts (a RolloutMonitor that never abandons, so every result is unchanged). For an
  /// executor whose calling thread has other work besides rollouts (tuner::mpi: answering the
  /// other ranks) and must not start a thread for it. The other threads never call it.
  void run_pairs(PreparedBatch& batch, const std::function<bool(int*, int*)>& take,
                 std::span<RolloutResult> out, const std::function<void()>& poll = {});
  /// Recorded samples between two calls of run_pairs' poll inside a rollout.
  static constexpr int kPollSamples = 16;
  /// Replaces where pairs run (default: a LocalPairExecutor). Null restores the default.
  void set_pair_executor(std::shared_ptr<PairExecutor> executor);
  /// Processes that run pairs (1 unless an MPI executor is set).
  int processes() const;

  /// Scores one parameter set on the given scenarios (tuning or validation) with the draws of
  /// (run, batch); returns per-scenario details and the aggregate in *aggregate.
  /// channels (optional): per scenario, the actuator figures of its rollout
  /// (channel_diagnostics(), from the rollout's own metric rows: no trace is kept).
  std::vector<ScenarioScore> score(
      const controllers::Params& params, const std::vector<Scenario>& scenarios, std::uint64_t run,
      std::uint64_t batch, double* aggregate,
      std::vector<std::vector<ChannelDiagnostics>>* channels = nullptr);
  /// score() of several parameter sets at once (every (parameter set, scenario) pair in
  /// parallel); result i and aggregates[i] (optional) are exactly score(params[i], ...)'s.
  std::vector<std::vector<ScenarioScore>> score_many(const std::vector<controllers::Params>& params,
                                                     const std::vector<Scenario>& scenarios,
                                                     std::uint64_t run, std::uint64_t batch,
                                                     std::vector<double>* aggregates);
  /// score() on the tuning scenarios with every drive (wheels and joints) `extra_delay` >= 0
  /// control periods later than the scenario's actuation says, with the same draws and the
  /// same normalisation as the tuning scenarios: the delay margin of Diagnostics. Scenarios
  /// with drives of their own (Scenario::own_drives: the job's own margin cases) keep theirs.
  std::vector<ScenarioScore> score_late_drives(const controllers::Params& params, int extra_delay,
                                               std::uint64_t run, std::uint64_t batch,
                                               double* aggregate);
  /// score() on the tuning scenarios with Gaussian noise of standard deviation `excitation`
  /// (rad, > 0) added in quadrature to every wheel- and joint-angle measurement, the draws and
  /// the normalisation otherwise those of the tuning scenarios: the excitation check of
  /// Diagnostics. A noise-free rollout seeds an unstable mode only with round-off, from which it
  /// can take longer than the rollout to grow into view; the excitation seeds every mode.
  std::vector<ScenarioScore> score_excited(const controllers::Params& params, double excitation,
                                           std::uint64_t run, std::uint64_t batch,
                                           double* aggregate);
  /// The same for the reference controller with its default gains (costs under this objective,
  /// normalised by its own values from the normalisation draws, so 1 per excited term when the
  /// draws are the same). Throws std::logic_error when the objective does not normalise.
  std::vector<ScenarioScore> score_reference(const std::vector<Scenario>& scenarios,
                                             std::uint64_t run, std::uint64_t batch,
                                             double* aggregate);

  /// Fits the RBF output weights of `params` by least squares, pooling the samples of one
  /// rollout on every tuning scenario (in order, each with its own draws; a rollout that
  /// stopped early contributes what it recorded): inputs are the network inputs, targets the
  /// torque residual of the nominal model. Returns params with the fitted weights as initial
  /// weights; summaries per channel (RbfFitSummary::samples = the pooled count).
  controllers::Params fit_rbf(const controllers::Params& params,
                              std::vector<RbfFitSummary>* summaries);

  /// The outcome of fit_rbf_if_not_worse().
  struct RbfFitDecision {
    controllers::Params params;  ///< the fitted params if kept, else the given ones
    bool kept = false;
    double cost_without = 0.0;  ///< aggregate tuning cost of the given params
    double cost_with = 0.0;     ///< aggregate tuning cost with the fitted weights
    double cost() const { return kept ? cost_with : cost_without; }  ///< that of `params`
  };
  /// fit_rbf(), kept only when it does not raise the cost: the given and the fitted params are
  /// scored on the tuning scenarios with the draws (run, batch), and the fitted ones are kept
  /// when their cost is finite and not higher. The fit minimises the nominal model's torque
  /// residual, not the objective: fitted weights can make a tuned controller saturate.
  RbfFitDecision fit_rbf_if_not_worse(const controllers::Params& params, std::uint64_t run,
                                      std::uint64_t batch, std::vector<RbfFitSummary>* summaries);

  const EvaluationStats& stats() const { return stats_; }
  /// The work of the last evaluate() call alone. Sums of a run built from these batch by batch
  /// are the same whether or not the run was interrupted and resumed (stats() accumulates over
  /// the Evaluator's life, so differences of it are not).
  const EvaluationStats& last_batch_stats() const { return batch_stats_; }
  /// Reference controller values r_i,s (per scenario: one per term; the tuning scenarios, then
  /// the validation ones; from the normalisation's own draws), empty when not normalising.
  const std::vector<std::vector<double>>& reference_values() const { return reference_values_; }

 private:
  struct Impl;
  // score_with() of one parameter set: its scenario scores, its aggregate (optional) and its
  // actuator figures (optional).
  std::vector<ScenarioScore> score_one(const controllers::Controller& controller,
                                       const controllers::Params& params,
                                       const std::vector<Scenario>& scenarios, std::uint64_t run,
                                       std::uint64_t batch, double* aggregate,
                                       std::vector<std::vector<ChannelDiagnostics>>* channels,
                                       int extra_delay = 0, double excitation = 0.0);
  // Every (parameter set, scenario) pair of params x scenarios in parallel; channels (optional)
  // per parameter set and scenario.
  std::vector<std::vector<ScenarioScore>> score_with(
      const controllers::Controller& controller, std::span<const controllers::Params> params,
      const std::vector<Scenario>& scenarios, std::uint64_t run, std::uint64_t batch,
      std::vector<double>* aggregates,
      std::vector<std::vector<std::vector<ChannelDiagnostics>>>* channels, int extra_delay = 0,
      double excitation = 0.0);
  const TuningProblem* problem_;
  std::unique_ptr<controllers::Controller> controller_;
  Bounds bounds_;
  std::vector<std::string> tuned_names_;
  std::vector<int> tuned_index_;
  controllers::Params base_;
  int threads_requested_ = 0, threads_used_ = 1;
  std::vector<std::vector<double>> reference_values_;
  EvaluationStats stats_{}, batch_stats_{};
  std::shared_ptr<PairExecutor> executor_;
  std::unique_ptr<Impl> impl_;
};

/// Scenario with its random streams set for (seed, run, batch, place, draw): the place is
/// s.stream_index, or `index` (the scenario's place in its list) when that is -1; the draw is
/// s.draw (Scenario::stream_index, draw).
Scenario scenario_with_draws(const Scenario& s, std::uint64_t seed, std::uint64_t run,
                             std::uint64_t batch, std::size_t index);

}  // namespace tuner
