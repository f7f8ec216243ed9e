// pagmo2 algorithms behind the ask/tell interface: CMA-ES, xNES, SADE and generational PSO
// (pagmo::cmaes, pagmo::xnes, pagmo::sade, pagmo::pso_gen; Debian's libpagmo-dev).
//
// pagmo algorithms run `evolve(pop)` and call the problem's fitness themselves. The adapter
// bridges that to ask/tell by deterministic replay, on the caller's thread, without helper
// threads:
//   - State between batches: the algorithm and the population as they were at the start of the
//     current generation, plus a cache (bitwise-equal x -> cost) of the candidates evaluated
//     during this generation.
//   - Recording: a copy of the algorithm (its random engine included) evolves a copy of the
//     population by one generation on a problem that answers a cached x from the cache and
//     records any other x, answering with a placeholder. The recorded x's, in call order and
//     without duplicates, are the next batch.
//   - tell(): the costs go into the cache and another copy evolves the generation again. If every
//     fitness call was answered from the cache, that copy is the new state (the generation is
//     complete: the cache is cleared and Summary::iterations counts it); otherwise the calls it
//     could not answer are the next batch. The algorithm that is kept has only ever seen true
//     costs, so the run is pagmo's own, exactly.
// CMA-ES, xNES, SADE and generational PSO draw every candidate of a generation before they
// compare any of them, so one generation is one batch of `population` candidates.
//
// Generations. CMA-ES, xNES and SADE keep their adapted state across evolve calls
// (`memory = true`), so the kept state is the algorithm object itself and each generation is
// one evolve(gen = 1) call: the run equals pagmo's loop `pop = algo.evolve(pop)`, and one
// evolve(gen = G) call too, except for CMA-ES and xNES when population x dimension is odd (the
// spare draw of their std::normal_distribution does not outlive an evolve call). pagmo's
// generational PSO does not: at the end of every evolve call its population holds the
// particles' best positions and the next call restarts the particles there, dropping their
// current positions. A PAGMO_PSO generation therefore replays the whole run as one
// evolve(gen = G + 1) call from the initial population, answered from the log of every earlier
// fitness call, so the run equals one pagmo `pso_gen(G).evolve(pop)` call. The replay costs
// pagmo time only (quadratic in the number of generations) and the state keeps one 64-bit key
// and the cost of every evaluation.
//
// Spaces and units. pagmo works in the unit box [0, 1]^d; candidates handed out by ask() are in
// the REAL parameter space (from_unit, so log-scaled dimensions are searched in log x). sigma0
// (CMA-ES, xNES) is in unit-box units; max_vel (PSO) is a fraction of each range. CMA-ES and
// xNES clamp their samples to the box (`force_bounds`), SADE resamples a coordinate that left
// it, PSO clamps, so every evaluated candidate lies in the box.
//
// Initial population: candidate 0 is the initial point (the controller's defaults in a job,
// clamped into the box); the others are uniform in the unit box from the streams (seed,
// run_index, algorithm, i). It is evaluated as the first batch and then handed to pagmo.
//
// Costs. NaN counts as +inf (Summary, best, history) like every optimizer; pagmo receives
// +-DBL_MAX in place of +-inf or NaN, so it only ever compares finite values.
//
// Budget. max_evaluations. A generation whose batch does not fit the remaining budget is not
// started: the run ends with kMaxEvaluations and a message naming what the generation needed, so
// the evaluations never exceed the budget (with population 20 and a budget of 450, 440 are used).
// The population must fit the budget (the initial batch).
//
// Determinism. pagmo's random engine (std::mt19937) is seeded from (seed, run_index, algorithm);
// the same options give bit-identical asked candidates. pagmo's distributions are libstdc++'s, so
// bit-identity holds for one build of pagmo and libstdc++.
//
// Checkpoints. save_state() holds the whole state: the algorithm at the generation start
// (Boost.Serialization binary archive of the concrete pagmo object, base64), the population's x
// and f, the generation's cache, the pending batch and the progress; PAGMO_PSO stores the
// initial population and the fitness-call log instead of the algorithm. A fresh adapter with the
// same bounds and options that restores it continues bit-identically.
//
// Pruning: none. These algorithms rank or compare the true costs of every candidate, so
// prune_thresholds() returns false.
//
// Thread safety. Drive one adapter from one thread (ask, tell, done, summary, save_state);
// different adapters are independent. pagmo runs on the calling thread; candidates of one batch
// may be evaluated concurrently by the caller.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "tuner/optimizer.hpp"

namespace tuner {

enum class PagmoAlgorithm {
  kCmaes,   ///< pagmo::cmaes: CMA-ES (Hansen), memory, force_bounds
  kXnes,    ///< pagmo::xnes: exponential natural evolution strategy, memory, force_bounds
  kSade,    ///< pagmo::sade: self-adaptive DE, variant 2 (rand/1/exp), jDE adaptation, memory
  kPsoGen,  ///< pagmo::pso_gen: generational PSO (the whole swarm is evaluated per generation)
};

/// Job type names: "cmaes", "xnes", "sade", "pagmo_pso".
std::string to_string(PagmoAlgorithm a);

struct PagmoOptions {
  PagmoAlgorithm algorithm = PagmoAlgorithm::kCmaes;
  /// Individuals per generation (one batch). At least 5 (CMA-ES), 4 (xNES), 7 (SADE), 2 (PSO).
  /// A job's default is default_population(algorithm).
  int population = 20;
  /// Generations after the initial population; 0 = as many as the budget allows.
  int max_iterations = 0;
  std::int64_t max_evaluations = 20000;                           ///< budget, >= population
  double target_cost = -std::numeric_limits<double>::infinity();  ///< -inf disables
  /// CMA-ES / xNES: initial step size, unit-box units (fraction of each range), in (0, 1].
  double sigma0 = 0.2;
  /// PSO (pagmo::pso_gen): inertia weight or constriction factor in [0, 1], acceleration
  /// coefficients in [0, 4], velocity limit as a fraction of each range in (0, 1].
  double omega = 0.7298;
  double eta1 = 2.05;
  double eta2 = 2.05;
  double max_vel = 0.5;
  /// PSO velocity rule 1..6 (pagmo: 5 = constriction, the default; 6 = fully informed).
  int variant = 5;
  /// PSO topology: 1 gbest, 2 lbest ring (default), 3 von Neumann, 4 adaptive random.
  int neighb_type = 2;
  /// PSO topology parameter: lbest ring neighbours (>= 2, radius neighb_param / 2 <
  /// population), adaptive random informants (>= 1).
  int neighb_param = 4;
  /// Real space; evaluated first, as candidate 0 (empty: none). Clamped into the box.
  Eigen::VectorXd initial_point;
  std::uint64_t seed = 0;
  std::uint64_t run_index = 0;

  /// The smallest population pagmo's algorithm accepts (ours for PSO).
  static int min_population(PagmoAlgorithm a);
  /// A job's default population: 20, PSO 30.
  static int default_population(PagmoAlgorithm a);
  bool IsValid(std::string* why) const;
};

class PagmoOptimizer final : public Optimizer {
 public:
  /// Throws std::invalid_argument naming the field for invalid bounds or options (also what
  /// pagmo itself would reject, found by a trial generation at construction).
  PagmoOptimizer(Bounds bounds, PagmoOptions options);
  ~PagmoOptimizer() override;

  /// "PAGMO_CMAES", "PAGMO_XNES", "PAGMO_SADE", "PAGMO_PSO".
  std::string name() const override;
  void ask(Eigen::MatrixXd* candidates) override;
  void tell(const Eigen::VectorXd& costs) override;
  Summary summary() const override;
  nlohmann::json save_state() const override;
  void restore_state(const nlohmann::json& state) override;

  const PagmoOptions& options() const { return options_; }
  /// Seed of pagmo's random engine, derived from (seed, run_index, algorithm).
  unsigned algorithm_seed() const;
  /// The population after the last completed generation (the initial one after the first
  /// batch): unit-box positions, d x population, and pagmo's fitness values (failed costs as
  /// DBL_MAX). Empty before the first batch is told.
  Eigen::MatrixXd population_x() const;
  Eigen::VectorXd population_f() const;

 private:
  struct Impl;
  PagmoOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tuner
