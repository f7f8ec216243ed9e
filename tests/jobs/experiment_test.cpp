// jobs::parse_experiment and ExperimentSpec::variant_job on the paper's files and small edits.
#include "jobs/experiment.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "jobs/job_spec.hpp"
#include "json_file.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

using jobs_test::kSource;
using jobs_test::read_json;

namespace {
std::vector<jobs::JobIssue> issues_of(const json& doc) {
  try {
    jobs::parse_experiment(doc, "x.json");
  } catch (const jobs::JobError& e) {
    return e.issues();
  }
  return {};
}

bool has_pointer(const std::vector<jobs::JobIssue>& issues, const std::string& pointer) {
  for (const auto& i : issues)
    if (i.pointer == pointer) return true;
  return false;
}
}  // namespace

TEST(Experiment, PaperFilesParseAndEveryVariantJobIsAValidJob) {
  for (const char* name : {"ablation", "comparison", "robustness", "response"}) {
    const jobs::ExperimentSpec spec =
        jobs::parse_experiment(read_json(kSource / "jobs/paper" / (std::string(name) + ".json")));
    EXPECT_EQ(spec.name, name);
    EXPECT_GE(spec.seeds.size(), 5u) << name;  // the rank tests need several seeds a side
    for (size_t i = 0; i < spec.variants.size(); ++i) {
      const json job = spec.variant_job(i);
      EXPECT_TRUE(jobs::validate(job).empty()) << name << " variant " << i;
      const jobs::JobSpec js = jobs::parse(job);
      EXPECT_EQ(js.seeds, spec.seeds);
      EXPECT_EQ(job["controller"], spec.variants[i].controller);
      if (spec.variants[i].tuned()) {
        ASSERT_EQ(js.optimizers.size(), 1u);
        EXPECT_EQ(js.optimizers[0].type, spec.variants[i].optimizer["type"].get<std::string>());
      }
      // Every tuned variant of a file has the same budget and objective (shared base job).
      EXPECT_EQ(js.budget.evaluations, jobs::parse(spec.variant_job(0)).budget.evaluations);
    }
  }
}

TEST(Experiment, PaperTable1SettingsInEveryPsoVariant) {
  for (const char* name : {"ablation", "comparison", "robustness", "response"}) {
    const jobs::ExperimentSpec spec =
        jobs::parse_experiment(read_json(kSource / "jobs/paper" / (std::string(name) + ".json")));
    EXPECT_EQ(jobs::parse(spec.variant_job(0)).budget.evaluations, 20000) << name;
    for (const auto& v : spec.variants) {
      if (!v.tuned() || v.optimizer["type"] != "pso") continue;
      EXPECT_EQ(v.optimizer["population"], 100);
      EXPECT_EQ(v.optimizer["iterations"], 200);
      EXPECT_EQ(v.optimizer["c1"], 2.0);
      EXPECT_EQ(v.optimizer["c2"], 2.0);
      EXPECT_EQ(v.optimizer["w_max"], 0.9);
      EXPECT_EQ(v.optimizer["w_min"], 0.4);
    }
  }
}

TEST(Experiment, MetricNamesMatchTheSchemaFile) {
  const json schema = read_json(kSource / "jobs/schema/experiment.schema.json");
  std::set<std::string> in_schema, in_code;
  for (const auto& m : schema["definitions"]["metric"]["enum"])
    in_schema.insert(m.get<std::string>());
  for (const auto& m : jobs::experiment_metrics()) in_code.insert(std::string(m.name));
  EXPECT_EQ(in_schema, in_code);
}

TEST(Experiment, JobProblemsArePointedAtWhereTheFieldIsWritten) {
  json doc = read_json(kSource / "jobs/paper/ablation.json");
  doc["base_job"]["budget"]["evaluations"] = 0;
  doc["variants"][3]["optimizer"]["c1"] = 9.0;
  doc["variants"][2]["rbf_fit"]["mode"] = "sometimes";
  doc["variants"][0]["controller"]["settings"]["rbf"] = 3;
  const auto issues = issues_of(doc);
  EXPECT_TRUE(has_pointer(issues, "/base_job/budget/evaluations"));
  EXPECT_TRUE(has_pointer(issues, "/variants/3/optimizer/c1"));
  EXPECT_TRUE(has_pointer(issues, "/variants/2/rbf_fit/mode"));
  EXPECT_TRUE(has_pointer(issues, "/variants/0/controller/settings/rbf"));
  // The base job's problem is reported once, not once per variant.
  int budget = 0;
  for (const auto& i : issues) budget += i.pointer == "/base_job/budget/evaluations";
  EXPECT_EQ(budget, 1);
}

TEST(Experiment, NonObjectAndEmptyDocuments) {
  EXPECT_TRUE(has_pointer(issues_of(json::array()), ""));
  const auto issues = issues_of(json::object());
  for (const char* p : {"/experiment", "/title", "/paper", "/base_job", "/variants", "/cells",
                        "/plots", "/choices"})
    EXPECT_TRUE(has_pointer(issues, p)) << p;
}
