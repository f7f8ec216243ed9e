// Pluggable pair executors (tuner/pair_executor.hpp): an executor that runs the pairs on a
// second Evaluator built from the same problem (what an MPI worker does), in reverse order and
// in ranges of mixed sizes, gives bit-identical costs; each pair's result equals an independent
// tuner::rollout() call with the batch's draws; run_pairs' poll runs on the calling thread
// only and changes no result.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <limits>
#include <mutex>
#include <thread>

#include "short_problem.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/objective.hpp"
#include "tuner/pair_executor.hpp"

namespace tuner {
namespace {

Eigen::MatrixXd candidates(const Evaluator& ev, int n) {
  Eigen::MatrixXd X(ev.bounds().dimension(), n);
  for (int i = 0; i < n; ++i) {
    const double f = (i + 0.5) / n;
    X.col(i) = ev.bounds().lower + f * (ev.bounds().upper - ev.bounds().lower);
  }
  return X;
}

// Runs the pairs on another Evaluator ("remote"), rebuilding the batch from X as a worker
// would, handing out ranges from the end of the batch backwards with sizes 1, 2, 3, 1, 2, ...
class ReverseRemoteExecutor final : public PairExecutor {
 public:
  explicit ReverseRemoteExecutor(Evaluator* remote) : remote_(remote) {}
  void execute(Evaluator& /*local*/, const Eigen::MatrixXd& X, PreparedBatch& batch,
               std::span<RolloutResult> results) override {
    // The thresholds travel with the batch, as over MPI.
    const Eigen::VectorXd thresholds = Eigen::Map<const Eigen::VectorXd>(
        batch.thresholds.data(), static_cast<Eigen::Index>(batch.thresholds.size()));
    PreparedBatch copy =
        remote_->prepare_batch(X, batch.run, batch.batch, batch.prunes() ? &thresholds : nullptr);
    // Ranges are whole units (whole candidates in a pruning batch), so the last may be short:
    // ranges end at the batch end or at a multiple of the unit.
    const int unit = batch.prunes() ? batch.scenarios : 1;
    std::mutex m;
    int end = copy.pairs(), step = 0;
    remote_->run_pairs(
        copy,
        [&](int* k0, int* k1) {
          std::lock_guard<std::mutex> lock(m);
          if (end <= 0) return false;
          const int size = (1 + step++ % 3) * unit;
          *k1 = end;
          *k0 = std::max(0, end - size);
          end = *k0;
          return true;
        },
        results);
    batch.costs = copy.costs;
    ++batches;
  }
  int processes() const override { return 2; }
  int batches = 0;

 private:
  Evaluator* remote_;
};

TEST(PairExecutor, RemoteReverseOrderGivesIdenticalCosts) {
  const TuningProblem problem = short_problem();
  Evaluator local(problem, 2);
  Evaluator remote(problem, 2);
  const Eigen::MatrixXd X = candidates(local, 5);
  Eigen::VectorXd expected, got;
  local.evaluate(X, 3, 4, &expected);
  EXPECT_EQ(local.processes(), 1);

  Evaluator driven(problem, 1);
  auto exec = std::make_shared<ReverseRemoteExecutor>(&remote);
  driven.set_pair_executor(exec);
  EXPECT_EQ(driven.processes(), 2);
  driven.evaluate(X, 3, 4, &got);
  EXPECT_EQ(exec->batches, 1);
  ASSERT_EQ(got.size(), expected.size());
  for (Eigen::Index i = 0; i < got.size(); ++i) EXPECT_EQ(got(i), expected(i)) << "candidate " << i;
  EXPECT_EQ(driven.stats().rollouts, local.stats().rollouts);
  EXPECT_EQ(driven.stats().simulated_seconds, local.stats().simulated_seconds);

  driven.set_pair_executor(nullptr);  // back to the local executor
  EXPECT_EQ(driven.processes(), 1);
  driven.evaluate(X, 3, 4, &got);
  for (Eigen::Index i = 0; i < got.size(); ++i) EXPECT_EQ(got(i), expected(i));
}

// Pruning through an executor (what MPI ranks do): the thresholds travel with the batch, the
// process that runs a candidate prunes it as one process would, and the costs, the results of
// every pair and the work counters are bit-identical to the local run, which prunes.
TEST(PairExecutor, PruningOnAnotherEvaluatorGivesIdenticalCostsAndCounters) {
  const TuningProblem problem = short_problem();
  Evaluator local(problem, 2);
  const Eigen::MatrixXd X = candidates(local, 7);
  Eigen::VectorXd exact;
  local.evaluate(X, 3, 4, &exact);
  // Thresholds that prune some candidates and not others: below the median cost, one +inf.
  std::vector<double> sorted(exact.data(), exact.data() + exact.size());
  std::sort(sorted.begin(), sorted.end());
  Eigen::VectorXd thresholds = Eigen::VectorXd::Constant(X.cols(), sorted[3]);
  thresholds(1) = std::numeric_limits<double>::infinity();
  Eigen::VectorXd expected, got;
  local.evaluate(X, 3, 4, &expected, &thresholds);
  const EvaluationStats want = local.last_batch_stats();
  ASSERT_GT(want.rollouts_abandoned, 0) << "the thresholds must prune something";
  for (Eigen::Index i = 0; i < X.cols(); ++i) {
    if (exact(i) < thresholds(i))
      EXPECT_EQ(expected(i), exact(i)) << "candidate " << i << " below its threshold";
    else
      EXPECT_GE(expected(i), thresholds(i)) << "candidate " << i;
  }
  for (const int threads : {1, 2}) {
    Evaluator remote(problem, threads);
    Evaluator driven(problem, 1);
    auto exec = std::make_shared<ReverseRemoteExecutor>(&remote);
    driven.set_pair_executor(exec);
    driven.evaluate(X, 3, 4, &got, &thresholds);
    EXPECT_EQ(exec->batches, 1);
    for (Eigen::Index i = 0; i < got.size(); ++i)
      EXPECT_EQ(got(i), expected(i)) << "candidate " << i << ", " << threads << " threads";
    const EvaluationStats& have = driven.last_batch_stats();
    EXPECT_EQ(have.rollouts, want.rollouts);
    EXPECT_EQ(have.rollouts_abandoned, want.rollouts_abandoned);
    EXPECT_EQ(have.rollouts_stopped_early, want.rollouts_stopped_early);
    EXPECT_EQ(have.simulated_seconds, want.simulated_seconds);
    EXPECT_EQ(have.simulated_seconds_saved, want.simulated_seconds_saved);
  }
}

TEST(PairExecutor, EachPairIsTheIndependentRolloutWithTheBatchDraws) {
  const TuningProblem problem = short_problem();
  Evaluator ev(problem, 2);
  const Eigen::MatrixXd X = candidates(ev, 3);
  PreparedBatch batch = ev.prepare_batch(X, 5, 9);
  ASSERT_EQ(batch.pairs(), 6);
  EXPECT_EQ(batch.unit, 2);  // run_pairs runs two rollouts side by side
  std::vector<RolloutResult> results(static_cast<size_t>(batch.pairs()));
  LocalPairExecutor().execute(ev, X, batch, results);
  const plant::Model nominal(problem.plant);
  for (int k = 0; k < batch.pairs(); ++k) {
    const int i = k / batch.scenarios, s = k % batch.scenarios;
    const Scenario d = scenario_with_draws(problem.scenarios[static_cast<size_t>(s)],
                                           problem.job_seed, 5, 9, static_cast<size_t>(s));
    const RolloutResult r = rollout(nominal, ev.controller(), ev.params_for(X.col(i)), d,
                                    problem.reference, problem.simulation, nullptr);
    const RolloutResult& g = results[static_cast<size_t>(k)];
    EXPECT_EQ(g.reason, r.reason) << "pair " << k;
    EXPECT_EQ(g.stop_time, r.stop_time);
    EXPECT_EQ(g.samples, r.samples);
    EXPECT_EQ(g.metrics.joint_rmse, r.metrics.joint_rmse);
    EXPECT_EQ(g.metrics.lateral_rmse, r.metrics.lateral_rmse);
    EXPECT_EQ(g.metrics.effort, r.metrics.effort);
  }
}

// What tuner::mpi's rank 0 does: its thread runs pairs and answers messages in run_pairs' poll.
TEST(PairExecutor, PollRunsOnTheCallingThreadAndChangesNoResult) {
  const TuningProblem problem = short_problem();
  for (const int threads : {1, 2}) {
    Evaluator ev(problem, threads);
    const Eigen::MatrixXd X = candidates(ev, 3);
    PreparedBatch batch = ev.prepare_batch(X, 5, 9);
    const size_t pairs = static_cast<size_t>(batch.pairs());
    std::vector<RolloutResult> plain(pairs), polled(pairs);
    LocalPairExecutor().execute(ev, X, batch, plain);
    std::atomic<int> next{0};
    const std::thread::id caller = std::this_thread::get_id();
    int polls = 0;
    std::atomic<bool> elsewhere{false};
    ev.run_pairs(
        batch,
        [&](int* k0, int* k1) {
          const int k = next.fetch_add(1);
          if (k >= batch.pairs()) return false;
          *k0 = k;
          *k1 = k + 1;
          return true;
        },
        polled,
        [&] {
          if (std::this_thread::get_id() == caller)
            ++polls;
          else
            elsewhere = true;
        });
    EXPECT_FALSE(elsewhere) << threads << " threads";
    // The caller ran pairs (the arena keeps its slot), and was polled inside its rollouts too,
    // not only after each pair.
    EXPECT_GT(polls, 1) << threads << " threads";
    if (threads == 1) {
      EXPECT_GT(polls, 2 * batch.pairs());
    }
    for (size_t k = 0; k < pairs; ++k) {
      EXPECT_EQ(polled[k].reason, plain[k].reason) << "pair " << k;
      EXPECT_EQ(polled[k].samples, plain[k].samples);
      EXPECT_EQ(polled[k].stop_time, plain[k].stop_time);
      EXPECT_EQ(polled[k].message, plain[k].message);
      EXPECT_EQ(std::memcmp(&polled[k].metrics, &plain[k].metrics, sizeof(Metrics)), 0)
          << "pair " << k;
    }
  }
}

TEST(PairExecutor, FittingEveryEvaluationHandsOutWholeCandidates) {
  TuningProblem problem = short_problem();
  problem.controller_settings.rbf.enabled = true;
  problem.rbf_fit = RbfFitMode::kEveryEvaluation;
  Evaluator ev(problem, 1);
  const PreparedBatch batch = ev.prepare_batch(candidates(ev, 2), 0, 0);
  EXPECT_EQ(batch.unit, batch.scenarios);
  EXPECT_NE(batch.fitted, nullptr);
}

TEST(PairExecutor, SizesAreChecked) {
  const TuningProblem problem = short_problem();
  Evaluator ev(problem, 1);
  try {
    (void)ev.prepare_batch(Eigen::MatrixXd::Zero(2, 3), 0, 0);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected candidates with 3 rows, got 2"),
              std::string::npos)
        << e.what();
  }
  PreparedBatch batch = ev.prepare_batch(candidates(ev, 2), 0, 0);
  std::vector<RolloutResult> too_few(3);
  EXPECT_THROW(ev.run_pairs(
                   batch, [](int*, int*) { return false; }, too_few),
               std::invalid_argument);
}

}  // namespace
}  // namespace tuner
