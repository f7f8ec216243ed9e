// Rollouts on MPI ranks (target tuner::mpi, built with -DTUNER_WITH_MPI=ON; docs/mpi.md).
//
// Roles. Rank 0 runs the optimizer, drives the Evaluator and alone writes files; it also runs
// pairs with its own threads, because on a cluster node the optimizer, the message handling
// and the file writes take a negligible share of a core, and leaving rank 0's cores idle would
// cost 1/P of the machine (half of it at 2 ranks). Ranks 1.. build the same Evaluator from the
// same job (every rank parses the job itself; handshake() checks that the job hashes agree)
// and only run pairs, in serve(), until rank 0 shuts them down.
//
// Protocol (MPI_COMM_WORLD, point to point, per batch): rank 0 sends every worker the batch
// (run, batch, the d x n candidate matrix: 40 + 8 d n bytes); then work orders (a pair range
// [k0, k1), 24 bytes), `kPrefetch` per worker up front and one more for each result it
// returns, so a worker always has its next order queued while rank 0 answers. Ranges come
// from one counter shared with rank 0's own threads (dynamic load balancing: a rank whose
// rollouts stopped early asks again sooner). Near the end of a batch (fewer pairs left than
// all ranks' threads together run at once) a worker gets an order only when it holds none, so
// no queued order keeps one rank busy while the others have run out. A result message carries
// its range and the rollout results (252 bytes per pair plus its stop message), stored by pair
// index: arrival order never changes a number. A worker's range is PreparedBatch::unit x its
// thread count pairs; kPrefetch = 2.
//
// Rank 0's own pairs run on the thread that calls execute() (with the Evaluator's other
// threads, if any); that thread answers the workers from inside its rollouts (run_pairs' poll:
// between pairs and every few samples, looking at MPI at most every 200 us). No thread is
// started for the messages, so nothing wakes up beside the rollouts.
//
// Waiting. Every wait polls (MPI_Iprobe / MPI_Test) with a sleep backing off from 50 us to
// 200 us, instead of Open MPI's blocking waits that spin a core: a rank's idle thread must not
// take a core from the rollouts of other ranks on the node.
//
// A rank that dies. Open MPI's mpirun then terminates every rank (SIGTERM); the job exits
// non-zero. The last checkpoint (written by rank 0 after every batch) stays valid, and
// `tuner run JOB --resume RUN_DIR` continues from it, bit-identical to an uninterrupted run.
//
// Thread safety: MPI is initialised with MPI_THREAD_FUNNELED; every MPI call is made by the
// thread that created the Session. One Session per process.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "tuner/pair_executor.hpp"

namespace tuner::mpi {

/// True when an MPI launcher started this process: OMPI_COMM_WORLD_SIZE (Open MPI's mpirun)
/// or PMIX_RANK (PMIx launchers) is set. Reads the environment only; needs no MPI.
bool launched_by_mpi_launcher();

/// MPI_Init_thread (MPI_THREAD_FUNNELED) in the constructor, MPI_Finalize in the destructor.
/// Throws std::runtime_error if MPI cannot provide that thread level.
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  /// Ends the whole job now (MPI_Abort with `code`): for failures that would leave other ranks
  /// waiting for this one.
  [[noreturn]] void abort(int code) const;

 private:
  int rank_ = 0, size_ = 1;
};

/// What each rank reports at start-up.
struct RankInfo {
  bool ready = false;    ///< the rank parsed the job and built its Evaluator
  std::string job_hash;  ///< jobs::job_hash of the job it parsed (empty when not ready)
  std::string error;     ///< why it is not ready
  int threads_used = 0;  ///< its Evaluator's threads
};

/// Collective over every rank, once, after each rank built its Evaluator (or failed to): all
/// ranks learn every rank's RankInfo (index = rank). Ranks whose build failed take part too, so
/// no rank is left waiting.
std::vector<RankInfo> handshake(const Session& session, const RankInfo& mine);

/// Rank 0's executor: pairs go to ranks 1..size-1 and to rank 0's own threads (see above).
/// `ranks` is handshake()'s answer.
class RootExecutor final : public PairExecutor {
 public:
  RootExecutor(const Session& session, const std::vector<RankInfo>& ranks);
  ~RootExecutor() override;  ///< shutdown()
  void execute(Evaluator& evaluator, const Eigen::MatrixXd& X, PreparedBatch& batch,
               std::span<RolloutResult> results) override;
  int processes() const override;
  /// Share of the ranks' time in execute() that no rank spent running pairs, over every batch
  /// so far: 1 - sum_r busy_r / (ranks x sum of batch wall times), where busy_r is the time
  /// rank r spent inside Evaluator::run_pairs (a worker reports it with each result). 0 before
  /// the first batch. The end-of-batch tail and the message latency are what it measures.
  double idle_fraction() const;
  /// Tells every worker to return from serve(). Idempotent; no execute() afterwards.
  void shutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Ranks >= 1: runs the pairs rank 0 sends with `evaluator` (built from the same job as rank
/// 0's) until rank 0 shuts down. An exception while running a pair ends the whole job
/// (Session::abort) after printing it, since rank 0 would otherwise wait for its result.
void serve(const Session& session, Evaluator& evaluator);

}  // namespace tuner::mpi
