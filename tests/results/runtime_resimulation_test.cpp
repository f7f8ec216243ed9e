// The exported gains, loaded by the runtime library (controllers/runtime.hpp),
// reproduce the tuned run. A quickstart-like problem (RBF-FOSMC, five tuned gains, nominal and
// 300 g payload tuning scenarios plus a held-out wind scenario) is tuned in-process with a tiny
// PSO budget; sensor noise on the payload scenario and random gusts on the held-out one make
// the scenario draws matter. The record (result.json content, through a JSON text round trip)
// gives the gain file (gains.json, likewise); then for every tuning and held-out scenario:
//   1. a rollout with the runtime's controller and params under the final-scoring draws gives
//      metrics EQUAL to the record's (double gains; tolerance 0: the same arithmetic);
//   2. replaying that rollout's measurements and references through RuntimeController::step
//      gives every commanded torque of the trace bit for bit (the robot-loop API is the
//      controller that ran);
//   3. float32 gains: every metric within kFloat32RelativeTolerance (docs/controllers.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "common/random.hpp"
#include "controllers/runtime.hpp"
#include "plant/disturbance.hpp"
#include "plant/model_json.hpp"
#include "results/export.hpp"
#include "results/record.hpp"
#include "tuner/campaign.hpp"
#include "tuner/rollout.hpp"

namespace results {
namespace {

using nlohmann::json;

// Deviation allowed for the metrics of float32-rounded gains: |float - double| <= tol |double|
// + floor. Rounding a gain to float changes it by <= 2^-24 relative (6e-8); measured here, the
// worst relative deviation of any metric above kFloat32ReportFloor is 4.0e-7 and 5.7e-7 (the
// two tests; printed; docs/controllers.md "Runtime library"). 1e-5 keeps a margin of 17.
// Metrics quantised to the control period (rise/settling time) could jump by one period for
// other gains; they do not here.
constexpr double kFloat32RelativeTolerance = 1e-5;
constexpr double kFloat32AbsoluteFloor = 1e-12;  // metric units (m, rad, N^2 m^2 s, ...)
// Metrics below this magnitude are numerical zeros (e.g. the lateral error of a straight line
// with a symmetric robot, ~1e-17 m): left out of the reported relative deviation.
constexpr double kFloat32ReportFloor = 1e-9;

tuner::TuningProblem quickstart_like(const json& settings) {
  tuner::TuningProblem pb;
  pb.controller_type = "fosmc";
  pb.controller_settings =
      controllers::parse_controller_settings(settings, pb.simulation.control_period);
  pb.tuned = {"alpha", "lambda_arm", "k_arm", "lambda_wheel", "k_wheel"};
  tuner::Scenario nominal;
  nominal.name = "nominal";
  tuner::Scenario payload;
  payload.name = "payload";
  payload.payload_mass = 0.3;
  payload.noise.joint_angle = 1e-4;
  payload.noise.wheel_rate = 1e-3;
  pb.scenarios = {nominal, payload};
  tuner::Scenario wind;
  wind.name = "wind";
  wind.env.has_wind = true;
  wind.env.wind.mean_speed = 5.0;
  wind.env.wind.profile = plant::Wind::Profile::kRandom;
  wind.env.wind.gust_amplitude = 1.0;
  pb.validation = {wind};
  pb.job_seed = 7;
  return pb;
}

struct Tuned {
  json record;  // result.json content
  json gains;   // gains.json content
};

Tuned tune(const tuner::TuningProblem& pb) {
  tuner::Evaluator ev(pb, 2);
  tuner::OptimizerSpec pso;
  pso.options = {{"population", 4}};
  std::vector<tuner::RunResult> runs = {tuner::run_tuning(ev, pso, 3, 0, 8)};
  const json record = campaign_record(
      {{"name", "runtime-test"}},
      {{"name", "runtime-test"}, {"plant", plant::description_to_json(pb.plant)}}, Provenance{},
      runs, {{"controller", controller_json(ev.controller())}, {"failure_penalty", 100.0}});
  const json on_disk = json::parse(record.dump(2));
  return {on_disk, json::parse(gain_json(gain_set_from_record(on_disk)).dump(2))};
}

double metric(const json& metrics, const std::string& name) {
  const json& v = metrics.at(name);
  return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
}

// Replays a recorded rollout through the runtime's step(): the measurement is the recorded true
// state plus the scenario's sensor noise drawn as the rollout draws it, the references those of
// the prepared reference. Returns the number of samples whose torque differs.
int replay_mismatches(controllers::RuntimeController& rt, const tuner::Trace& tr,
                      const tuner::Scenario& scenario, const tuner::PreparedReference& ref) {
  const plant::Model& m = rt.controller().nominal_model();
  controllers::Measurement x = controllers::Measurement::zeros(m);
  controllers::Reference r = controllers::Reference::zeros(m);
  common::Rng rng(scenario.noise_seed);
  double arm_q[plant::kMaxArmLinks], arm_qd[plant::kMaxArmLinks], arm_qdd[plant::kMaxArmLinks];
  int mismatches = 0;
  for (int k = 0; k < tr.samples; ++k) {
    x.t = tr.t[static_cast<size_t>(k)];
    x.q = tr.q.col(k);
    x.eta = tr.eta.col(k);
    if (scenario.noise.any()) plant::add_sensor_noise(m, scenario.noise, rng, x.q, x.eta);
    if (k == 0) rt.reset(x);
    r.base = ref.base.sample(x.t);
    ref.arm_joints.sample(x.t, arm_q, arm_qd, arm_qdd);
    for (int j = 0; j < m.num_links(); ++j) {
      r.arm_q(j) = arm_q[j];
      r.arm_qd(j) = arm_qd[j];
      r.arm_qdd(j) = arm_qdd[j];
    }
    const plant::VecV& tau = rt.step(x, r);
    for (int i = 0; i < m.nv(); ++i) mismatches += tau(i) != tr.tau_cmd(i, k);
  }
  return mismatches;
}

void check_resimulation(const json& settings) {
  const tuner::TuningProblem pb = quickstart_like(settings);
  const Tuned t = tune(pb);
  const plant::Model nominal(pb.plant);
  controllers::RuntimeController rt = controllers::RuntimeController::from_json(t.gains, nominal);
  const controllers::RuntimeController rt32 = controllers::RuntimeController::from_json(
      t.gains, nominal, controllers::GainPrecision::kFloat32);
  const tuner::PreparedReference ref =
      tuner::prepare_reference(nominal, pb.reference, pb.simulation);
  const json& run = t.record["runs"][0];
  const std::uint64_t run_index = 0;
  double worst_float32 = 0.0;
  std::string worst_what;
  for (int held = 0; held < 2; ++held) {
    const auto& list = held ? pb.validation : pb.scenarios;
    const json& scores = run[held ? "validation" : "tuning"];
    ASSERT_EQ(scores.size(), list.size());
    for (size_t s = 0; s < list.size(); ++s) {
      SCOPED_TRACE(list[s].name);
      const tuner::Scenario d =
          tuner::scenario_with_draws(list[s], pb.job_seed, run_index, tuner::kFinalScoreBatch, s);
      const plant::Model truth = tuner::scenario_plant(nominal, d);
      tuner::Trace trace;
      const tuner::RolloutResult r = tuner::rollout_prepared(truth, rt.controller(), rt.params(), d,
                                                             ref, pb.simulation, &trace);
      const tuner::RolloutResult r32 = tuner::rollout_prepared(
          truth, rt32.controller(), rt32.params(), d, ref, pb.simulation, nullptr);
      const json& expected = scores[s]["metrics"];
      EXPECT_EQ(scores[s]["scenario"], list[s].name);
      EXPECT_EQ(tuner::to_string(r.reason), scores[s]["stop_reason"]) << r.message;
      EXPECT_EQ(r.stop_time, scores[s]["stop_time_s"].get<double>());
      EXPECT_EQ(r32.reason, r.reason) << r32.message;
      const auto got = r.metrics.to_map(), got32 = r32.metrics.to_map();
      ASSERT_EQ(expected.size(), got.size());
      for (size_t i = 0; i < got.size(); ++i) {
        const auto& [name, value] = got[i];
        const double want = metric(expected, name);
        if (std::isnan(want) || !std::isfinite(value)) {  // null in result.json
          EXPECT_FALSE(std::isfinite(value)) << name;
          EXPECT_FALSE(std::isfinite(got32[i].second)) << name;
          continue;
        }
        EXPECT_EQ(value, want) << name;  // double gains: exactly the tuned run
        const double dev = std::abs(got32[i].second - want);
        EXPECT_LE(dev, kFloat32RelativeTolerance * std::abs(want) + kFloat32AbsoluteFloor)
            << name << ": float32 " << got32[i].second << " vs " << want;
        if (std::abs(want) > kFloat32ReportFloor && dev / std::abs(want) > worst_float32) {
          worst_float32 = dev / std::abs(want);
          worst_what = list[s].name + "/" + name;
        }
      }
      EXPECT_EQ(replay_mismatches(rt, trace, d, ref), 0);
    }
  }
  // Reported for docs/controllers.md (measured, not asserted beyond the tolerance above).
  std::printf("[ measured ] float32 gains: worst relative metric deviation %.3g (%s)\n",
              worst_float32, worst_what.c_str());
}

TEST(RuntimeResimulation, ExportedGainsReproduceEveryScenarioOfTheTunedRun) {
  check_resimulation({{"rbf", true}});
}

TEST(RuntimeResimulation, StructureSettingsTravelInTheGainFile) {
  // Non-default structure: sat switching, a GL short-memory operator, the error-and-rate
  // network input. The gain file must carry all of it for the metrics to match.
  check_resimulation({{"rbf", {{"input", "error_and_rate"}, {"hidden", 3}}},
                      {"switching", "sat"},
                      {"fractional", {{"method", "grunwald_letnikov"}, {"memory_length", 200}}}});
}

}  // namespace
}  // namespace results
