// jobs::validate: the bad-job catalogue, several problems at once, examples, suggestions.
#include "jobs/validate.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const fs::path kSource = TUNER_SOURCE_DIR;

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Parse (strict) then validate; JSON-level problems come back as issues too.
/// `file` is the job's path (the base of relative URDF paths).
std::vector<jobs::JobIssue> issues_of_text(const std::string& text,
                                           const std::string& file = "test") {
  try {
    return jobs::validate(jobs::parse_json_text(text, file), file);
  } catch (const jobs::JobError& e) {
    return e.issues();
  }
}

std::string dump(const std::vector<jobs::JobIssue>& issues) {
  std::string s;
  for (const auto& i : issues) s += "  " + i.pointer + ": " + i.message + "\n";
  return s;
}

/// The job has exactly one issue, at `pointer`, whose message contains every one of `texts`.
void expect_one_issue(const json& job, const std::string& pointer,
                      std::initializer_list<const char*> texts) {
  const auto issues = jobs::validate(job);
  ASSERT_EQ(issues.size(), 1u) << dump(issues);
  EXPECT_EQ(issues[0].pointer, pointer);
  for (const char* t : texts)
    EXPECT_NE(issues[0].message.find(t), std::string::npos) << issues[0].message;
}

}  // namespace

TEST(JobValidate, EmptyJobIsValid) {
  EXPECT_TRUE(jobs::validate(json::object()).empty());
}

TEST(JobValidate, ALogScaledGainsBoxWidensToAnyPositiveBoundALinearOneStaysInItsRange) {
  // k_arm (log-scaled, default box [0.01, 1000]) takes any positive bounds and a fixed value
  // outside its default box; alpha (linear, [0.1, 1]) does not.
  const json wide = {
      {"controller",
       {{"parameters",
         {{"k_arm", {{"lower", 1e-4}, {"upper", 1e5}, {"value", 5e4}}}, {"k_x", 1200.0}}}}}};
  EXPECT_TRUE(jobs::validate(wide).empty()) << dump(jobs::validate(wide));
  const json zero = {{"controller", {{"parameters", {{"k_arm", {{"lower", 0.0}}}}}}}};
  expect_one_issue(zero, "/controller/parameters/k_arm/lower", {"must be finite and > 0"});
  const json fixed_alpha = {{"controller", {{"parameters", {{"alpha", 1.2}}}}}};
  EXPECT_EQ(jobs::validate(fixed_alpha).size(), 1u);
}

TEST(JobValidate, APidIntegralOrDerivativeGainIsSearchedInLogSpaceAndMayBeFixedAtZero) {
  // ki_arm and kd_arm: log-scaled boxes from a positive lower bound; 0 only as a fixed value
  // (the term switched off), never as the lower end of a log-scaled box.
  const json pd = {{"controller", {{"type", "pid"}, {"parameters", {{"ki_arm", 0.0}}}}}};
  EXPECT_TRUE(jobs::validate(pd).empty()) << dump(jobs::validate(pd));
  const json negative = {{"controller", {{"type", "pid"}, {"parameters", {{"kd_arm", -1.0}}}}}};
  expect_one_issue(negative, "/controller/parameters/kd_arm",
                   {"must be finite and >= 0", "[0, inf)"});
  const json box_from_zero = {
      {"controller", {{"type", "pid"}, {"parameters", {{"ki_arm", {{"lower", 0.0}}}}}}}};
  expect_one_issue(box_from_zero, "/controller/parameters/ki_arm/lower",
                   {"fix it at 0 with a plain number"});
  const json object_zero = {
      {"controller", {{"type", "pid"}, {"parameters", {{"kd_arm", {{"value", 0.0}}}}}}}};
  expect_one_issue(object_zero, "/controller/parameters/kd_arm/value",
                   {"fix it at 0 with a plain number"});
  const json linear_from_zero = {
      {"controller",
       {{"type", "pid"},
        {"parameters", {{"ki_arm", {{"lower", 0.0}, {"upper", 50.0}, {"log_scale", false}}}}}}}};
  EXPECT_TRUE(jobs::validate(linear_from_zero).empty()) << dump(jobs::validate(linear_from_zero));
}

TEST(JobValidate, ASchemaKeyIsAcceptedAndAnExperimentFileIsNamedAsSuch) {
  EXPECT_TRUE(jobs::validate(json{{"$schema", "./job.schema.json"}, {"name", "x"}}).empty());
  const auto issues = jobs::validate(
      json{{"experiment", "e"}, {"base_job", json::object()}, {"variants", json::array()}});
  ASSERT_EQ(issues.size(), 1u);  // one hint, not a list of unknown fields
  EXPECT_EQ(issues[0].pointer, "");
  EXPECT_NE(issues[0].message.find("tuner experiment"), std::string::npos) << issues[0].message;
}

TEST(JobValidate, BadJobCatalogueYieldsTheExpectedIssue) {
  const fs::path dir = kSource / "tests/jobs/bad";
  const json manifest = json::parse(read_text(dir / "expected.json"));
  ASSERT_GE(manifest.size(), 50u);
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name == "expected.json" || entry.path().extension() != ".json") continue;
    ++files;
    ASSERT_TRUE(manifest.contains(name)) << name << " has no entry in expected.json";
  }
  EXPECT_EQ(files, manifest.size()) << "expected.json lists files that do not exist";
  for (auto it = manifest.begin(); it != manifest.end(); ++it) {
    SCOPED_TRACE(it.key());
    const auto issues = issues_of_text(read_text(dir / it.key()));
    ASSERT_FALSE(issues.empty());
    const std::string pointer = (*it)["pointer"].get<std::string>();
    const std::string contains = (*it)["contains"].get<std::string>();
    bool found = false;
    for (const auto& i : issues) {
      if (i.pointer == pointer && i.message.find(contains) != std::string::npos) found = true;
    }
    EXPECT_TRUE(found) << "expected " << pointer << ": ..." << contains << "...; got\n"
                       << dump(issues);
  }
}

TEST(JobValidate, ReportsEveryProblemAtOnce) {
  const json job = {{"name", "../x"},
                    {"optimizers", {{{"type", "pso"}, {"population", 1}}}},
                    {"simulation", {{"dt", 0.001}, {"control_period", 0.0015}}}};
  const auto issues = jobs::validate(job);
  ASSERT_EQ(issues.size(), 3u) << dump(issues);
  std::set<std::string> pointers;
  for (const auto& i : issues) pointers.insert(i.pointer);
  EXPECT_EQ(pointers, (std::set<std::string>{"/name", "/optimizers/0/population",
                                             "/simulation/control_period"}));
}

TEST(JobValidate, ReportsEachUnknownFieldOfAnObject) {
  const json job = {{"optimizers", {{{"type", "pso"}, {"populaton", 5}, {"iteratons", 5}}}}};
  const auto issues = jobs::validate(job);
  ASSERT_EQ(issues.size(), 2u) << dump(issues);
  EXPECT_EQ(issues[0].pointer, "/optimizers/0/iteratons");
  EXPECT_NE(issues[0].message.find("did you mean \"iterations\"?"), std::string::npos);
  EXPECT_EQ(issues[1].pointer, "/optimizers/0/populaton");
}

TEST(JobValidate, NoProblemIsReportedTwice) {
  for (const json& job : {json{{"plant", "default"}}, json{{"plant", {{"presett", 1}}}},
                          json{{"seeds", {1, 1, 1}}}, json{{"controller", {{"type", 3}}}}}) {
    const auto issues = jobs::validate(job);
    std::set<std::string> seen;
    for (const auto& i : issues) {
      EXPECT_TRUE(seen.insert(i.pointer).second) << job.dump() << "\n" << dump(issues);
    }
  }
}

TEST(JobValidate, NonObjectsNeverThrow) {
  for (const json& job : {json(nullptr), json(1), json("x"), json::array(), json(true)}) {
    EXPECT_FALSE(jobs::validate(job).empty()) << job.dump();
  }
  // Wrong types everywhere: only reported, never a crash.
  const json job = {{"reference", {{"base", 1}, {"arm", {{"initial_guess", "x"}}}}},
                    {"controller", {{"parameters", {1, 2}}, {"tune", "k"}}},
                    {"scenarios", {1, {{"name", 1}, {"surface", 2}}}},
                    {"objective", {{"terms", {{{"metric", 1}, {"weight", "w"}}}}}},
                    {"optimizers", {{{"type", 1}}}},
                    {"simulation", {{"dt", "x"}}},
                    {"outputs", {{"dir", 1}}}};
  EXPECT_FALSE(jobs::validate(job).empty());
}

// jobs/paper holds experiment files (a base job plus variants), checked by
// tests/jobs/experiment_test.cpp: every variant's job is validated there.
TEST(JobValidate, ExampleAndBenchJobsAreValid) {
  size_t checked = 0;
  for (const char* sub : {"jobs/examples", "jobs/bench"}) {
    const fs::path dir = kSource / sub;
    if (!fs::exists(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().extension() != ".json") continue;
      const std::string text = read_text(entry.path());
      const auto issues = issues_of_text(text, entry.path().string());
      ++checked;
      EXPECT_TRUE(issues.empty()) << entry.path() << "\n" << dump(issues);
    }
  }
  EXPECT_GE(checked, 2u);
}

TEST(JobValidate, ClosestName) {
  EXPECT_EQ(jobs::edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(jobs::edit_distance("", "abc"), 3);
  EXPECT_EQ(jobs::closest_name("populaton", {"iterations", "population"}), "population");
  EXPECT_EQ(jobs::closest_name("zzz", {"population"}), "");
}

TEST(JobValidate, DuplicateKeysAndMalformedTextAreReported) {
  try {
    jobs::parse_json_text("{\"a\": {\"b\": 1, \"b\": 2}}", "f.json");
    FAIL() << "no JobError";
  } catch (const jobs::JobError& e) {
    ASSERT_EQ(e.issues().size(), 1u);
    EXPECT_EQ(e.issues()[0].pointer, "/a/b");
  }
  try {
    jobs::parse_json_text("{\"a\": [1, 2,", "f.json");
    FAIL() << "no JobError";
  } catch (const jobs::JobError& e) {
    ASSERT_EQ(e.issues().size(), 1u);
    EXPECT_NE(e.issues()[0].message.find("line 1"), std::string::npos) << e.issues()[0].message;
  }
}

TEST(JobValidate, ValidateFilesPrintsFilePointerMessage) {
  const fs::path dir = fs::path(TUNER_BINARY_DIR) / "test_jobs_tmp";
  fs::create_directories(dir);
  const fs::path good = kSource / "jobs/examples/robustness.json";
  const fs::path bad = kSource / "tests/jobs/bad/population_too_small.json";
  std::ostringstream err;
  EXPECT_EQ(jobs::validate_files({good.string()}, err), 0);
  EXPECT_EQ(err.str(), "");
  EXPECT_EQ(
      jobs::validate_files({good.string(), bad.string(), (dir / "missing.json").string()}, err), 2);
  EXPECT_NE(err.str().find(bad.string() + ": /optimizers/0/population: must be >= 2, got 1\n"),
            std::string::npos)
      << err.str();
  EXPECT_NE(err.str().find("missing.json: (document): cannot open"), std::string::npos)
      << err.str();
}

TEST(JobSchema, EmbeddedTextMatchesTheSourceFileAndEveryFieldIsDescribed) {
  EXPECT_EQ(jobs::schema_text(), read_text(kSource / "jobs/schema/job.schema.json"));
  const json& schema = jobs::schema_json();
  EXPECT_EQ(schema["$schema"], "http://json-schema.org/draft-07/schema#");
  const std::string docs = read_text(kSource / "docs/jobs.md");
  // Every property has a description (directly or on the definition it references), every
  // object forbids unknown fields, and every property name appears in docs/jobs.md.
  std::function<void(const json&, const std::string&)> walk = [&](const json& node,
                                                                  const std::string& where) {
    if (!node.is_object()) return;
    if (node.contains("properties")) {
      EXPECT_TRUE(node.contains("additionalProperties")) << where;
      for (auto it = node["properties"].begin(); it != node["properties"].end(); ++it) {
        const std::string w = where + "/" + it.key();
        bool described = it->contains("description");
        if (!described && it->contains("$ref")) {
          const std::string ref = (*it)["$ref"].get<std::string>().substr(1);
          described = schema.at(json::json_pointer(ref)).contains("description");
        }
        EXPECT_TRUE(described) << w << " has no description";
        EXPECT_NE(docs.find("`" + it.key() + "`"), std::string::npos)
            << w << " is not documented in docs/jobs.md";
        walk(*it, w);
      }
    }
    for (const char* k : {"items", "additionalProperties"}) {
      if (node.contains(k)) walk(node[k], where + "/" + k);
    }
  };
  walk(schema, "");
  for (auto it = schema["definitions"].begin(); it != schema["definitions"].end(); ++it) {
    walk(*it, "#/definitions/" + it.key());
  }
}
