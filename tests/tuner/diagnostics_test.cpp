// Deployability diagnostics (tuner/diagnostics.hpp): bound proximity in linear and log space,
// the flags' thresholds, per-channel actuator figures of a synthetic trace, and the diagnostics
// of a real tuning run.
#include "tuner/diagnostics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "short_problem.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"

namespace tuner {
namespace {

/// The diagnostics of the gains at x (tuned coordinates), scored on the problem's tuning
/// scenarios with draw 0 and no held-out scenarios.
Diagnostics diagnose_at(Evaluator& ev, const TuningProblem& p, const Eigen::VectorXd& x) {
  const controllers::Params params = ev.params_for(x);
  const auto tuning = ev.score(params, p.scenarios, 0, kFinalScoreBatch, nullptr);
  return diagnose(ev, x, params, tuning, {}, {}, 0, kFinalScoreBatch);
}

bool has_flag(const Diagnostics& d, const std::string& code) {
  return std::any_of(d.flags.begin(), d.flags.end(),
                     [&](const DiagnosticFlag& f) { return f.code == code; });
}

TEST(Diagnostics, BoundProximityIsMeasuredInLogSpaceForLogScaledParameters) {
  const Bounds b{Eigen::Vector2d(0.5, 1e-2), Eigen::Vector2d(1.0, 1e2), {false, true}};
  const DiagnosticThresholds th;  // 1 % of the range
  // Linear: 0.996 is 99.2 % of [0.5, 1] -> near; 0.99 is 98 % -> not.
  // Log: 97 of [1e-2, 1e2] sits at (log10 97 + 2) / 4 = 99.7 % -> near; 90 at 98.9 % and 50
  // at 92.5 % -> not (linearly, 90 would be at 90 %: near in neither).
  auto pos = parameter_positions(b, {"alpha", "k"}, Eigen::Vector2d(0.996, 97.0), th);
  EXPECT_TRUE(pos[0].near_bound);
  EXPECT_TRUE(pos[1].near_bound);
  EXPECT_NEAR(pos[1].position, (std::log10(97.0) + 2.0) / 4.0, 1e-12);
  EXPECT_FALSE(
      parameter_positions(b, {"alpha", "k"}, Eigen::Vector2d(0.7, 90.0), th)[1].near_bound);
  pos = parameter_positions(b, {"alpha", "k"}, Eigen::Vector2d(0.99, 50.0), th);
  EXPECT_FALSE(pos[0].near_bound);
  EXPECT_FALSE(pos[1].near_bound);
  // 0.4 % above the lower bound; log: 1 % of 4 decades is a factor 1.096 above 1e-2.
  pos = parameter_positions(b, {"alpha", "k"}, Eigen::Vector2d(0.502, 1.05e-2), th);
  EXPECT_TRUE(pos[0].near_bound);
  EXPECT_TRUE(pos[1].near_bound);
  EXPECT_FALSE(
      parameter_positions(b, {"alpha", "k"}, Eigen::Vector2d(0.7, 1.1e-2), th)[1].near_bound);
}

TEST(Diagnostics, FlagsFollowTheirThresholdsAndPassOnlyWithoutWarnings) {
  Diagnostics d;
  d.tuning_cost = 0.4;
  d.validation_cost = 0.59;
  d.heldout_ratio = d.validation_cost / d.tuning_cost;  // 1.475 <= 1.5
  d.default_tuning_cost = 0.8;
  d.default_validation_cost = 0.9;
  d.reference_tuning_cost = d.reference_validation_cost = 1.0;
  ScenarioDiagnostics s;
  s.scenario = "nominal";
  s.channels.push_back({"q1_dot", 0.05, 0.9, 10.0, 0.2});  // at both limits, not above
  d.scenarios.push_back(s);
  add_flags(&d);
  EXPECT_TRUE(d.flags.empty());
  EXPECT_TRUE(d.pass());

  Diagnostics bad = d;
  bad.flags.clear();
  bad.tuning_cost = 0.85;     // worse than the defaults (0.8)
  bad.validation_cost = 2.0;  // worse than the reference (1) and the defaults (0.9)
  bad.heldout_ratio = bad.validation_cost / bad.tuning_cost;
  bad.scenarios[0].channels[0].saturation_fraction = 0.06;
  bad.scenarios[0].channels[0].reversal_fraction = 0.95;
  bad.scenarios[0].not_excited.push_back({"lateral_rmse", 1e-18, 1e-4});
  add_flags(&bad);
  for (const char* code : {"heldout_ratio", "worse_than_defaults", "worse_than_reference",
                           "saturation", "reversal", "not_excited"})
    EXPECT_TRUE(has_flag(bad, code)) << code;
  EXPECT_FALSE(bad.pass());
  for (const auto& f : bad.flags) EXPECT_FALSE(f.advice.empty()) << f.code;
  const nlohmann::json j = bad.to_json();
  EXPECT_FALSE(j["pass"].get<bool>());
  EXPECT_EQ(j["flags"].size(), bad.flags.size());
}

TEST(Diagnostics, ChannelFiguresOfASyntheticTrace) {
  plant::ModelDescription desc = plant::default_description();
  desc.links[0].velocity_limit = 2.0;  // rad/s; the others have none
  const plant::Model model(desc);
  Trace tr;
  tr.nv = model.nv();
  tr.samples = 101;
  tr.t.resize(101);
  tr.tau_cmd.setZero(tr.nv, 101);
  tr.tau_applied.setZero(tr.nv, 101);
  tr.peak_speed.assign(static_cast<size_t>(tr.nv), 0.0);
  tr.peak_speed[2] = 3.0;   // joint 1 at 1.5 x its rated speed
  tr.peak_speed[0] = 50.0;  // wheel R fast, but it has no rated speed
  for (int k = 0; k <= 100; ++k) {
    tr.t[static_cast<size_t>(k)] = 0.01 * k;
    // Wheel R: a period-2 cycle between the limits, commanded at twice the limit.
    tr.tau_cmd(0, k) = k % 2 == 0 ? 20.0 : -20.0;
    tr.tau_applied(0, k) = k % 2 == 0 ? 10.0 : -10.0;
    // Joint 1: a smooth ramp from 0 to 2 N m.
    tr.tau_cmd(2, k) = tr.tau_applied(2, k) = 0.02 * k;
  }
  const auto ch = channel_diagnostics(tr, model);
  ASSERT_EQ(ch.size(), static_cast<size_t>(model.nv()));
  EXPECT_DOUBLE_EQ(ch[0].saturation_fraction, 1.0);
  EXPECT_DOUBLE_EQ(ch[0].peak_ratio, 2.0);
  EXPECT_DOUBLE_EQ(ch[0].reversal_fraction, 1.0);
  EXPECT_NEAR(ch[0].total_variation_per_s, 100 * 20.0 / 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(ch[2].reversal_fraction, 0.0);
  EXPECT_DOUBLE_EQ(ch[2].saturation_fraction, 0.0);
  EXPECT_NEAR(ch[2].peak_ratio, 2.0 / model.torque_limits()(2), 1e-12);
  EXPECT_NEAR(ch[2].total_variation_per_s, 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(ch[2].peak_velocity_ratio, 1.5);
  EXPECT_DOUBLE_EQ(ch[0].peak_velocity_ratio, 0.0);
}

// A random search of 8 evaluations (seed 1, run 1) from the defaults: its final diagnostics.
RunResult random_run(Evaluator& ev) {
  OptimizerSpec s;
  s.type = "random";
  s.options = {{"batch", 4}};
  return run_tuning(ev, s, 1, 1, 8);
}

TEST(Diagnostics, EveryRunCarriesThemAndTheDefaultsAreScoredWithTheFinalDraws) {
  TuningProblem p = short_problem();
  p.validation = p.scenarios;  // held out = tuning: the ratio is exactly 1
  Evaluator ev(p, 2);
  const RunResult r = random_run(ev);
  ASSERT_TRUE(r.diagnostics.has_value());
  const Diagnostics& d = *r.diagnostics;
  EXPECT_EQ(d.heldout_ratio, 1.0);
  EXPECT_EQ(d.tuning_cost, r.tuning_cost);
  // The defaults were the random search's first candidate, so the tuned gains cannot be worse.
  EXPECT_LE(d.tuning_cost, d.default_tuning_cost);
  double agg = 0.0;
  ev.score(ev.params_for(ev.initial_point()), p.scenarios, 1, kFinalScoreBatch, &agg);
  EXPECT_EQ(d.default_tuning_cost, agg);
  // The reference controller is scored with the same final draws as the tuned gains.
  double ref_agg = 0.0;
  const auto ref_scores = ev.score_reference(p.scenarios, 1, kFinalScoreBatch, &ref_agg);
  EXPECT_EQ(d.reference_tuning_cost, ref_agg);
  ASSERT_EQ(d.scenarios.size(), 2 * p.scenarios.size());
  for (size_t k = 0; k < d.scenarios.size(); ++k) {
    const auto& sc = d.scenarios[k];
    EXPECT_EQ(sc.channels.size(), static_cast<size_t>(ev.controller().num_channels()));
    // The reference's raw term values are the evaluator's normalisation values.
    ASSERT_EQ(sc.reference_terms.size(), p.objective.terms.size());
    for (size_t i = 0; i < p.objective.terms.size(); ++i)
      EXPECT_EQ(sc.reference_terms[i].reference, ev.reference_values()[k][i]);
    EXPECT_EQ(sc.reference_cost, ref_scores[k % p.scenarios.size()].cost);
  }
  EXPECT_EQ(d.reference_controller, "pid");
  EXPECT_EQ(r.to_json()["diagnostics"]["parameters"].size(), r.tuned_names.size());
}

TEST(Diagnostics, TheDelayMarginAndTheMovesAreTheScoresOfThoseGainsAndPlants) {
  // Raw costs (no normalisation), so that a second problem whose drives are late by
  // construction scores the same rollouts as score_late_drives(): exactly equal.
  TuningProblem p = short_problem();
  p.objective.normalise = false;
  for (Scenario& s : p.scenarios) s.actuation = plant::Actuation::typical();
  p.scenarios[1].own_drives = true;  // a margin case of the job's own: keeps its drives
  Evaluator ev(p, 2);
  const RunResult r = random_run(ev);
  ASSERT_TRUE(r.diagnostics.has_value());
  const Diagnostics& d = *r.diagnostics;

  TuningProblem late = p;
  late.scenarios[0].actuation.wheels.delay = 2;  // typical: 1 period
  late.scenarios[0].actuation.joints.delay = 2;
  Evaluator ev_late(late, 1);
  double agg = 0.0;
  const auto scores = ev_late.score(r.best_params, late.scenarios, 1, kFinalScoreBatch, &agg);
  EXPECT_EQ(d.late_drives_cost, agg);
  EXPECT_EQ(d.delay_margin_ratio, agg / d.tuning_cost);
  EXPECT_EQ(d.scenarios[0].late_drives_cost, scores[0].cost);
  EXPECT_NE(scores[0].cost, d.scenarios[0].cost);  // the delay changes the rollout
  EXPECT_TRUE(std::isnan(d.scenarios[1].late_drives_cost));
  EXPECT_EQ(scores[1].cost, d.scenarios[1].cost);  // its own drives: unchanged

  // Each move: x (1.1) up and x / 1.1 down for these log-scaled gains, inside their bounds.
  ASSERT_EQ(d.sensitivity.size(), r.best_x.size());
  for (int j = 0; j < r.best_x.size(); ++j) {
    const ParameterSensitivity& m = d.sensitivity[static_cast<size_t>(j)];
    EXPECT_EQ(m.name, r.tuned_names[static_cast<size_t>(j)]);
    ASSERT_TRUE(ev.bounds().is_log(j));
    const double up = std::min(r.best_x(j) * 1.1, ev.bounds().upper(j));
    const double down = std::max(r.best_x(j) / 1.1, ev.bounds().lower(j));
    EXPECT_EQ(m.value_up, up);
    EXPECT_EQ(m.value_down, down);
    Eigen::VectorXd x = r.best_x;
    x(j) = up;
    double cost_up = 0.0;
    ev.score(ev.params_for(x), p.scenarios, 1, kFinalScoreBatch, &cost_up);
    EXPECT_EQ(m.cost_up, cost_up) << m.name;
    x(j) = down;
    double cost_down = 0.0;
    ev.score(ev.params_for(x), p.scenarios, 1, kFinalScoreBatch, &cost_down);
    EXPECT_EQ(m.cost_down, cost_down) << m.name;
    EXPECT_EQ(m.ratio, std::max(cost_up, cost_down) / d.tuning_cost);
  }
}

TEST(Diagnostics, TheExcitationCheckIsTheScoreWithThatNoiseAddedToEveryAngle) {
  // An independent problem whose scenarios carry the excitation as their own noise (added in
  // quadrature to the noisy scenario's) scores the same rollouts: exactly equal (raw costs, so
  // that its normalisation, drawn on its own scenarios, does not differ).
  TuningProblem p = short_problem();
  p.objective.normalise = false;
  p.objective.saturation.weight = p.objective.reversal.weight = 0.0;  // error terms alone
  Evaluator ev(p, 2);
  const RunResult r = random_run(ev);
  ASSERT_TRUE(r.diagnostics.has_value());
  const Diagnostics& d = *r.diagnostics;
  const double e = d.thresholds.excitation;
  ASSERT_EQ(e, 1e-6);
  TuningProblem excited = p;
  for (Scenario& s : excited.scenarios) {
    s.noise.wheel_angle = std::hypot(s.noise.wheel_angle, e);
    s.noise.joint_angle = std::hypot(s.noise.joint_angle, e);
  }
  Evaluator ev_excited(excited, 1);
  double agg = 0.0;
  const auto scores = ev_excited.score(r.best_params, excited.scenarios, 1, kFinalScoreBatch, &agg);
  EXPECT_EQ(d.excited_cost, agg);
  EXPECT_NE(d.scenarios[0].excited_cost, d.scenarios[0].cost);  // the noise changes the rollout
  // Every term is an error term and no penalty is active, so the check's error terms are the
  // whole cost here.
  for (const ObjectiveTerm& t : p.objective.terms)
    ASSERT_NE(error_family(t.metric), ErrorFamily::kNone) << t.metric;
  ASSERT_EQ(
      p.objective.saturation.weight + p.objective.reversal.weight + p.objective.chattering.weight,
      0.0);
  double worst = 0.0;
  for (size_t s = 0; s < scores.size(); ++s) {
    EXPECT_EQ(d.scenarios[s].excited_cost, scores[s].cost) << s;
    EXPECT_EQ(d.scenarios[s].excitation_ratio, scores[s].cost / d.scenarios[s].cost) << s;
    worst = std::max(worst, scores[s].cost / d.scenarios[s].cost);
  }
  EXPECT_EQ(d.excitation_ratio, worst);
  EXPECT_TRUE(std::isnan(d.scenarios.back().excited_cost));  // held out: not excited
  EXPECT_THROW(ev.score_excited(r.best_params, 0.0, 1, kFinalScoreBatch, nullptr),
               std::invalid_argument);
}

TEST(Diagnostics, AnInstabilityThatRoundOffAloneDoesNotRevealIsFoundByTheExcitation) {
  // The arm holds a point with the base at rest, an exact nominal model and ideal sensors, under
  // a computed-torque PD (nominal feedforward): without noise nothing but round-off moves it.
  // With the joint drives 3 periods late, kd_arm = 10.6 is stable and 10.8 just unstable (its
  // noise-free error, grown from round-off, is still ~1e-11 rad after 2 s). The costs are
  // floored at 1e-4 rad, so a stable loop's response to the 1e-6 rad excitation does not count;
  // the torque-variation term, which the excitation raises in the stable loop too, is not
  // compared.
  TuningProblem p;
  p.controller_type = "pid";
  p.controller_settings.pid_feedforward = controllers::Feedforward::kNominal;
  p.tuned = {"kp_arm", "kd_arm"};
  p.reference.base.kind = plant::BaseReference::Kind::kHold;
  p.objective.terms = {{"joint_rmse", 1.0}, {"chattering", 1.0}};
  p.simulation.duration = 2.0;
  Scenario late;
  late.name = "late_joints";
  late.actuation.joints.delay = 3;
  p.scenarios = {late};
  Evaluator ev(p, 1);
  const Diagnostics stable = diagnose_at(ev, p, Eigen::Vector2d(100.0, 10.6));
  const Diagnostics unstable = diagnose_at(ev, p, Eigen::Vector2d(100.0, 10.8));
  // Without the excitation the two costs are the same floor; with it only the unstable one rises.
  EXPECT_EQ(stable.tuning_cost, unstable.tuning_cost);
  EXPECT_EQ(stable.excitation_ratio, 1.0);
  EXPECT_GT(stable.scenarios[0].excited_cost, 2.0 * stable.scenarios[0].cost);  // torque term
  EXPECT_FALSE(has_flag(stable, "unstable"));
  EXPECT_GT(unstable.excitation_ratio, 10.0);
  ASSERT_TRUE(has_flag(unstable, "unstable"));
  // The only warning that tells the two apart.
  auto warnings = [](const Diagnostics& d) {
    std::vector<std::string> codes;
    for (const auto& f : d.flags)
      if (f.severity == "warning") codes.push_back(f.code);
    return codes;
  };
  std::vector<std::string> expected = warnings(stable);
  expected.push_back("unstable");
  std::vector<std::string> got = warnings(unstable);
  std::sort(expected.begin(), expected.end());
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, expected);
  for (const auto& f : unstable.flags) {
    if (f.code == "unstable") {
      EXPECT_NE(f.message.find("late_joints"), std::string::npos) << f.message;
    }
  }
}

TEST(Diagnostics, AParameterAtTheEndOfWhatTheControllerAcceptsIsNotToldToWidenItsBound) {
  // alpha (linear, accepted in [0.1, 1]) at 1; k_arm (log-scaled, any value > 0) near the
  // upper end of its default box [0.01, 1000].
  TuningProblem p = short_problem();
  p.tuned = {"alpha", "k_arm"};
  Evaluator ev(p, 1);
  const Diagnostics d = diagnose_at(ev, p, Eigen::Vector2d(1.0, 999.0));
  ASSERT_EQ(d.parameters.size(), 2u);
  EXPECT_TRUE(d.parameters[0].near_bound);
  EXPECT_TRUE(d.parameters[0].at_admissible_limit);
  EXPECT_TRUE(d.parameters[1].near_bound);
  EXPECT_FALSE(d.parameters[1].at_admissible_limit);
  EXPECT_TRUE(std::isnan(d.sensitivity[0].cost_up));  // alpha cannot move above 1
  EXPECT_EQ(d.sensitivity[0].value_up, 1.0);
  int seen = 0;
  for (const auto& f : d.flags) {
    if (f.code != "near_bound") continue;
    ++seen;
    const bool alpha = f.message.rfind("alpha", 0) == 0;
    EXPECT_EQ(f.advice.find("widen the bound") == std::string::npos, alpha) << f.advice;
  }
  EXPECT_EQ(seen, 2);
}

TEST(Diagnostics, AGainThatMayBeZeroAtTheBottomOfItsBoxIsToldHowToSwitchItsTermOff) {
  // PID kd_arm (log-scaled, 0 accepted) at the lower end of its default box [0.001, 1000];
  // kp_arm (log-scaled, 0 not accepted) at the lower end of [0.01, 1e4].
  TuningProblem p = short_problem();
  p.controller_type = "pid";
  p.tuned = {"kd_arm", "kp_arm"};
  Evaluator ev(p, 1);
  const Diagnostics d = diagnose_at(ev, p, Eigen::Vector2d(0.001, 0.01));
  ASSERT_EQ(d.parameters.size(), 2u);
  EXPECT_TRUE(d.parameters[0].near_bound);
  EXPECT_TRUE(d.parameters[0].zero_allowed);
  EXPECT_FALSE(d.parameters[0].at_admissible_limit);
  EXPECT_TRUE(d.parameters[1].near_bound);
  EXPECT_FALSE(d.parameters[1].zero_allowed);
  int seen = 0;
  for (const auto& f : d.flags) {
    if (f.code != "near_bound") continue;
    ++seen;
    const bool kd = f.message.rfind("kd_arm", 0) == 0;
    EXPECT_EQ(f.advice.find("fix kd_arm at 0") != std::string::npos, kd) << f.advice;
    EXPECT_EQ(f.advice.find("widen the bound of kp_arm") != std::string::npos, !kd) << f.advice;
  }
  EXPECT_EQ(seen, 2);
  // Searched linearly from 0 (the job's override), kd_arm at 0 is at the end of what the
  // controller accepts: not told to widen its lower bound.
  p.bounds = {{"kd_arm", 0.0, 1000.0, false}};
  Evaluator linear(p, 1);
  const Diagnostics d0 = diagnose_at(linear, p, Eigen::Vector2d(0.0, 0.01));
  EXPECT_TRUE(d0.parameters[0].near_bound);
  EXPECT_TRUE(d0.parameters[0].at_admissible_limit);
  EXPECT_FALSE(d0.parameters[1].at_admissible_limit);
}

TEST(Diagnostics, ALateDriveWarnsAboveItsRatioAndASensitiveParameterInforms) {
  Diagnostics d;
  d.tuning_cost = 0.4;
  d.default_tuning_cost = 0.8;
  d.late_drives_cost = 0.8;
  d.delay_margin_ratio = 2.0;  // at the limit: no flag
  ParameterSensitivity m;
  m.name = "alpha";
  m.value_down = 0.5;
  m.value_up = 0.6;
  m.cost_down = 40.0;
  m.cost_up = 0.41;
  m.ratio = 100.0;
  d.sensitivity.push_back(m);
  ScenarioDiagnostics s;
  s.scenario = "nominal";
  s.cost = 0.4;
  s.late_drives_cost = 0.8;
  d.scenarios.push_back(s);
  add_flags(&d);
  EXPECT_FALSE(has_flag(d, "delay_margin"));
  ASSERT_TRUE(has_flag(d, "sensitive"));
  EXPECT_TRUE(d.pass());  // information only
  for (const auto& f : d.flags)
    if (f.code == "sensitive") {
      EXPECT_EQ(f.severity, "info");
      EXPECT_NE(f.message.find("down (to 0.5)"), std::string::npos) << f.message;
    }

  Diagnostics late = d;
  late.flags.clear();
  late.late_drives_cost = 0.81;
  late.delay_margin_ratio = 0.81 / 0.4;
  late.scenarios[0].late_drives_cost = 0.81;
  add_flags(&late);
  EXPECT_TRUE(has_flag(late, "delay_margin"));
  EXPECT_FALSE(late.pass());

  Diagnostics stopped = d;  // a late rollout that stops early is named
  stopped.flags.clear();
  stopped.late_drives_cost = 150.0;
  stopped.delay_margin_ratio = 150.0 / 0.4;
  stopped.scenarios[0].late_drives_completed = false;
  add_flags(&stopped);
  bool named = false;
  for (const auto& f : stopped.flags)
    if (f.code == "delay_margin") named = f.message.find("nominal stopped early") != f.message.npos;
  EXPECT_TRUE(named);

  Diagnostics excited = d;  // the excitation check: strictly above its ratio
  excited.flags.clear();
  excited.scenarios[0].excited_cost = 0.8;
  excited.scenarios[0].excitation_ratio = excited.excitation_ratio = 2.0;
  add_flags(&excited);
  EXPECT_FALSE(has_flag(excited, "unstable"));
  excited.flags.clear();
  excited.scenarios[0].excited_cost = 0.81;
  excited.scenarios[0].excitation_ratio = excited.excitation_ratio = 0.81 / 0.4;
  add_flags(&excited);
  EXPECT_TRUE(has_flag(excited, "unstable"));
  EXPECT_FALSE(excited.pass());
  excited.flags.clear();  // without per-scenario figures the flag still stands
  excited.scenarios.clear();
  add_flags(&excited);
  EXPECT_TRUE(has_flag(excited, "unstable"));
}

}  // namespace
}  // namespace tuner
