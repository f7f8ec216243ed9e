#include "tuner/pagmo_optimizer.hpp"

#include <gtest/gtest.h>

#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/algorithms/xnes.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>

#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "short_problem.hpp"
#include "test_functions.hpp"
#include "tuner/campaign.hpp"

namespace tuner {
namespace {

using testing::bit_equal;
using testing::expect_identical;
using testing::Recorder;
using testing::run_batches;
using testing::serial;
using T = Summary::Termination;

constexpr PagmoAlgorithm kAll[] = {PagmoAlgorithm::kCmaes, PagmoAlgorithm::kXnes,
                                   PagmoAlgorithm::kSade, PagmoAlgorithm::kPsoGen};

PagmoOptions options_for(PagmoAlgorithm a, int population, std::int64_t budget,
                         std::uint64_t seed = 1) {
  PagmoOptions o;
  o.algorithm = a;
  o.population = population;
  o.max_evaluations = budget;
  o.seed = seed;
  return o;
}

// --- pagmo run directly, without the adapter ------------------------------------------------

// The test function on the unit box, as the adapter hands it out: f(from_unit(u)).
struct UnitBoxProblem {
  Bounds bounds;
  testing::ScalarCost cost;
  pagmo::vector_double fitness(const pagmo::vector_double& u) const {
    const Eigen::VectorXd x =
        from_unit(bounds, Eigen::Map<const Eigen::VectorXd>(u.data(), bounds.dimension()));
    return {cost(x)};
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    const auto d = static_cast<size_t>(bounds.dimension());
    return {pagmo::vector_double(d, 0.0), pagmo::vector_double(d, 1.0)};
  }
};

pagmo::population direct_population(const testing::TestProblem& p, const Eigen::MatrixXd& x,
                                    const Eigen::VectorXd& f) {
  // Any population seed: it only names the individuals, which these algorithms never read.
  pagmo::population pop{pagmo::problem{UnitBoxProblem{p.bounds, p.cost}}, 0u, 12345u};
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    const Eigen::VectorXd c = x.col(i);
    pop.push_back(pagmo::vector_double(c.data(), c.data() + c.size()), {f[i]});
  }
  return pop;
}

// pagmo's own algorithm with the adapter's documented settings (docs/optimizers.md).
template <typename Pop>
Pop evolve_direct(const PagmoOptions& o, unsigned seed, unsigned gen, Pop pop) {
  switch (o.algorithm) {
    case PagmoAlgorithm::kCmaes:
      return pagmo::cmaes(gen, -1, -1, -1, -1, o.sigma0, 0.0, 0.0, true, true, seed).evolve(pop);
    case PagmoAlgorithm::kXnes:
      return pagmo::xnes(gen, -1, -1, -1, o.sigma0, 0.0, 0.0, true, true, seed).evolve(pop);
    case PagmoAlgorithm::kSade:
      return pagmo::sade(gen, 2u, 1u, 0.0, 0.0, true, seed).evolve(pop);
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  return pagmo::pso_gen(gen, o.omega, o.eta1, o.eta2, o.max_vel, static_cast<unsigned>(o.variant),
                        static_cast<unsigned>(o.neighb_type), static_cast<unsigned>(o.neighb_param),
                        false, seed)
      .evolve(pop);
}

// pagmo's usual way of continuing a run: one algorithm object, evolve called once per
// generation (memory = true keeps its adapted state).
pagmo::population evolve_generation_by_generation(const PagmoOptions& o, unsigned seed,
                                                  unsigned generations, pagmo::population pop) {
  auto loop = [&](auto alg) {
    for (unsigned g = 0; g < generations; ++g) pop = alg.evolve(pop);
    return pop;
  };
  switch (o.algorithm) {
    case PagmoAlgorithm::kCmaes:
      return loop(pagmo::cmaes(1u, -1, -1, -1, -1, o.sigma0, 0.0, 0.0, true, true, seed));
    case PagmoAlgorithm::kXnes:
      return loop(pagmo::xnes(1u, -1, -1, -1, o.sigma0, 0.0, 0.0, true, true, seed));
    case PagmoAlgorithm::kSade:
      return loop(pagmo::sade(1u, 2u, 1u, 0.0, 0.0, true, seed));
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  ADD_FAILURE() << "PSO is not continued generation by generation";
  return pop;
}

bool same_population(const pagmo::population& pop, const Eigen::MatrixXd& x,
                     const Eigen::VectorXd& f) {
  if (pop.size() != static_cast<pagmo::population::size_type>(x.cols())) return false;
  Eigen::MatrixXd px(x.rows(), x.cols());
  Eigen::VectorXd pf(f.size());
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    for (Eigen::Index j = 0; j < x.rows(); ++j)
      px(j, i) = pop.get_x()[static_cast<size_t>(i)][static_cast<size_t>(j)];
    pf[i] = pop.get_f()[static_cast<size_t>(i)][0];
  }
  return bit_equal(px, x) && bit_equal(pf, f);
}

// --- options -----------------------------------------------------------------------------------

TEST(PagmoOptions, DefaultsAreValidForEveryType) {
  for (PagmoAlgorithm a : kAll) {
    PagmoOptions o;
    o.algorithm = a;
    std::string why;
    EXPECT_TRUE(o.IsValid(&why)) << to_string(a) << ": " << why;
    PagmoOptimizer opt(testing::box(3, 0, 1), o);
    EXPECT_EQ(opt.summary().max_batch_size, 20);
    EXPECT_FALSE(opt.done());
  }
}

TEST(PagmoOptions, BadOptionsNameTheField) {
  struct Case {
    const char* field;
    PagmoAlgorithm algorithm;
    void (*mutate)(PagmoOptions&);
  };
  const Case cases[] = {
      {"population", PagmoAlgorithm::kCmaes, [](PagmoOptions& o) { o.population = 4; }},
      {"population", PagmoAlgorithm::kXnes, [](PagmoOptions& o) { o.population = 3; }},
      {"population", PagmoAlgorithm::kSade, [](PagmoOptions& o) { o.population = 6; }},
      {"population", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.population = 1; }},
      {"population", PagmoAlgorithm::kCmaes, [](PagmoOptions& o) { o.max_evaluations = 19; }},
      {"max_iterations", PagmoAlgorithm::kSade, [](PagmoOptions& o) { o.max_iterations = -1; }},
      {"target_cost", PagmoAlgorithm::kSade, [](PagmoOptions& o) { o.target_cost = std::nan(""); }},
      {"sigma0", PagmoAlgorithm::kCmaes, [](PagmoOptions& o) { o.sigma0 = 0.0; }},
      {"sigma0", PagmoAlgorithm::kXnes, [](PagmoOptions& o) { o.sigma0 = 1.5; }},
      {"omega", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.omega = 1.2; }},
      {"eta1", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.eta1 = -0.1; }},
      {"eta2", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.eta2 = 4.5; }},
      {"max_vel", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.max_vel = 0.0; }},
      {"variant", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.variant = 7; }},
      {"neighb_type", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.neighb_type = 0; }},
      {"neighb_param", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.neighb_param = 1; }},
      {"neighb_param", PagmoAlgorithm::kPsoGen, [](PagmoOptions& o) { o.neighb_param = 40; }},
  };
  for (const Case& c : cases) {
    PagmoOptions o;
    o.algorithm = c.algorithm;
    c.mutate(o);
    std::string why;
    EXPECT_FALSE(o.IsValid(&why)) << c.field;
    EXPECT_EQ(why.rfind(std::string(c.field) + ":", 0), 0u) << why;
    EXPECT_NE(why.find("got"), std::string::npos) << why;
    EXPECT_THROW(PagmoOptimizer(testing::box(2, 0, 1), o), std::invalid_argument) << c.field;
  }
  PagmoOptions o;
  o.initial_point = Eigen::VectorXd::Zero(3);
  try {
    PagmoOptimizer opt(testing::box(2, 0, 1), o);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("initial_point: expected 2 values, got 3"),
              std::string::npos);
  }
}

// The job's optimizer types, through make_optimizer (as `tuner run` and `tuner validate` build
// them): names, options, and errors that name the type and the field.
TEST(PagmoOptions, JobTypesAndTheirErrors) {
  const Bounds b = testing::box(3, 0, 1);
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(3, 0.5);
  const std::pair<const char*, const char*> names[] = {{"cmaes", "PAGMO_CMAES"},
                                                       {"xnes", "PAGMO_XNES"},
                                                       {"sade", "PAGMO_SADE"},
                                                       {"pagmo_pso", "PAGMO_PSO"}};
  for (const auto& [type, name] : names) {
    OptimizerSpec s;
    s.type = type;
    s.options = {{"population", 10}, {"iterations", 3}};
    const auto opt = make_optimizer(s, b, 450, 1, 0, x0);
    EXPECT_EQ(opt->name(), name);
    EXPECT_FALSE(opt->prune_thresholds(nullptr));
    EXPECT_EQ(opt->summary().max_batch_size, 10);
  }
  auto error_of = [&](const char* type, const nlohmann::json& options, std::int64_t budget) {
    OptimizerSpec s;
    s.type = type;
    s.options = options;
    try {
      make_optimizer(s, b, budget, 1, 0, x0);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("cmaes", {{"population", 3}}, 450).rfind("cmaes.population: must be >= 5", 0),
            0u);
  EXPECT_EQ(error_of("sade", {{"population", 6}}, 450).rfind("sade.population: must be >= 7", 0),
            0u);
  EXPECT_EQ(error_of("xnes", {}, 10).rfind("xnes.population: must be <= the budget of 10", 0), 0u);
  EXPECT_EQ(error_of("pagmo_pso", {{"variant", 9}}, 450).rfind("pagmo_pso.variant:", 0), 0u);
  EXPECT_EQ(error_of("cmaes", {{"omega", 0.5}}, 450).rfind("cmaes.omega: unknown option", 0), 0u);
  EXPECT_EQ(error_of("sade", {{"sigma0", 0.5}}, 450).rfind("sade.sigma0: unknown option", 0), 0u);
  EXPECT_NE(error_of("cmaes_", {}, 450)
                .find("allowed: pso, nlopt, ssa, random, cmaes, xnes, sade, "
                      "pagmo_pso"),
            std::string::npos);
  // iterations caps the generations; target_cost is read.
  OptimizerSpec s;
  s.type = "pagmo_pso";
  s.options = {{"population", 8}, {"iterations", 2}, {"neighb_type", 4}, {"target_cost", -1.0}};
  auto opt = make_optimizer(s, b, 450, 1, 0, x0);
  const Summary sum = minimize(*opt, serial([](const Eigen::VectorXd& x) { return x.sum(); }));
  EXPECT_EQ(sum.evaluations, 24);
  EXPECT_EQ(sum.iterations, 2);
  EXPECT_EQ(sum.termination, T::kMaxIterations);
}

// --- behaviour ---------------------------------------------------------------------------------

// A shifted sphere in 4 dimensions: every type reaches a tolerance that random search at the same
// budget (best ~0.3) and any bridge that fed pagmo wrong costs would not.
TEST(Pagmo, EveryTypeMinimisesAShiftedSphere) {
  const auto p = testing::sphere(4);
  struct Case {
    PagmoAlgorithm algorithm;
    std::int64_t budget;
    double tolerance;
  };
  const Case cases[] = {{PagmoAlgorithm::kCmaes, 2000, 1e-14},
                        {PagmoAlgorithm::kXnes, 2000, 1e-7},
                        {PagmoAlgorithm::kSade, 4000, 1e-15},
                        {PagmoAlgorithm::kPsoGen, 4000, 1e-9}};
  for (const Case& c : cases)
    for (std::uint64_t seed : {1, 2, 3}) {
      PagmoOptimizer opt(p.bounds, options_for(c.algorithm, 20, c.budget, seed));
      const Summary s = minimize(opt, serial(p.cost));
      EXPECT_LT(s.best_cost, c.tolerance) << to_string(c.algorithm) << " seed " << seed;
      EXPECT_LE(s.evaluations, c.budget) << to_string(c.algorithm);
      EXPECT_EQ(s.evaluations, c.budget) << to_string(c.algorithm);  // 20 divides the budget
      EXPECT_EQ(s.termination, T::kMaxEvaluations) << to_string(c.algorithm);
      EXPECT_EQ(s.iterations, c.budget / 20 - 1) << to_string(c.algorithm);
      EXPECT_LT((s.best_x - p.minimiser).norm(), 1e-2) << to_string(c.algorithm);
    }
}

// One generation is one batch of `population` candidates, the first batch is the initial
// population with the initial point as candidate 0, and the budget is never exceeded: a
// generation that does not fit is not started.
TEST(Pagmo, OneGenerationIsOneBatchAndTheBudgetHolds) {
  const auto p = testing::rosenbrock(3);
  const Eigen::VectorXd x0 = Eigen::Vector3d(0.5, -1.0, 2.5);
  for (PagmoAlgorithm a : kAll) {
    PagmoOptions o = options_for(a, 12, 130);
    o.initial_point = x0;
    PagmoOptimizer opt(p.bounds, o);
    Eigen::MatrixXd X;
    Eigen::VectorXd c;
    std::vector<Eigen::Index> sizes;
    const auto cost = serial(p.cost);
    while (!opt.done()) {
      opt.ask(&X);
      if (sizes.empty()) {
        EXPECT_LT((X.col(0) - x0).norm(), 1e-12) << to_string(a);
      }
      sizes.push_back(X.cols());
      ASSERT_TRUE(((X.array() >= -2) && (X.array() <= 3)).all()) << to_string(a);
      c.resize(X.cols());
      cost(X, &c);
      opt.tell(c);
      EXPECT_EQ(opt.summary().iterations, static_cast<int>(sizes.size()) - 1) << to_string(a);
    }
    EXPECT_EQ(sizes, std::vector<Eigen::Index>(10, 12)) << to_string(a);
    const Summary s = opt.summary();
    EXPECT_EQ(s.evaluations, 120) << to_string(a);
    EXPECT_EQ(s.batches, 10) << to_string(a);
    EXPECT_EQ(s.termination, T::kMaxEvaluations) << to_string(a);
    EXPECT_NE(s.message.find("generation 10 needs 12 evaluations, 10 of the 130 remain"),
              std::string::npos)
        << s.message;
    EXPECT_THROW(opt.ask(&X), std::logic_error);
    ASSERT_EQ(s.history.size(), 10u);
    EXPECT_EQ(s.history.back().first, 120);
    EXPECT_EQ(s.history.back().second, s.best_cost);
    EXPECT_EQ(opt.population_x().cols(), 12);
    EXPECT_TRUE(((opt.population_x().array() >= 0) && (opt.population_x().array() <= 1)).all());
  }
}

TEST(Pagmo, IterationsCapAndTargetCost) {
  const auto p = testing::sphere(3);
  for (PagmoAlgorithm a : kAll) {
    PagmoOptions o = options_for(a, 10, 1000);
    o.max_iterations = 4;
    PagmoOptimizer capped(p.bounds, o);
    const Summary s = minimize(capped, serial(p.cost));
    EXPECT_EQ(s.iterations, 4);
    EXPECT_EQ(s.evaluations, 50);
    EXPECT_EQ(s.termination, T::kMaxIterations);

    PagmoOptions t = options_for(a, 10, 1000);
    t.initial_point = p.minimiser;
    t.target_cost = 1e-20;
    PagmoOptimizer target(p.bounds, t);
    const Summary st = minimize(target, serial(p.cost));
    EXPECT_EQ(st.termination, T::kTargetReached);
    EXPECT_EQ(st.evaluations, 10);  // the initial point solves it in the first batch
  }
}

TEST(Pagmo, SameSeedIsBitIdenticalDifferentSeedDiffers) {
  const auto p = testing::rastrigin(3);
  for (PagmoAlgorithm a : kAll) {
    Recorder ra, rb, rc, rd;
    PagmoOptimizer x(p.bounds, options_for(a, 10, 300, 5)), y(p.bounds, options_for(a, 10, 300, 5));
    const Summary sx = minimize(x, ra.wrap(p.cost));
    const Summary sy = minimize(y, rb.wrap(p.cost));
    EXPECT_TRUE(bit_equal(ra.asked, rb.asked)) << to_string(a);
    expect_identical(sx, sy);
    PagmoOptimizer z(p.bounds, options_for(a, 10, 300, 6));
    minimize(z, rc.wrap(p.cost));
    EXPECT_FALSE(bit_equal(ra.asked, rc.asked)) << to_string(a);
    PagmoOptions other_run = options_for(a, 10, 300, 5);
    other_run.run_index = 1;
    PagmoOptimizer w(p.bounds, other_run);
    minimize(w, rd.wrap(p.cost));
    EXPECT_FALSE(bit_equal(ra.asked, rd.asked)) << to_string(a);
  }
}

// Save after every batch k of a short run (through text, as on disk), restore into a fresh
// adapter, finish: the asked candidates, the summary and the final population equal the
// uninterrupted run's exactly; also with the next batch already asked when saving.
TEST(Pagmo, SaveRestoreAfterEveryBatchIsBitIdentical) {
  const auto p = testing::rosenbrock(3);
  for (PagmoAlgorithm a : kAll) {
    PagmoOptions o = options_for(a, 8, 8 * 7, 11);
    o.initial_point = Eigen::Vector3d(0.0, 0.0, 0.0);
    Recorder full;
    PagmoOptimizer ref(p.bounds, o);
    const Summary s_ref = minimize(ref, full.wrap(p.cost));
    ASSERT_EQ(s_ref.batches, 7);
    for (int k = 0; k <= 7; ++k)
      for (bool pending_ask : {false, true}) {
        Recorder first, second;
        PagmoOptimizer part(p.bounds, o);
        run_batches(part, first.wrap(p.cost), k);
        Eigen::MatrixXd dangling;
        if (pending_ask && !part.done()) part.ask(&dangling);
        const std::string text = part.save_state().dump();

        PagmoOptimizer resumed(p.bounds, o);
        resumed.restore_state(nlohmann::json::parse(text));
        const Summary s_res = minimize(resumed, second.wrap(p.cost));
        Eigen::MatrixXd joined(3, first.asked.cols() + second.asked.cols());
        if (first.asked.cols() > 0) joined.leftCols(first.asked.cols()) = first.asked;
        if (second.asked.cols() > 0) joined.rightCols(second.asked.cols()) = second.asked;
        EXPECT_TRUE(bit_equal(joined, full.asked)) << to_string(a) << " k " << k;
        expect_identical(s_ref, s_res);
        EXPECT_TRUE(bit_equal(resumed.population_x(), ref.population_x())) << to_string(a);
        EXPECT_TRUE(bit_equal(resumed.population_f(), ref.population_f())) << to_string(a);
      }
  }
  // A state only restores into the same options.
  PagmoOptimizer a(p.bounds, options_for(PagmoAlgorithm::kCmaes, 8, 56, 11));
  PagmoOptimizer b(p.bounds, options_for(PagmoAlgorithm::kCmaes, 9, 56, 11));
  PagmoOptimizer c(p.bounds, options_for(PagmoAlgorithm::kXnes, 8, 56, 11));
  EXPECT_THROW(b.restore_state(a.save_state()), std::invalid_argument);
  EXPECT_THROW(c.restore_state(a.save_state()), std::invalid_argument);
}

// The independent check that the replay is exact: pagmo's own algorithm with the same settings,
// seed and initial population, evolving on a pagmo problem that computes the same function,
// ends with the bit-identical population and champion.
TEST(Pagmo, ResultEqualsPagmosOwnRun) {
  struct Case {
    PagmoAlgorithm algorithm;
    int dimension;
    int population;
    int neighb_type;
  };
  const Case cases[] = {
      {PagmoAlgorithm::kCmaes, 4, 10, 0},  {PagmoAlgorithm::kCmaes, 3, 15, 0},
      {PagmoAlgorithm::kXnes, 4, 10, 0},   {PagmoAlgorithm::kXnes, 3, 15, 0},
      {PagmoAlgorithm::kSade, 3, 15, 0},   {PagmoAlgorithm::kSade, 4, 10, 0},
      {PagmoAlgorithm::kPsoGen, 3, 15, 2}, {PagmoAlgorithm::kPsoGen, 4, 10, 1},
      {PagmoAlgorithm::kPsoGen, 3, 12, 3}, {PagmoAlgorithm::kPsoGen, 3, 12, 4},
  };
  constexpr unsigned kGenerations = 25;
  for (const Case& c : cases) {
    const auto p = testing::rosenbrock(c.dimension);
    PagmoOptions o = options_for(c.algorithm, c.population, 100000, 3);
    o.max_iterations = static_cast<int>(kGenerations);
    o.initial_point = Eigen::VectorXd::Constant(c.dimension, 2.0);
    if (c.neighb_type > 0) o.neighb_type = c.neighb_type;
    if (c.neighb_type == 4) o.neighb_param = 3;
    const std::string what = to_string(c.algorithm) + " d " + std::to_string(c.dimension) + " n " +
                             std::to_string(c.population);

    PagmoOptimizer opt(p.bounds, o);
    run_batches(opt, serial(p.cost), 1);
    const Eigen::MatrixXd x0 = opt.population_x();
    const Eigen::VectorXd f0 = opt.population_f();
    const Summary s = minimize(opt, serial(p.cost));
    ASSERT_EQ(s.iterations, static_cast<int>(kGenerations)) << what;
    ASSERT_EQ(s.batches, kGenerations + 1) << what;

    const pagmo::population pop0 = direct_population(p, x0, f0);
    const bool even = c.population * c.dimension % 2 == 0;
    // One evolve call over every generation: pagmo's own loop.
    const pagmo::population single =
        evolve_direct(o, opt.algorithm_seed(), kGenerations, pagmo::population(pop0));
    if (c.algorithm == PagmoAlgorithm::kPsoGen || c.algorithm == PagmoAlgorithm::kSade || even) {
      EXPECT_TRUE(same_population(single, opt.population_x(), opt.population_f())) << what;
      EXPECT_EQ(single.champion_f()[0], s.best_cost) << what;
      const Eigen::VectorXd champion = from_unit(
          p.bounds, Eigen::Map<const Eigen::VectorXd>(single.champion_x().data(), c.dimension));
      EXPECT_TRUE(bit_equal(champion, s.best_x)) << what;
    } else {
      // CMA-ES and xNES with population x dimension odd: the single call keeps the spare draw of
      // its normal distribution across generations, an evolve call per generation does not.
      EXPECT_FALSE(same_population(single, opt.population_x(), opt.population_f())) << what;
    }
    if (c.algorithm != PagmoAlgorithm::kPsoGen) {
      // The loop of one-generation evolve calls (memory = true): always the adapter's run.
      const pagmo::population looped =
          evolve_generation_by_generation(o, opt.algorithm_seed(), kGenerations, pop0);
      EXPECT_TRUE(same_population(looped, opt.population_x(), opt.population_f())) << what;
      EXPECT_EQ(looped.champion_f()[0], s.best_cost) << what;
    }
  }
}

TEST(Pagmo, FailedCostsReachPagmoFinite) {
  const auto p = testing::sphere(3);
  for (PagmoAlgorithm a : kAll) {
    PagmoOptimizer opt(p.bounds, options_for(a, 10, 600));
    int k = 0;
    const Summary s = minimize(opt, serial([&](const Eigen::VectorXd& x) {
                                 ++k;
                                 if (k % 7 == 0) return std::numeric_limits<double>::infinity();
                                 if (x[0] > 2.0) return std::numeric_limits<double>::quiet_NaN();
                                 return p.cost(x);
                               }));
    EXPECT_EQ(s.evaluations, 600) << to_string(a);
    EXPECT_TRUE(std::isfinite(s.best_cost)) << to_string(a);
    EXPECT_LT(s.best_cost, 0.5) << to_string(a);
    for (const auto& [e, c] : s.history) EXPECT_FALSE(std::isnan(c)) << e;
    EXPECT_TRUE(opt.population_f().allFinite()) << to_string(a);

    PagmoOptimizer all_nan(p.bounds, options_for(a, 10, 60));
    const Summary n =
        minimize(all_nan, serial([](const Eigen::VectorXd&) { return std::nan(""); }));
    EXPECT_TRUE(std::isinf(n.best_cost)) << to_string(a);
    EXPECT_EQ(n.evaluations, 60) << to_string(a);
    EXPECT_EQ(all_nan.population_f().maxCoeff(), std::numeric_limits<double>::max());
  }
}

// In a tuning run: checkpoint after batch 2, stop, resume on a fresh evaluator: the same run.
TEST(Pagmo, CampaignRunResumesBitIdentically) {
  const TuningProblem p = short_problem();
  for (const char* type : {"cmaes", "xnes", "sade", "pagmo_pso"}) {
    OptimizerSpec spec;
    spec.type = type;
    spec.options = {{"population", 7}};
    Evaluator ev_full(p, 2);
    const RunResult full = run_tuning(ev_full, spec, 3, 0, 28);
    EXPECT_EQ(full.summary.evaluations, 28) << type;
    EXPECT_EQ(full.summary.iterations, 3) << type;
    EXPECT_TRUE(std::isfinite(full.tuning_cost)) << type;

    nlohmann::json checkpoint;
    std::atomic<bool> stop{false};
    RunControl ctl;
    ctl.stop = &stop;
    ctl.on_checkpoint = [&](const nlohmann::json& c) {
      checkpoint = nlohmann::json::parse(c.dump());
      if (c["batch"].get<int>() == 2) stop = true;
    };
    Evaluator ev_a(p, 1);
    const RunResult part = run_tuning(ev_a, spec, 3, 0, 28, ctl);
    EXPECT_TRUE(part.interrupted) << type;
    Evaluator ev_b(p, 2);
    RunControl resume;
    resume.resume_from = checkpoint;
    const RunResult rest = run_tuning(ev_b, spec, 3, 0, 28, resume);
    ASSERT_EQ(full.summary.history.size(), rest.summary.history.size()) << type;
    for (size_t i = 0; i < full.summary.history.size(); ++i)
      EXPECT_EQ(full.summary.history[i], rest.summary.history[i]) << type;
    EXPECT_TRUE(bit_equal(full.best_x, rest.best_x)) << type;
    EXPECT_EQ(full.tuning_cost, rest.tuning_cost) << type;
  }
}

}  // namespace
}  // namespace tuner
