// Comparison across records: order statistics, failures, target, tests, outputs.
#include "results/compare.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

namespace results {
namespace {
using nlohmann::json;

TEST(Compare, StatisticsPerOptimizerAcrossRecords) {
  json first = test::synthetic_record();
  // A second record of the same job run with another seed (tuner run --seed 4), with one
  // failing pso run: one problem, so no --allow-mixed is needed.
  std::vector<tuner::RunResult> runs = {test::synthetic_run("pso", 4, 150.0),
                                        test::synthetic_run("random", 4, 1.4)};
  json resolved = first["job_resolved"];
  resolved["seeds"] = {4};
  json second =
      campaign_record(first["job"], resolved, test::synthetic_provenance(), runs,
                      {{"controller", controller_json(test::fosmc())}, {"failure_penalty", 100.0}});
  const Comparison c = compare_records({{"runs/a", first}, {"runs/b", second}});
  ASSERT_EQ(c.runs.size(), 8u);
  ASSERT_EQ(c.optimizers.size(), 2u);
  const OptimizerStats& pso = c.optimizers[0];
  EXPECT_EQ(pso.optimizer, "pso");
  EXPECT_EQ(pso.runs, 4);
  // pso finals {0.8, 0.7, 0.9, 150}: median 0.85, Q1 0.775, Q3 (0.9 + 0.75 * 149.1)
  EXPECT_DOUBLE_EQ(pso.median, 0.85);
  EXPECT_DOUBLE_EQ(pso.q1, 0.775);
  EXPECT_DOUBLE_EQ(pso.best, 0.7);
  EXPECT_DOUBLE_EQ(pso.worst, 150.0);
  EXPECT_EQ(pso.failures, 1);
  EXPECT_EQ(c.optimizers[1].failures, 0);
  // Target = median of all 8 finals {0.7 0.8 0.9 1.2 1.4 1.5 1.9 150} = (1.2 + 1.4) / 2.
  EXPECT_NEAR(c.target_cost, 1.3, 1e-12);
  EXPECT_EQ(c.failure_penalty, 100.0);
  // Histories: best = final (1 + 9 0.7^(k-1)) at 10 k evaluations. pso 0.7 reaches 1.3 when
  // 9 * 0.7^(k-1) <= 0.857 -> k = 8 (80 evaluations).
  EXPECT_EQ(evaluations_to_reach(c.runs[1].history, 1.3), 80);
  EXPECT_EQ(pso.reached, 3);
  EXPECT_EQ(c.optimizers[1].reached, 1);  // only random 1.2 gets below 1.3
  ASSERT_EQ(c.tests.size(), 1u);
  EXPECT_EQ(c.tests[0].a, "pso");
  // U(pso) = pairs pso > random: 150 beats all 4 -> 4.
  EXPECT_DOUBLE_EQ(c.tests[0].test.u, 4.0);
  EXPECT_TRUE(c.tests[0].test.exact);
  // A12 = U / (4 * 4); one pair: Holm leaves p as it is.
  EXPECT_DOUBLE_EQ(c.tests[0].a12, 0.25);
  EXPECT_EQ(a12_magnitude(c.tests[0].a12), "large");
  EXPECT_EQ(c.tests[0].p_holm, c.tests[0].test.p_value);

  const std::string table = comparison_table(c);
  EXPECT_NE(table.find("optimizer"), std::string::npos);
  EXPECT_NE(table.find("pso vs random"), std::string::npos) << table;
  const json j = comparison_json(c);
  EXPECT_EQ(j["optimizers"][0]["failures"], 1);
  EXPECT_EQ(j["mann_whitney"][0]["method"], "exact");
  const std::string html = comparison_html(c);
  EXPECT_EQ(test::check_markup(html), "");
  EXPECT_TRUE(test::attributes_finite(html));
  EXPECT_NE(html.find("id=\"anytime\""), std::string::npos);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("Final cost per optimizer (box"), std::string::npos);
  EXPECT_EQ(html.find(">nan<"), std::string::npos);
  EXPECT_EQ(table.find("nan"), std::string::npos) << table;
}

TEST(Compare, HolmAndVarghaDelaneyClosedForms) {
  // Sorted 0.01, 0.03, 0.04 (m = 3): 3 x 0.01, max(0.03, 2 x 0.03), max(0.06, 1 x 0.04).
  EXPECT_EQ(holm_adjust({0.01, 0.04, 0.03}), (std::vector<double>{0.03, 0.06, 0.06}));
  EXPECT_EQ(holm_adjust({0.5, 0.9}), (std::vector<double>{1.0, 1.0}));
  EXPECT_EQ(a12_magnitude(0.5), "negligible");
  EXPECT_EQ(a12_magnitude(0.40), "small");
  EXPECT_EQ(a12_magnitude(0.68), "medium");
  EXPECT_EQ(a12_magnitude(0.95), "large");
}

TEST(Compare, RunsOfDifferentJobsAreRefusedUnlessAllowedAndThenGroupedPerJob) {
  const json a = test::synthetic_record();
  json b = a;
  b["provenance"]["job_hash"] = "fedcba9876543210";
  b["job_resolved"]["name"] = "other-job";
  try {
    compare_records({{"runs/a", a}, {"runs/b", b}});
    FAIL() << "mixed jobs were compared";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--allow-mixed"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("other-job"), std::string::npos) << e.what();
  }
  CompareOptions o;
  o.allow_mixed = true;
  const Comparison c = compare_records({{"runs/a", a}, {"runs/b", b}}, o);
  ASSERT_EQ(c.optimizers.size(), 4u);
  EXPECT_EQ(c.optimizers[0].optimizer, "pso [fosmc-circle]");
  EXPECT_EQ(c.optimizers[2].optimizer, "pso [other-job]");
  EXPECT_EQ(c.tests.size(), 6u);
  // Six pairs: every Holm-adjusted p is at least the raw one.
  for (const auto& t : c.tests) EXPECT_GE(t.p_holm, t.test.p_value);
  // Another budget is another problem too; with the same name the groups are numbered.
  json d = a;
  d["job_resolved"]["budget"] = {{"evaluations", 900}};
  EXPECT_THROW(compare_records({{"runs/a", a}, {"runs/d", d}}), std::invalid_argument);
  const Comparison cd = compare_records({{"runs/a", a}, {"runs/d", d}}, o);
  EXPECT_EQ(cd.optimizers[0].optimizer, "pso [fosmc-circle#1]");
  EXPECT_EQ(cd.optimizers[2].optimizer, "pso [fosmc-circle#2]");
}

TEST(Compare, OptionsAndErrors) {
  const json r = test::synthetic_record();
  CompareOptions o;
  o.target_cost = 0.75;
  o.failure_penalty = 0.85;
  const Comparison c = compare_records({{"a", r}}, o);
  EXPECT_EQ(c.target_cost, 0.75);
  EXPECT_EQ(c.optimizers[0].failures, 1);  // pso {0.8, 0.7, 0.9}: only 0.9 >= 0.85
  EXPECT_EQ(c.optimizers[0].reached, 1);
  json other = r;
  other["controller"]["type"] = "pid";
  EXPECT_THROW(compare_records({{"a", r}, {"b", other}}), std::invalid_argument);
  json empty = r;
  empty["runs"] = json::array();
  EXPECT_THROW(compare_records({{"e", empty}}), std::invalid_argument);
}

}  // namespace
}  // namespace results
