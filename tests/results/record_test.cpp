// Campaign record, history.csv and reading records back.
#include "results/record.hpp"

#include <gtest/gtest.h>

#include "results/files.hpp"
#include "test_support.hpp"

namespace results {
namespace {
using nlohmann::json;

TEST(CampaignRecord, HoldsEveryRunWithSummaryGainsMetricsAndProvenance) {
  std::vector<tuner::RunResult> runs;
  const json r = test::synthetic_record(&runs);
  EXPECT_EQ(r["format"], kRecordFormat);
  EXPECT_EQ(r["schema_version"], kRecordSchemaVersion);
  EXPECT_EQ(r["job"]["name"], "fosmc-circle");
  EXPECT_EQ(r["provenance"]["job_hash"], "0123456789abcdef");
  EXPECT_EQ(r["provenance"]["threads"], 2);
  ASSERT_EQ(r["runs"].size(), 6u);
  const json& run = r["runs"][0];
  EXPECT_EQ(run["optimizer"], "pso");
  EXPECT_EQ(run["seed"], 1);
  EXPECT_EQ(run["summary"]["history"].size(), 20u);
  EXPECT_EQ(run["best_values"].size(), test::fosmc().parameters().size());
  EXPECT_DOUBLE_EQ(run["best_tuned"]["lambda_arm"].get<double>(), 13.5);
  EXPECT_EQ(run["tuning"].size(), 2u);
  EXPECT_EQ(run["validation"][0]["scenario"], "payload");
  ASSERT_EQ(run["best_rbf"].size(), static_cast<size_t>(test::fosmc().num_channels()));
  EXPECT_EQ(run["best_rbf"][0]["centres"][0].size(), 5u);
  // Controller description.
  const json& c = r["controller"];
  EXPECT_EQ(c["type"], "fosmc");
  EXPECT_EQ(c["channels"][0], "wheel_r");
  EXPECT_EQ(c["channels"][2], "joint_1");
  // The default operator (ControllerSettings::default_fractional_settings()) is the
  // sum-of-exponentials realisation of full-memory GL; the record names it as such.
  EXPECT_EQ(c["fractional"]["method"], "sum_of_exponentials");
  EXPECT_EQ(c["fractional"]["soe_tolerance"], 1e-3);
  EXPECT_EQ(c["fractional"]["memory_length"], 1000);
  EXPECT_EQ(c["parameters"][0]["name"], "alpha");
  EXPECT_EQ(c["parameters"][0]["unit"], "-");
  EXPECT_EQ(record_failure_penalty(r), 100.0);
  EXPECT_EQ(best_run_index(r), 1u);  // pso seed 2, cost 0.7
  EXPECT_EQ(find_run(r, "random", 3), 5u);
  try {
    find_run(r, "nlopt", 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pso/1"), std::string::npos) << e.what();
  }
}

TEST(CampaignRecord, RejectsReservedOrNonObjectExtra) {
  const std::vector<tuner::RunResult> none;
  EXPECT_THROW(campaign_record({}, {}, {}, none, json::array()), std::invalid_argument);
  for (const char* key : {"runs", "provenance", "job", "format", "schema_version"})
    EXPECT_THROW(campaign_record({}, {}, {}, none, json{{key, 1}}), std::invalid_argument) << key;
}

TEST(Provenance, RoundTripsAndNamesWrongTypes) {
  const Provenance p = test::synthetic_provenance();
  const Provenance q = Provenance::from_json(p.to_json());
  EXPECT_EQ(q.to_json(), p.to_json());
  try {
    Provenance::from_json({{"threads", "two"}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("provenance.threads"), std::string::npos);
  }
}

TEST(HistoryCsv, OneRowPerHistoryEntry) {
  tuner::RunResult a;
  a.optimizer = "pso";
  a.seed = 3;
  a.summary.history = {{10, 5.0}, {20, 0.1}, {30, 1e-05}};
  tuner::RunResult b;
  b.optimizer = "nlopt,bobyqa";
  b.seed = 1;
  b.summary.history = {{1, std::numeric_limits<double>::infinity()}};
  EXPECT_EQ(history_csv({a, b}),
            "optimizer,seed,evaluations,best_cost\n"
            "pso,3,10,5\npso,3,20,0.1\npso,3,30,1e-05\n"
            "\"nlopt,bobyqa\",1,1,inf\n");
}

TEST(LoadCampaign, RoundTripsThroughAFileAndRejectsOtherFiles) {
  const auto dir = test::temp_dir("load");
  const json r = test::synthetic_record();
  write_file_atomically(dir / "result.json", r.dump(2));
  EXPECT_EQ(load_campaign(dir / "result.json"), r);
  EXPECT_EQ(load_campaign(dir), r) << "a run folder is accepted";
  write_file_atomically(dir / "other.json", R"({"format": "x"})");
  try {
    load_campaign(dir / "other.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("other.json: /format"), std::string::npos) << e.what();
  }
  write_file_atomically(dir / "broken.json", "{");
  EXPECT_THROW(load_campaign(dir / "broken.json"), std::runtime_error);
  EXPECT_THROW(load_campaign(dir / "absent.json"), std::runtime_error);
}

TEST(RecordNumber, SpecialValues) {
  EXPECT_EQ(record_number(json(2.5)), 2.5);
  EXPECT_TRUE(std::isinf(record_number(json("inf"))));
  EXPECT_TRUE(std::isnan(record_number(json(nullptr))));
  EXPECT_THROW(record_number(json("x")), std::invalid_argument);
}

}  // namespace
}  // namespace results
