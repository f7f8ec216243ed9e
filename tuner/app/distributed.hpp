// `tuner run` under an MPI launcher (docs/mpi.md). Started by `mpirun -np N tuner run JOB`
// in a build with TUNER_WITH_MPI, every rank parses the job and builds its Evaluator; rank 0
// runs the campaign and writes the files, ranks 1.. only run rollouts. Without an MPI launcher
// in the environment MPI is never initialised and `tuner run` is the single process it always
// was, whether or not the build has MPI.
#pragma once

#include <exception>
#include <memory>
#include <string>

#include "tuner/evaluator.hpp"

namespace tuner_cli {

class Distributed {
 public:
  /// MPI started when this build has it and an MPI launcher started the process; nullptr
  /// otherwise (single process). Throws std::runtime_error when an MPI launcher started more
  /// than one process of a build without MPI (each would run the whole job).
  static std::unique_ptr<Distributed> start_if_launched();
  ~Distributed();

  bool is_root() const;
  int ranks() const;
  /// Collective, once, after this rank's set-up: `failure` is its set-up error (or null),
  /// `job_hash` the hash of the job it parsed. Rank 0 rethrows its own failure, or throws
  /// std::runtime_error naming the first rank that failed or read a different job; the other
  /// ranks return false when any rank failed (rank 0 reports it), true otherwise.
  bool handshake(std::exception_ptr failure, const std::string& job_hash, int threads_used);
  /// Rank 0: the evaluator's pairs go to every rank from now on.
  void attach(tuner::Evaluator& evaluator);
  /// Ranks 1..: run rank 0's pairs until it is done.
  void serve(tuner::Evaluator& evaluator);
  /// Rank 0, after attach(): tuner::mpi::RootExecutor::idle_fraction() (0 without MPI).
  double idle_fraction() const;
  /// Rank 0: text written to stderr if the launcher terminates this process (SIGTERM, e.g.
  /// after another rank died), before exiting with status 143.
  void set_termination_message(const std::string& text);

 private:
  Distributed();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tuner_cli
