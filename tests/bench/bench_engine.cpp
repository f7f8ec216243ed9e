// bench_engine: the engine's overheads (issue 4, performance section).
//
// 1. Optimizer overhead per evaluation on a trivial objective: our PSO driven through ask/tell
//    against pagmo2's PSO driven through its type-erased pagmo::problem, same objective
//    (shifted sphere, d = 5, box [-5, 5]^5), same swarm (100), same budget (20 000
//    evaluations = the initial swarm + 199 updates), single thread, in the same binary. The
//    cost is computed inline on both sides, so the time is the optimizer's book-keeping plus
//    the interface it drives the objective through. Counter `ns_per_eval` = wall time of one
//    whole run / evaluations; `best` = final best cost (a sanity check that both really ran).
//    pagmo::pso_gen (generational: all velocities, then all evaluations) with variant 5
//    (v' = w (v + c1 r1 (pb - x) + c2 r2 (gb - x)), r1/r2 per dimension), gbest topology,
//    vmax 0.2 and clamp-to-bound-with-zero-velocity is the same algorithm as our default
//    PSO (form kSeedEq9, boundary kClampZeroVelocity), except that pagmo's w is constant:
//    it is set to 0.65, the mean of our 0.9 -> 0.4 schedule. pagmo::pso (asynchronous: each
//    particle is evaluated right after its move) is run with the same settings for reference.
//
// 2. Parallel efficiency of tuner::Evaluator on the real rollout objective: one fixed batch
//    (the 100 candidates of the PSO initial swarm, 5 tuned RBF-FOSMC gains, 4 scenarios:
//    nominal, 5 m/s wind, 300 g payload, sensor noise; 0.5 s at 1 kHz, RK4) evaluated at
//    threads = 1 and threads = 2. BM_EvaluatorBatch/threads:N times each alone;
//    BM_EvaluatorEfficiency alternates the two on every iteration (so a change of machine
//    load hits both alike) and reports the medians t1_s, t2_s and efficiency = t1 / (2 t2).
//
// Run (the repetitions give medians):
//   build/bin/bench_engine --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "tuner/evaluator.hpp"
#include "tuner/pso.hpp"

#ifdef TUNER_HAVE_PAGMO
#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/pso.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/types.hpp>
#endif

namespace {

// ---------------------------------------------------------------------------------------------
// 1. Trivial objective.

constexpr int kDim = 5;
constexpr int kPopulation = 100;
constexpr int kIterations = 200;  // batches including the initial swarm
constexpr std::int64_t kEvaluations = std::int64_t{kPopulation} * kIterations;
constexpr double kBoxHalfWidth = 5.0;
constexpr double kPagmoOmega = 0.65;  // mean of our 0.9 -> 0.4 inertia schedule
constexpr unsigned kSeed = 42;

/// Shifted sphere: sum_j (x_j - s_j)^2 with s_j = 1.234 - 0.4 j (minimiser off-centre).
inline double shifted_sphere(const double* x) {
  double f = 0.0;
  for (int j = 0; j < kDim; ++j) {
    const double e = x[j] - (1.234 - 0.4 * j);
    f += e * e;
  }
  return f;
}

void report(benchmark::State& st, std::int64_t evaluations_per_run, double best) {
  if (evaluations_per_run != kEvaluations)
    st.SkipWithError("evaluation count differs from the budget");
  // Seconds per evaluation (kInvert of a rate); shown with an SI prefix, e.g. 250n.
  st.counters["ns_per_eval"] = benchmark::Counter(
      static_cast<double>(evaluations_per_run),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  st.counters["best"] = best;
}

void BM_OurPso(benchmark::State& st) {
  const tuner::Bounds bounds{Eigen::VectorXd::Constant(kDim, -kBoxHalfWidth),
                             Eigen::VectorXd::Constant(kDim, kBoxHalfWidth),
                             {}};
  tuner::PsoOptions options;  // defaults: eq. 9 form, w 0.9 -> 0.4, c1 = c2 = 2, vmax 0.2
  options.population = kPopulation;
  options.max_iterations = kIterations;
  options.seed = kSeed;
  std::int64_t evaluations = 0;
  double best = 0.0;
  Eigen::MatrixXd X;
  Eigen::VectorXd costs;
  for (auto _ : st) {
    tuner::PsoOptimizer opt(bounds, options);
    evaluations = 0;
    while (!opt.done()) {
      opt.ask(&X);
      costs.resize(X.cols());
      for (Eigen::Index i = 0; i < X.cols(); ++i) costs[i] = shifted_sphere(X.col(i).data());
      evaluations += X.cols();
      opt.tell(costs);
    }
    best = opt.summary().best_cost;
    benchmark::DoNotOptimize(best);
  }
  report(st, evaluations, best);
}
BENCHMARK(BM_OurPso)->Unit(benchmark::kMillisecond);

#ifdef TUNER_HAVE_PAGMO
/// pagmo user-defined problem: the same shifted sphere.
struct PagmoSphere {
  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    return {shifted_sphere(x.data())};
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {pagmo::vector_double(kDim, -kBoxHalfWidth), pagmo::vector_double(kDim, kBoxHalfWidth)};
  }
};

template <class Algorithm>
void run_pagmo(benchmark::State& st) {
  const pagmo::problem prob{PagmoSphere{}};
  std::int64_t evaluations = 0;
  double best = 0.0;
  for (auto _ : st) {
    // The initial population costs kPopulation evaluations, evolve() the other 199 batches.
    pagmo::population pop{prob, static_cast<pagmo::population::size_type>(kPopulation), kSeed};
    // gen, omega, eta1, eta2, max_vel, variant 5, topology 1 = gbest, neighb_param, memory, seed
    pagmo::algorithm algo{
        Algorithm(kIterations - 1, kPagmoOmega, 2.0, 2.0, 0.2, 5u, 1u, 4u, false, kSeed)};
    pop = algo.evolve(pop);
    evaluations = static_cast<std::int64_t>(pop.get_problem().get_fevals());
    best = pop.champion_f()[0];
    benchmark::DoNotOptimize(best);
  }
  report(st, evaluations, best);
}

void BM_PagmoPsoGen(benchmark::State& st) {
  run_pagmo<pagmo::pso_gen>(st);
}
BENCHMARK(BM_PagmoPsoGen)->Unit(benchmark::kMillisecond);

void BM_PagmoPso(benchmark::State& st) {
  run_pagmo<pagmo::pso>(st);
}
BENCHMARK(BM_PagmoPso)->Unit(benchmark::kMillisecond);
#endif

// ---------------------------------------------------------------------------------------------
// 2. Real rollout objective.

constexpr int kBatchCandidates = 100;
constexpr double kRolloutDuration = 0.5;  // s at 1 kHz
constexpr int kEfficiencyPairs = 5;       // alternated (t1, t2) measurements per repetition

tuner::TuningProblem rollout_problem() {
  tuner::TuningProblem p;
  p.controller_type = "fosmc";
  p.controller_settings.rbf.enabled = true;
  p.tuned = {"alpha", "lambda_arm", "k_arm", "lambda_wheel", "k_wheel"};
  p.simulation.duration = kRolloutDuration;
  tuner::Scenario nominal;
  nominal.name = "nominal";
  tuner::Scenario wind;
  wind.name = "wind";
  wind.env.has_wind = true;
  wind.env.wind.mean_speed = 5.0;
  wind.env.wind.profile = plant::Wind::Profile::kConstant;
  tuner::Scenario payload;
  payload.name = "payload";
  payload.payload_mass = 0.3;
  tuner::Scenario noise;
  noise.name = "sensor_noise";
  noise.noise.position = 0.005;
  noise.noise.heading = 0.005;
  noise.noise.joint_angle = 1e-3;
  noise.noise.joint_rate = 1e-2;
  p.scenarios = {nominal, wind, payload, noise};
  p.job_seed = 1;
  return p;
}

/// The fixed batch: the initial swarm of a default PSO on the evaluator's bounds.
Eigen::MatrixXd fixed_batch(const tuner::Evaluator& ev) {
  tuner::PsoOptions o;
  o.population = kBatchCandidates;
  o.seed = 1;
  tuner::PsoOptimizer opt(ev.bounds(), o);
  Eigen::MatrixXd X;
  opt.ask(&X);
  return X;
}

struct RolloutFixture {
  tuner::TuningProblem problem = rollout_problem();
  tuner::Evaluator serial{problem, 1};
  tuner::Evaluator parallel{problem, 2};
  Eigen::MatrixXd X = fixed_batch(serial);

  static RolloutFixture& get() {
    static RolloutFixture f;  // built once: reference rollouts and plants are not timed
    return f;
  }
};

/// Process CPU time (all threads), s.
double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct BatchTime {
  double wall_s = 0.0;
  double cpu_s = 0.0;  ///< process CPU over all threads (incl. TBB workers spinning)
};

BatchTime timed_batch(tuner::Evaluator& ev, const Eigen::MatrixXd& X) {
  Eigen::VectorXd costs;
  const double c0 = process_cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  ev.evaluate(X, 0, 0, &costs);
  const auto t1 = std::chrono::steady_clock::now();
  const double c1 = process_cpu_seconds();
  benchmark::DoNotOptimize(costs.data());
  return {std::chrono::duration<double>(t1 - t0).count(), c1 - c0};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void BM_EvaluatorBatch(benchmark::State& st) {
  RolloutFixture& f = RolloutFixture::get();
  tuner::Evaluator& ev = st.range(0) == 1 ? f.serial : f.parallel;
  if (ev.threads_used() != st.range(0)) st.SkipWithError("TBB cannot run that many threads");
  const std::int64_t rollouts0 = ev.stats().rollouts;
  const std::int64_t stopped0 = ev.stats().rollouts_stopped_early;
  Eigen::VectorXd costs;
  for (auto _ : st) {
    ev.evaluate(f.X, 0, 0, &costs);
    benchmark::DoNotOptimize(costs.data());
  }
  const double runs = static_cast<double>(st.iterations());
  st.counters["rollouts"] = static_cast<double>(ev.stats().rollouts - rollouts0) / runs;
  st.counters["stopped_early"] =
      static_cast<double>(ev.stats().rollouts_stopped_early - stopped0) / runs;
}
BENCHMARK(BM_EvaluatorBatch)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

void BM_EvaluatorEfficiency(benchmark::State& st) {
  RolloutFixture& f = RolloutFixture::get();
  if (f.parallel.threads_used() != 2) st.SkipWithError("TBB cannot run 2 threads");
  std::vector<double> t1, t2, cpu1, cpu2;
  for (auto _ : st) {
    for (int k = 0; k < kEfficiencyPairs; ++k) {
      const BatchTime a = timed_batch(f.serial, f.X);
      const BatchTime b = timed_batch(f.parallel, f.X);
      t1.push_back(a.wall_s);
      cpu1.push_back(a.cpu_s);
      t2.push_back(b.wall_s);
      cpu2.push_back(b.cpu_s);
    }
  }
  const double m1 = median(t1), m2 = median(t2);
  st.counters["t1_s"] = m1;
  st.counters["t2_s"] = m2;
  st.counters["efficiency"] = m1 / (2.0 * m2);
  // CPU seconds spent at 2 threads per CPU second at 1 thread: 1 = no extra work from going
  // parallel. Unlike the wall-clock efficiency it is hardly affected by other load.
  st.counters["work_ratio"] = median(cpu2) / median(cpu1);
}
BENCHMARK(BM_EvaluatorEfficiency)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

// Control: the machine's own 2-thread ceiling on pure arithmetic (no memory traffic, no TBB,
// no allocation): 400 equal chunks of libm work handed out to 1 or 2 std::threads, alternated
// like above. Evaluator efficiency close to this ceiling means the loss is the machine's (other
// load, shared core resources), not the evaluator's.
constexpr int kCeilingChunks = 400;
constexpr int kCeilingChunkLength = 100000;

double ceiling_chunk(int c) {
  double acc = 0.0;
  for (int k = 0; k < kCeilingChunkLength; ++k) acc += std::sin(1e-3 * k + c);
  return acc;
}

double timed_ceiling(int threads) {
  std::vector<double> out(static_cast<size_t>(threads), 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  std::atomic<int> next{0};  // dynamic hand-out, like TBB's work stealing
  auto work = [&](int t) {
    double acc = 0.0;
    for (int c = next++; c < kCeilingChunks; c = next++) acc += ceiling_chunk(c);
    out[static_cast<size_t>(t)] = acc;
  };
  if (threads == 1) {
    work(0);
  } else {
    std::thread helper(work, 1);
    work(0);
    helper.join();
  }
  const auto t1 = std::chrono::steady_clock::now();
  benchmark::DoNotOptimize(out.data());
  return std::chrono::duration<double>(t1 - t0).count();
}

void BM_MachineCeiling(benchmark::State& st) {
  std::vector<double> t1, t2;
  for (auto _ : st) {
    for (int k = 0; k < kEfficiencyPairs; ++k) {
      t1.push_back(timed_ceiling(1));
      t2.push_back(timed_ceiling(2));
    }
  }
  const double m1 = median(t1), m2 = median(t2);
  st.counters["t1_s"] = m1;
  st.counters["t2_s"] = m2;
  st.counters["efficiency"] = m1 / (2.0 * m2);
}
BENCHMARK(BM_MachineCeiling)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
