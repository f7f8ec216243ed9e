// jobs::parse / resolved_json / job_hash.
#include "jobs/job_spec.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "json_file.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

using jobs_test::kSource;
using jobs_test::read_json;

TEST(JobSpec, EmptyJobGetsEveryDefault) {
  const jobs::JobSpec spec = jobs::parse(json::object());
  EXPECT_EQ(spec.name, "job");
  EXPECT_EQ(spec.controller.type, "fosmc");
  EXPECT_FALSE(spec.controller.parameters.empty());
  EXPECT_EQ(spec.controller.tune().size(), spec.controller.parameters.size());
  ASSERT_EQ(spec.scenarios.size(), 1u);
  EXPECT_EQ(spec.scenarios[0].name, "nominal");
  EXPECT_FALSE(spec.scenarios[0].environment.has_wind);
  ASSERT_EQ(spec.optimizers.size(), 1u);
  EXPECT_EQ(spec.optimizers[0].type, "pso");
  EXPECT_EQ(spec.optimizers[0].population, 100);
  EXPECT_EQ(spec.optimizers[0].iterations, 200);
  EXPECT_EQ(spec.optimizers[0].options["inertia_form"], "seed_eq9");
  EXPECT_EQ(spec.budget.evaluations, 20000);
  EXPECT_EQ(spec.seeds, std::vector<std::uint64_t>{1});
  EXPECT_DOUBLE_EQ(spec.reference.base.speed, 0.5);
  EXPECT_EQ(spec.simulation.substeps(), 1);
  ASSERT_EQ(spec.objective.terms.size(), 2u);
  EXPECT_EQ(spec.objective.terms[0].metric, "joint_rmse");
  EXPECT_EQ(spec.objective.reference_controller.type, "pid");
  EXPECT_EQ(spec.objective.reference_controller.tune().size(), 0u);
  EXPECT_EQ(spec.outputs.dir, "runs");
}

TEST(JobSpec, OverridesAndFixedParameters) {
  const json job = {
      {"controller",
       {{"type", "fosmc"},
        {"parameters",
         {{"alpha", 0.9}, {"k_arm", {{"lower", 10}, {"upper", 500}, {"value", 50}}}}}}},
      {"scenarios",
       {{{"name", "wind"}, {"wind", {{"speed", 3}}}},
        {{"name", "run"}, {"surface", "seed"}, {"payload", json::object()}}}},
      {"simulation", {{"dt", 0.0005}, {"control_period", 0.002}}},
      {"optimizers", {{{"type", "nlopt"}, {"algorithm", "LN_BOBYQA"}}}}};
  const jobs::JobSpec spec = jobs::parse(job);
  const auto& params = spec.controller.parameters;
  auto find = [&](const std::string& n) {
    for (const auto& p : params) {
      if (p.name == n) return p;
    }
    ADD_FAILURE() << n;
    return jobs::ParameterSpec{};
  };
  EXPECT_FALSE(find("alpha").tuned);
  EXPECT_DOUBLE_EQ(find("alpha").value, 0.9);
  EXPECT_TRUE(find("k_arm").tuned);
  EXPECT_DOUBLE_EQ(find("k_arm").lower, 10);
  EXPECT_DOUBLE_EQ(find("k_arm").value, 50);
  EXPECT_EQ(spec.simulation.substeps(), 4);
  EXPECT_TRUE(spec.scenarios[0].environment.has_wind);
  EXPECT_DOUBLE_EQ(spec.scenarios[0].environment.wind.mean_speed, 3.0);
  EXPECT_TRUE(spec.scenarios[1].environment.has_surface);
  EXPECT_EQ(spec.scenarios[1].environment.surface.surfaces.size(), 3u);
  EXPECT_TRUE(spec.scenarios[1].has_payload);
  EXPECT_DOUBLE_EQ(spec.scenarios[1].payload.mass, 0.3);
  EXPECT_EQ(spec.optimizers[0].name, "LN_BOBYQA");
  EXPECT_EQ(spec.optimizers[0].algorithm, "LN_BOBYQA");
}

TEST(JobSpec, ParseThrowsJobErrorWithEveryIssue) {
  try {
    jobs::parse(json{{"seeds", {1, 1}}, {"threads", -1}}, "job.json");
    FAIL();
  } catch (const jobs::JobError& e) {
    EXPECT_EQ(e.issues().size(), 2u);
    EXPECT_EQ(e.file(), "job.json");
    EXPECT_NE(std::string(e.what()).find("job.json: /threads: must be >= 0"), std::string::npos)
        << e.what();
  }
}

TEST(JobSpec, ResolvedJsonValidatesRoundTripsAndHashesStably) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(kSource / "jobs/examples")) {
    if (e.path().extension() == ".json") files.push_back(e.path());
  }
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    const json job = read_json(f);
    if (!jobs::validate(job, f.string()).empty()) continue;  // reported by the validation test
    const jobs::JobSpec spec = jobs::parse(job, f.string());
    const json resolved = jobs::resolved_json(spec);
    const auto issues = jobs::validate(resolved);
    for (const auto& i : issues) ADD_FAILURE() << i.pointer << ": " << i.message;
    const jobs::JobSpec again = jobs::parse(resolved);
    json a = jobs::resolved_json(again), b = resolved;
    // The plant section goes through plant::description_to_json, whose mount rpy may move by
    // an ulp on the first round trip (rotation matrix -> rpy); compare it with a tolerance.
    const json pa = a["plant"]["arm"]["mount"]["rpy"], pb = b["plant"]["arm"]["mount"]["rpy"];
    for (size_t i = 0; i < pb.size(); ++i) {
      EXPECT_NEAR(pa[i].get<double>(), pb[i].get<double>(), 1e-12);
    }
    a["plant"]["arm"]["mount"].erase("rpy");
    b["plant"]["arm"]["mount"].erase("rpy");
    EXPECT_EQ(a, b);
    // From the first round trip on, the resolved job is a fixed point: same hash.
    const jobs::JobSpec third = jobs::parse(jobs::resolved_json(again));
    EXPECT_EQ(jobs::job_hash(third), jobs::job_hash(again));
    EXPECT_EQ(jobs::job_hash(jobs::parse(job, f.string())), jobs::job_hash(spec));
    EXPECT_EQ(jobs::job_hash(spec).size(), 16u);
  }
  // The hash sees every field; defaults written out or left implicit hash the same.
  const std::string h0 = jobs::job_hash(jobs::parse(json::object()));
  EXPECT_EQ(h0, jobs::job_hash(jobs::parse(json{{"seeds", {1}}, {"threads", 0}})));
  EXPECT_NE(h0, jobs::job_hash(jobs::parse(json{{"seeds", {2}}})));
}

TEST(JobSpec, ResolvedJobOfAControllerWithoutParametersValidates) {
  // Found by fuzz.job_validate: an empty "tune" list was written out.
  for (const char* type : {"none", "constant"}) {
    const jobs::JobSpec spec = jobs::parse(json{{"controller", {{"type", type}}}});
    EXPECT_TRUE(spec.controller.parameters.empty()) << type;
    EXPECT_TRUE(jobs::validate(jobs::resolved_json(spec)).empty()) << type;
  }
  // A PID's integral gain fixed at 0 (a PD) is written out as a job that validates.
  const jobs::JobSpec pd =
      jobs::parse(json{{"controller", {{"type", "pid"}, {"parameters", {{"ki_arm", 0.0}}}}}});
  const json pd_resolved = jobs::resolved_json(pd);
  const auto pd_issues = jobs::validate(pd_resolved);
  for (const auto& i : pd_issues) ADD_FAILURE() << i.pointer << ": " << i.message;
  EXPECT_EQ(pd_resolved["controller"]["parameters"]["ki_arm"]["value"], 0.0);
  EXPECT_EQ(jobs::job_hash(jobs::parse(pd_resolved)),
            jobs::job_hash(jobs::parse(jobs::resolved_json(jobs::parse(pd_resolved)))));
  // A control period above the default duration is reported, not written out as invalid.
  EXPECT_FALSE(
      jobs::validate(json{{"simulation", {{"dt", 0.002}, {"control_period", 5.0}}}}).empty());
}

TEST(JobSpec, ControllerSettingsFromJson) {
  const json s = {{"rbf", {{"hidden", 7}}},
                  {"surface", "seed"},
                  {"switching", "sat"},
                  {"fractional", {{"method", "oustaloup"}, {"order", 4}}},
                  {"feedforward", "nominal"}};
  const auto cs = jobs::controller_settings(s, 0.002);
  EXPECT_TRUE(cs.rbf.enabled);
  EXPECT_EQ(cs.rbf.hidden, 7);
  EXPECT_EQ(cs.surface, controllers::SlidingSurface::kSeed);
  EXPECT_EQ(cs.switching, controllers::SwitchingFunction::kSat);
  EXPECT_EQ(cs.fractional.method, controllers::FractionalSettings::Oustaloup);
  EXPECT_EQ(cs.fractional.oustaloup_order, 4);
  EXPECT_EQ(cs.pid_feedforward, controllers::Feedforward::kNominal);
  EXPECT_DOUBLE_EQ(cs.control_period, 0.002);
}

TEST(JobSpec, PredictiveControllerSettingsAndParameters) {
  const json s = {{"mpc", {{"horizon", 12}, {"step", 0.05}, {"gauss_newton_iterations", 3}}},
                  {"aukf", {{"adaptive", false}, {"forgetting", 0.9}, {"joint_rate_noise", 0.02}}}};
  const auto cs = jobs::controller_settings(s, 0.001);
  EXPECT_EQ(cs.mpc.horizon, 12);
  EXPECT_DOUBLE_EQ(cs.mpc.step, 0.05);
  EXPECT_EQ(cs.mpc.gauss_newton_iterations, 3);
  EXPECT_EQ(cs.mpc.qp_max_iterations, controllers::MpcSettings{}.qp_max_iterations);
  EXPECT_FALSE(cs.aukf.adaptive);
  EXPECT_DOUBLE_EQ(cs.aukf.forgetting, 0.9);
  EXPECT_DOUBLE_EQ(cs.aukf.joint_rate_noise, 0.02);
  // Both types are usable from a job: settings, parameter overrides and tune lists validate.
  for (const char* type : {"mpc_smc", "aukf_nmpc"}) {
    const json job = {{"controller",
                       {{"type", type},
                        {"settings", s},
                        {"tune", {type == std::string("mpc_smc") ? "mpc_r_arm" : "nmpc_r_arm"}}}}};
    EXPECT_TRUE(jobs::validate(job).empty()) << type;
    const jobs::JobSpec spec = jobs::parse(job, "job.json");
    EXPECT_EQ(spec.controller.type, type);
  }
}
