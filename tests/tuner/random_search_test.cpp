#include "tuner/random_search.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_functions.hpp"
#include "tuner/pso.hpp"

namespace tuner {
namespace {

using testing::bit_equal;
using testing::expect_identical;
using testing::Recorder;
using testing::run_batches;
using testing::serial;

constexpr double kMapTol = 1e-12;  // unit-box map round trip

// --- The unit-box map of optimizer.hpp (closed forms). ---

TEST(Bounds, UnitMapLinearAndLogClosedForms) {
  Bounds b{Eigen::Vector3d(-2, 1e-3, 5), Eigen::Vector3d(6, 1e3, 7), {false, true, false}};
  std::string why;
  ASSERT_TRUE(b.IsValid(&why)) << why;
  EXPECT_EQ(from_unit(b, Eigen::Vector3d::Zero()), b.lower);
  EXPECT_EQ(from_unit(b, Eigen::Vector3d::Ones()), b.upper);
  const Eigen::VectorXd mid = from_unit(b, Eigen::Vector3d::Constant(0.5));
  EXPECT_NEAR(mid[0], 2.0, kMapTol);
  EXPECT_NEAR(mid[1], 1.0, kMapTol);  // geometric mean of 1e-3 and 1e3
  EXPECT_NEAR(mid[2], 6.0, kMapTol);
  const Eigen::Vector3d x(0.5, 10.0, 6.5);
  EXPECT_LT((from_unit(b, to_unit(b, x)) - x).norm(), kMapTol);
  EXPECT_NEAR(to_unit(b, x)[1], (1.0 + 3.0) / 6.0, kMapTol);  // log10: (1 - (-3)) / 6
  // Out-of-box inputs are clamped.
  EXPECT_EQ(to_unit(b, Eigen::Vector3d(-10, 1e9, 7))[0], 0.0);
  EXPECT_EQ(to_unit(b, Eigen::Vector3d(-10, 1e9, 7))[1], 1.0);
  EXPECT_THROW(to_unit(b, Eigen::Vector2d(0, 1)), std::invalid_argument);
}

TEST(Bounds, FromUnitIntoMapsEveryColumnLikeTheClosedForms) {
  Bounds b{Eigen::Vector3d(-2, 1e-3, 5), Eigen::Vector3d(6, 1e3, 7), {false, true, false}};
  Eigen::MatrixXd u(3, 4);
  u.col(0).setZero();
  u.col(1).setOnes();
  u.col(2).setConstant(0.5);
  u.col(3) << -0.3, 1.7, 0.25;  // clamped, clamped, interior
  Eigen::MatrixXd x;
  from_unit_into(b, u, &x);
  ASSERT_EQ(x.rows(), 3);
  ASSERT_EQ(x.cols(), 4);
  EXPECT_EQ(Eigen::VectorXd(x.col(0)), b.lower);  // corners exactly
  EXPECT_EQ(Eigen::VectorXd(x.col(1)), b.upper);
  EXPECT_NEAR(x(0, 2), 2.0, kMapTol);
  EXPECT_NEAR(x(1, 2), 1.0, kMapTol);  // geometric mean of 1e-3 and 1e3
  EXPECT_NEAR(x(2, 2), 6.0, kMapTol);
  EXPECT_EQ(x(0, 3), -2.0);
  EXPECT_EQ(x(1, 3), 1e3);
  EXPECT_NEAR(x(2, 3), 5.5, kMapTol);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(bit_equal(x.col(i), from_unit(b, u.col(i))));
  EXPECT_THROW(from_unit_into(b, Eigen::MatrixXd::Zero(2, 3), &x), std::invalid_argument);
}

TEST(Bounds, IsValidNamesTheField) {
  std::string why;
  Bounds b{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), {false, true}};
  EXPECT_FALSE(b.IsValid(&why));
  EXPECT_NE(why.find("bounds.lower[1]"), std::string::npos) << why;
  EXPECT_NE(why.find("log-scaled"), std::string::npos) << why;
  b = Bounds{Eigen::Vector2d(0, 2), Eigen::Vector2d(1, 1), {}};
  EXPECT_FALSE(b.IsValid(&why));
  EXPECT_NE(why.find("bounds.lower[1]: must be < upper[1], got 2 >= 1"), std::string::npos) << why;
  b = Bounds{Eigen::Vector2d(0, 0), Eigen::Vector3d(1, 1, 1), {}};
  EXPECT_FALSE(b.IsValid(&why));
  EXPECT_NE(why.find("bounds.upper: expected 2 entries, got 3"), std::string::npos) << why;
}

// --- Random search. ---

TEST(RandomSearchOptions, IsValidNamesTheField) {
  RandomSearchOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.batch_size = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "batch_size: must be >= 1, got 0");
  o = RandomSearchOptions{};
  o.max_evaluations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_evaluations"), std::string::npos);
  EXPECT_THROW(RandomSearch(testing::box(2, 0, 1), o), std::invalid_argument);
}

// Log-scaled dimension sampled log-uniformly: P(x < 1) on [1e-3, 1e3] is 1/2 (linear would be
// 1e-3); 20000 samples give a standard error of 0.0035, the tolerance is ~6 sigma.
TEST(RandomSearch, SamplesLogUniformOnLogDimensions) {
  Bounds b{Eigen::Vector2d(1e-3, 1e-3), Eigen::Vector2d(1e3, 1e3), {true, false}};
  RandomSearch opt(b, RandomSearchOptions{});
  int below_log = 0, below_lin = 0, total = 0;
  Eigen::MatrixXd X;
  while (!opt.done()) {
    opt.ask(&X);
    for (Eigen::Index i = 0; i < X.cols(); ++i) {
      below_log += X(0, i) < 1.0;
      below_lin += X(1, i) < 1.0;
      ++total;
    }
    opt.tell(Eigen::VectorXd::Zero(X.cols()));
  }
  EXPECT_EQ(total, 20000);
  EXPECT_NEAR(static_cast<double>(below_log) / total, 0.5, 0.02);
  EXPECT_LT(static_cast<double>(below_lin) / total, 0.01);
}

TEST(RandomSearch, SequenceIndependentOfBatchSize) {
  const auto p = testing::sphere(3);
  RandomSearchOptions a, b;
  a.batch_size = 7;
  b.batch_size = 100;
  a.max_evaluations = b.max_evaluations = 350;
  Recorder ra, rb;
  RandomSearch oa(p.bounds, a), ob(p.bounds, b);
  const Summary sa = minimize(oa, ra.wrap(p.cost));
  const Summary sb = minimize(ob, rb.wrap(p.cost));
  EXPECT_TRUE(bit_equal(ra.asked, rb.asked));
  EXPECT_EQ(sa.best_cost, sb.best_cost);
  EXPECT_EQ(sa.evaluations, 350);
  EXPECT_EQ(sb.batches, 4);  // 100, 100, 100, 50
}

// The floor: at equal budget (20000) PSO is far better than uniform sampling on sphere d = 5.
// Uniform sampling reaches ~0.6-1.5 there; PSO < 1e-6 (see pso_test).
TEST(RandomSearch, PsoBeatsRandomSearchOnSphere5AtEqualBudget) {
  const auto p = testing::sphere(5);
  for (std::uint64_t seed : {1, 2, 3}) {
    RandomSearchOptions ro;
    ro.seed = seed;
    PsoOptions po;
    po.seed = seed;
    RandomSearch rs(p.bounds, ro);
    PsoOptimizer pso(p.bounds, po);
    const Summary sr = minimize(rs, serial(p.cost));
    const Summary sp = minimize(pso, serial(p.cost));
    ASSERT_EQ(sr.evaluations, sp.evaluations);
    EXPECT_LT(sp.best_cost, 1e-3 * sr.best_cost) << "seed " << seed;
    EXPECT_GT(sr.best_cost, 1e-2) << "seed " << seed;  // random search really is poor here
  }
}

TEST(RandomSearch, SameSeedIdenticalAndSaveRestore) {
  const auto p = testing::rastrigin(4);
  RandomSearchOptions o;
  o.seed = 3;
  o.max_evaluations = 1234;
  Recorder full, again, first, second, other;
  RandomSearch ref(p.bounds, o), twin(p.bounds, o);
  const Summary s_ref = minimize(ref, full.wrap(p.cost));
  expect_identical(s_ref, minimize(twin, again.wrap(p.cost)));
  EXPECT_TRUE(bit_equal(full.asked, again.asked));

  RandomSearch part(p.bounds, o);
  run_batches(part, first.wrap(p.cost), 5);
  RandomSearch resumed(p.bounds, o);
  resumed.restore_state(nlohmann::json::parse(part.save_state().dump()));
  const Summary s_res = minimize(resumed, second.wrap(p.cost));
  Eigen::MatrixXd joined(first.asked.rows(), first.asked.cols() + second.asked.cols());
  joined << first.asked, second.asked;
  EXPECT_TRUE(bit_equal(joined, full.asked));
  expect_identical(s_ref, s_res);

  o.seed = 4;
  RandomSearch diff(p.bounds, o);
  minimize(diff, other.wrap(p.cost));
  EXPECT_FALSE(bit_equal(full.asked, other.asked));
}

// The state keeps +inf / NaN and every double bit-exactly through dump() / parse().
TEST(RandomSearch, StateRoundTripsNonFiniteDoublesExactly) {
  const auto p = testing::sphere(2);
  RandomSearchOptions o;
  o.max_evaluations = 300;
  RandomSearch opt(p.bounds, o);
  Eigen::MatrixXd X;
  opt.ask(&X);
  opt.tell(Eigen::VectorXd::Constant(X.cols(), std::numeric_limits<double>::quiet_NaN()));
  const nlohmann::json s1 = opt.save_state();
  RandomSearch back(p.bounds, o);
  back.restore_state(nlohmann::json::parse(s1.dump()));
  EXPECT_TRUE(std::isinf(back.summary().best_cost));
  EXPECT_EQ(back.save_state(), s1);
  opt.ask(&X);
  Eigen::VectorXd c(X.cols());
  serial(p.cost)(X, &c);
  opt.tell(c);
  const nlohmann::json s2 = opt.save_state();
  back.restore_state(nlohmann::json::parse(s2.dump()));
  EXPECT_EQ(back.save_state(), s2);
  EXPECT_EQ(back.summary().best_cost, opt.summary().best_cost);
  for (int j = 0; j < 2; ++j) EXPECT_EQ(back.summary().best_x[j], opt.summary().best_x[j]);
}

TEST(RandomSearch, NanCostsNeverBecomeBest) {
  const auto p = testing::sphere(2);
  RandomSearchOptions o;
  o.max_evaluations = 2000;
  RandomSearch opt(p.bounds, o);
  const Summary s =
      minimize(opt, serial([&](const Eigen::VectorXd& x) {
                 return x[0] > 0 ? std::numeric_limits<double>::quiet_NaN() : p.cost(x);
               }));
  EXPECT_FALSE(std::isnan(s.best_cost));
  EXPECT_LE(s.best_x[0], 0.0);
  for (const auto& [e, c] : s.history) EXPECT_FALSE(std::isnan(c));
}

TEST(Minimize, RejectsResizedCosts) {
  RandomSearch opt(testing::box(2, 0, 1), RandomSearchOptions{});
  EXPECT_THROW(minimize(opt, [](const Eigen::MatrixXd&, Eigen::VectorXd* c) { c->resize(1); }),
               std::invalid_argument);
}

}  // namespace
}  // namespace tuner

namespace tuner {
namespace {

TEST(RandomSearch, FirstCandidateIsTheInitialPointSoItNeverEndsWorseThanTheDefaults) {
  Bounds b{Eigen::Vector2d(-1, 1e-2), Eigen::Vector2d(1, 1e2), {false, true}};
  RandomSearchOptions o;
  o.batch_size = 4;
  o.max_evaluations = 8;
  o.initial_point = Eigen::Vector2d(0.25, 3.0);
  RandomSearch rs(b, o);
  Eigen::MatrixXd X;
  rs.ask(&X);
  EXPECT_EQ(Eigen::VectorXd(X.col(0)), o.initial_point);
  // The other candidates are the plain sequence's: candidate 1 equals a run without the point.
  RandomSearchOptions plain = o;
  plain.initial_point.resize(0);
  RandomSearch rp(b, plain);
  Eigen::MatrixXd Y;
  rp.ask(&Y);
  EXPECT_EQ(Eigen::VectorXd(X.col(1)), Eigen::VectorXd(Y.col(1)));
  EXPECT_NE(Eigen::VectorXd(X.col(0)), Eigen::VectorXd(Y.col(0)));
  // The defaults are the best point when every random candidate is worse.
  Eigen::VectorXd costs(4);
  costs << 1.0, 5.0, 6.0, 7.0;
  rs.tell(costs);
  EXPECT_EQ(rs.summary().best_x, o.initial_point);
  o.initial_point = Eigen::Vector3d(0, 1, 2);
  EXPECT_THROW(RandomSearch(b, o), std::invalid_argument);
}

}  // namespace
}  // namespace tuner
