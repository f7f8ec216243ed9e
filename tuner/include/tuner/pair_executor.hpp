// Who runs the (candidate, scenario) pairs of a batch: the Evaluator prepares the batch and
// aggregates the costs; a PairExecutor only decides where each pair's rollout runs. The default
// is LocalPairExecutor (this process's TBB threads); tuner/mpi_executor.hpp adds one that
// spreads the pairs over MPI ranks.
//
// Contract of execute(): on return, results[k] holds Evaluator::run_pairs' result of pair k for
// every k < batch.pairs(), and in a pruning batch (batch.prunes()) batch.costs[i] holds
// candidate i's cost from the run_pairs call that ran it. Ranges handed to run_pairs are
// multiples of batch.unit starting at multiples of it (in a pruning batch: whole candidates;
// run_pairs throws std::logic_error otherwise), and an executor that prepares the batch again
// elsewhere passes it the same thresholds. Every range is independent and keyed by its indices,
// so which thread or process ran it, and in which order results arrived, never changes a
// number.
//
// Thread safety: execute() is called by the thread that drives the Evaluator, one batch at a
// time.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>

#include "tuner/evaluator.hpp"

namespace tuner {

class PairExecutor {
 public:
  virtual ~PairExecutor() = default;
  /// Runs every pair of `batch` (prepared by evaluator.prepare_batch(X, ...)) into `results`
  /// (size batch.pairs()). X (d x n) is what prepare_batch was given, for executors that send
  /// the batch elsewhere to be prepared again.
  virtual void execute(Evaluator& evaluator, const Eigen::MatrixXd& X, PreparedBatch& batch,
                       std::span<RolloutResult> results) = 0;
  /// Processes that run pairs (1 for the local executor).
  virtual int processes() const { return 1; }
};

/// Every pair in this process: the Evaluator's threads pull pairs one unit at a time from a
/// shared counter (dynamic load balancing: rollouts that stop early free their thread).
class LocalPairExecutor final : public PairExecutor {
 public:
  void execute(Evaluator& evaluator, const Eigen::MatrixXd& X, PreparedBatch& batch,
               std::span<RolloutResult> results) override;
};

}  // namespace tuner
