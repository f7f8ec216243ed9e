// Closed-loop rollouts: tracking of the default reference by every controller, RBF-FOSMC vs
// FOSMC under an unknown payload, determinism, early stop on divergence, seeded noise, and the
// RBF least-squares records.
#include "tuner/rollout.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "controllers/controller.hpp"
#include "plant/model.hpp"

namespace {

using controllers::ControllerSettings;
using controllers::make_controller;

// Tracking bounds on the nominal plant, 2 s of the default reference (straight line at
// 0.5 m/s from rest, arm holding a point). The base starts at rest, so its along-track error
// during the speed step dominates base_rmse.
constexpr double kModelBasedJointRmse = 1e-4;   // rad: fosmc, rbf_fosmc, smc, ct_pd, ndobc
constexpr double kPidJointRmse = 1e-2;          // rad: pid, fuzzy_pid (gravity feedforward only)
constexpr double kEeRmseBound = 5e-3;           // m, end effector in {0}
constexpr double kBaseRmseBound = 0.03;         // m, |p - p_ref|
constexpr double kLateralRmseBound = 2e-3;      // m
constexpr double kSeedPayload = 0.3;            // kg, seed section 4.2
constexpr double kNominalResidualBound = 0.05;  // N m, see RbfRecords test

const plant::Model& nominal() {
  static const plant::Model m(plant::default_description());
  return m;
}

tuner::RolloutResult run(const std::string& type, const ControllerSettings& cs = {},
                         const tuner::Scenario& sc = {}, tuner::Trace* trace = nullptr,
                         const controllers::Params* params = nullptr) {
  const auto c = make_controller(type, nominal(), cs);
  const controllers::Params p = params ? *params : c->default_params();
  return tuner::rollout(nominal(), *c, p, sc, tuner::default_reference(),
                        tuner::SimulationSettings{}, trace);
}

// Bitwise equality of the recorded samples (columns from trace.samples on are not defined).
bool traces_identical(const tuner::Trace& a, const tuner::Trace& b) {
  auto same = [&](const tuner::TraceRows& x, const tuner::TraceRows& y) {  // row-major
    if (x.rows() != y.rows() || x.cols() != y.cols() || (x.rows() > 0 && x.cols() < a.samples))
      return false;
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      if (std::memcmp(x.row(r).data(), y.row(r).data(), sizeof(double) * a.samples) != 0)
        return false;
    }
    return true;
  };
  auto first = [&](const std::vector<double>& v) {
    return std::vector<double>(v.begin(), v.begin() + std::min<long>(a.samples, v.size()));
  };
  return a.samples == b.samples && first(a.t) == first(b.t) && same(a.q, b.q) &&
         same(a.eta, b.eta) && same(a.tau_cmd, b.tau_cmd) && same(a.tau_applied, b.tau_applied) &&
         same(a.error, b.error) && a.lateral == b.lateral && first(a.ee_error) == first(b.ee_error);
}

void same_result(const tuner::RolloutResult& a, const tuner::RolloutResult& b) {
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_EQ(a.message, b.message);
  EXPECT_EQ(a.stop_time, b.stop_time);
  EXPECT_EQ(a.samples, b.samples);
  const auto ma = a.metrics.to_map(), mb = b.metrics.to_map();
  for (size_t i = 0; i < ma.size(); ++i) {
    if (std::isnan(ma[i].second) && std::isnan(mb[i].second)) continue;
    EXPECT_EQ(ma[i].second, mb[i].second) << ma[i].first;
  }
}

class ControllerTrackingTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ControllerTrackingTest, DefaultsTrackDefaultReferenceOnNominalPlant) {
  ControllerSettings cs;
  std::string type = GetParam();
  if (type == "rbf_fosmc") {
    type = "fosmc";
    cs.rbf.enabled = true;
  }
  const tuner::RolloutResult r = run(type, cs);
  const auto& m = r.metrics;
  RecordProperty("metrics", tuner::to_json(r));
  ASSERT_TRUE(r.completed()) << r.message;
  const bool pid_family = type == "pid" || type == "fuzzy_pid";
  EXPECT_LT(m.joint_rmse, pid_family ? kPidJointRmse : kModelBasedJointRmse);
  EXPECT_LT(m.ee_rmse, kEeRmseBound);
  EXPECT_LT(m.base_rmse, kBaseRmseBound);
  EXPECT_LT(m.lateral_rmse, kLateralRmseBound);
  std::printf(
      "%-10s joint %.3e ee %.3e base %.3e lat %.3e along %.3e rise %.3f os %.2f effort %.3g "
      "chat %.3g sat %.3f\n",
      GetParam().c_str(), m.joint_rmse, m.ee_rmse, m.base_rmse, m.lateral_rmse, m.along_track_rmse,
      m.rise_time, m.overshoot_percent, m.effort, m.chattering, m.saturation_fraction);
}

INSTANTIATE_TEST_SUITE_P(ControllerTracking, ControllerTrackingTest,
                         ::testing::Values("fosmc", "rbf_fosmc", "smc", "pid", "fuzzy_pid", "ct_pd",
                                           "ndobc", "mpc_smc", "aukf_nmpc"));

TEST(RolloutTest, RbfFosmcBeatsFosmcUnderUnknownPayload) {
  tuner::Scenario load;
  load.name = "load";
  load.payload_mass = kSeedPayload;
  ControllerSettings plain, rbf;
  rbf.rbf.enabled = true;
  const auto a = run("fosmc", plain, load), b = run("fosmc", rbf, load);
  ASSERT_TRUE(a.completed()) << a.message;
  ASSERT_TRUE(b.completed()) << b.message;
  std::printf("payload: fosmc joint %.3e band %.3e, rbf-fosmc joint %.3e band %.3e\n",
              a.metrics.joint_rmse, a.metrics.joint_steady_band, b.metrics.joint_rmse,
              b.metrics.joint_steady_band);
  EXPECT_LT(b.metrics.joint_rmse, a.metrics.joint_rmse);
  EXPECT_LT(b.metrics.joint_steady_band, a.metrics.joint_steady_band);
}

// The seed's predictive comparison systems under the seed's unknown 300 g payload: the
// AUKF's lumped-disturbance estimate on joint 1 (as a torque, Mbar_nom d^, with NDOBC's sign:
// Mbar eta_dot + h + friction = tau + d) approaches minus the payload's gravity torque
// m g l ~ 0.3 * 9.81 * 0.5 ~ 1.5 N m (the same physics bound as the RBF residual test below),
// and both reject the payload better than computed torque (no
// disturbance handling).
TEST(RolloutTest, PredictiveControllersRejectAnUnknownPayload) {
  tuner::Scenario load;
  load.name = "load";
  load.payload_mass = kSeedPayload;
  tuner::Trace trace;
  const auto ct = run("ct_pd", {}, load);
  const auto mpc = run("mpc_smc", {}, load);
  const auto aukf = run("aukf_nmpc", {}, load, &trace);
  ASSERT_TRUE(ct.completed() && mpc.completed() && aukf.completed()) << aukf.message;
  const double d1 = trace.compensation.row(2).segment(trace.samples - 101, 100).mean();
  std::printf(
      "payload: joint rmse ct_pd %.3e mpc_smc %.3e aukf_nmpc %.3e; band %.3e %.3e %.3e;"
      " aukf joint-1 disturbance %.4f N m\n",
      ct.metrics.joint_rmse, mpc.metrics.joint_rmse, aukf.metrics.joint_rmse,
      ct.metrics.joint_steady_band, mpc.metrics.joint_steady_band, aukf.metrics.joint_steady_band,
      d1);
  EXPECT_LT(d1, -1.0);
  EXPECT_GT(d1, -2.0);
  EXPECT_LT(mpc.metrics.joint_rmse, ct.metrics.joint_rmse);
  EXPECT_LT(aukf.metrics.joint_rmse, ct.metrics.joint_rmse);
}

TEST(RolloutTest, SameInputsGiveBitIdenticalTrace) {
  ControllerSettings cs;
  cs.rbf.enabled = true;
  tuner::Scenario sc;
  sc.env.has_wind = true;
  sc.payload_mass = kSeedPayload;
  tuner::Trace a, b;
  run("fosmc", cs, sc, &a);
  run("fosmc", cs, sc, &b);
  EXPECT_TRUE(traces_identical(a, b));
}

// The peak speed per channel (what the velocity_limit diagnostic reads, recorded also when the
// velocities are not) is the largest |eta| of the recorded velocities.
TEST(RolloutTest, PeakSpeedIsTheLargestRecordedSpeed) {
  tuner::Trace tr;
  run("pid", ControllerSettings{}, tuner::Scenario{}, &tr);
  ASSERT_EQ(tr.peak_speed.size(), static_cast<size_t>(tr.nv));
  for (int c = 0; c < tr.nv; ++c) {
    double peak = 0.0;
    for (double v : tr.row(tr.eta, c)) peak = std::max(peak, std::abs(v));
    EXPECT_EQ(tr.peak_speed[static_cast<size_t>(c)], peak) << c;
    EXPECT_GT(peak, 0.0) << c;
  }
}

TEST(RolloutTest, NoisyScenarioIsDeterministicInItsSeed) {
  tuner::Scenario sc;
  sc.noise.position = 1e-3;
  sc.noise.heading = 1e-3;
  sc.noise.joint_angle = 1e-4;
  sc.noise.joint_rate = 1e-3;
  sc.noise.wheel_rate = 1e-3;
  sc.noise_seed = 42;
  tuner::Trace a, b, c;
  run("fosmc", {}, sc, &a);
  run("fosmc", {}, sc, &b);
  sc.noise_seed = 43;
  const auto rc = run("fosmc", {}, sc, &c);
  EXPECT_TRUE(traces_identical(a, b));
  EXPECT_FALSE(traces_identical(a, c));
  EXPECT_TRUE(rc.completed()) << rc.message;
}

TEST(RolloutTest, SharedPoseEstimatorFiltersPositionNoiseAndFollowsExactOdometry) {
  // 5 mm of white position noise into the base loop: the 0.1 Hz estimator (b = 6.3e-4) leaves
  // sqrt(b / (2 - b)) = 1.8 % of it, low-pass filtered, so the lateral error it causes falls
  // several times (3x here). With exact measurements the estimator follows the odometry: the
  // tracking is unchanged.
  const auto c = make_controller("pid", nominal(), {});
  tuner::SimulationSettings plain, filtered;
  filtered.pose_filter_hz = 0.1;
  tuner::Scenario noisy;
  noisy.noise.position = 5e-3;
  noisy.noise_seed = 11;
  const auto lateral = [&](const tuner::Scenario& sc, const tuner::SimulationSettings& s) {
    const auto r = tuner::rollout(nominal(), *c, c->default_params(), sc,
                                  tuner::default_reference(), s, nullptr);
    EXPECT_TRUE(r.completed()) << r.message;
    return std::make_pair(r.metrics.lateral_rmse, r.metrics.along_track_rmse);
  };
  const auto raw = lateral(noisy, plain), est = lateral(noisy, filtered);
  EXPECT_LT(est.first, 0.5 * raw.first) << raw.first << " -> " << est.first;
  const auto exact = lateral(tuner::Scenario{}, plain);
  const auto exact_est = lateral(tuner::Scenario{}, filtered);
  EXPECT_NEAR(exact_est.second, exact.second, 1e-3 * exact.second);
  EXPECT_LE(exact_est.first, 1e-12);  // a straight run stays straight
  // The same behind the typical sensors (delay, encoders, delay prediction) and a 30 Hz
  // velocity filter: the odometry reads the rates before the filter, whose 4.8 ms lag would
  // otherwise put the estimate millimetres behind the base.
  tuner::Scenario typical;
  typical.sensing = plant::Sensing::typical();
  plain.velocity_filter_hz = filtered.velocity_filter_hz = 30.0;
  const auto behind = lateral(typical, plain), behind_est = lateral(typical, filtered);
  EXPECT_NEAR(behind_est.second, behind.second, 1e-3 * behind.second);
}

TEST(RolloutTest, DivergingControllerStopsEarlyWithReason) {
  // Absurd computed-torque gains: the 1 kHz zero-order hold makes the loop unstable.
  const auto c = make_controller("ct_pd", nominal());
  controllers::Params p = c->default_params();
  p.values[static_cast<size_t>(c->parameter_index("kp_arm"))] = 1e5;
  p.values[static_cast<size_t>(c->parameter_index("kd_arm"))] = 0.1;
  tuner::Trace trace;
  const auto r = run("ct_pd", {}, {}, &trace, &p);
  EXPECT_FALSE(r.completed());
  EXPECT_FALSE(r.message.empty());
  EXPECT_LT(r.stop_time, 2.0);
  EXPECT_EQ(r.samples, trace.samples);
  EXPECT_TRUE(std::isfinite(r.metrics.joint_rmse));
  std::printf("diverging: %s (%s) at %.3f s\n", tuner::to_string(r.reason).c_str(),
              r.message.c_str(), r.stop_time);

  // A constant torque at the limits saturates until the bound stops it.
  ControllerSettings cs;
  cs.constant_torque = {10, -10, 20, 10, 5};
  const auto s = run("constant", cs);
  EXPECT_FALSE(s.completed());
  EXPECT_NE(s.reason, tuner::StopReason::kCompleted);
}

// Traction: equal constant torques drive a base without arm straight ahead, so Newton's law of
// the whole robot gives the two tyre forces independently of the wheels' spin balance that
// traction_ratios() uses: 2 F = m a, a from the trace's x. The ratio F / (mu N) matches, and
// traction is lost exactly when it exceeds 1: just below the torque that demands mu N the
// fraction is 0, just above it every step counts.
TEST(RolloutTest, TractionRatioMatchesNewtonAndIsLostExactlyAboveMuN) {
  plant::ModelDescription d = plant::base_only_description();
  d.base.wheel_torque_limit = 100.0;
  const plant::Model m(d);
  const plant::BaseParams& b = m.base();
  const double limit_force = b.traction_coefficient * b.drive_load_share * m.total_mass() *
                             m.gravity() / 2.0;  // mu N per wheel
  tuner::SimulationSettings sim;
  sim.duration = 0.5;
  tuner::ReferenceSpec ref = tuner::default_reference();
  for (double share : {0.97, 1.03}) {
    // Torque for F = share mu N once the wheel accelerates (spin inertia and friction added).
    const double a_target = 2.0 * share * limit_force / m.total_mass();
    const double tau = share * limit_force * b.wheel_radius +
                       b.wheel_spin_inertia * a_target / b.wheel_radius + b.wheel_friction.coulomb;
    ControllerSettings cs;
    cs.constant_torque = {tau, tau};
    const auto c = make_controller("constant", m, cs);
    tuner::Trace tr;
    const auto r = tuner::rollout(m, *c, c->default_params(), {}, ref, sim, &tr);
    ASSERT_TRUE(r.completed()) << r.message;
    Eigen::MatrixXd ratio;
    tuner::traction_ratios(tr, m, ratio);
    ASSERT_EQ(ratio.rows(), 2);
    double worst = 0.0;
    int newton_lost = 0;
    for (int k = 1; k + 1 < tr.samples; ++k) {
      const double h = tr.t[1] - tr.t[0];
      const double a = (tr.q(0, k + 1) - 2.0 * tr.q(0, k) + tr.q(0, k - 1)) / (h * h);
      const double newton = m.total_mass() * a / 2.0 / limit_force;
      worst = std::max(worst, std::abs(ratio(0, k) - newton));
      EXPECT_NEAR(ratio(0, k), ratio(1, k), 1e-12);
      newton_lost += newton > 1.0;
    }
    EXPECT_LT(worst, 1e-4) << "share " << share;
    // The metric counts exactly the steps at which Newton's force exceeds mu N.
    EXPECT_EQ(r.metrics.traction_loss_fraction, newton_lost / static_cast<double>(tr.samples - 2));
    if (share < 1.0) {
      EXPECT_EQ(newton_lost, 0);
      EXPECT_LT(r.metrics.peak_traction_ratio, 1.0);
    } else {
      EXPECT_GT(newton_lost, tr.samples / 10);
      EXPECT_GT(r.metrics.peak_traction_ratio, 1.0);
    }
  }
}

// A RolloutRun advanced in uneven pieces (1, 2, 3, ... samples) records the same trace, RBF
// records and metrics as one uninterrupted rollout, also when it stops early; abandon() stops
// it at its last recorded sample; finish() refuses a running rollout, and finish(false) leaves
// the metrics undefined.
TEST(RolloutTest, RunInPiecesEqualsOneRollout) {
  const tuner::SimulationSettings sim;
  const tuner::PreparedReference ref =
      tuner::prepare_reference(nominal(), tuner::default_reference(), sim);
  auto in_pieces = [&](const controllers::Controller& c, const controllers::Params& p,
                       const tuner::Scenario& sc, tuner::Trace* tr) {
    const plant::Model truth = tuner::scenario_plant(nominal(), sc);
    tuner::RolloutRun r(truth, c, p, sc, ref, sim, *tr, true);
    for (int n = 1, piece = 1; r.running(); n += ++piece) {
      r.advance(n);
      EXPECT_EQ(r.samples(), r.running() ? n : r.trace().samples);
    }
    return r.finish();
  };
  ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto fosmc = make_controller("fosmc", nominal(), cs);
  tuner::Scenario sc;
  sc.env.has_wind = true;
  sc.payload_mass = kSeedPayload;
  sc.noise.joint_angle = 1e-4;
  sc.noise_seed = 7;
  tuner::Trace whole, pieces;
  whole.record_rbf = pieces.record_rbf = true;
  const plant::Model truth = tuner::scenario_plant(nominal(), sc);
  const auto a =
      tuner::rollout_prepared(truth, *fosmc, fosmc->default_params(), sc, ref, sim, &whole);
  const auto b = in_pieces(*fosmc, fosmc->default_params(), sc, &pieces);
  ASSERT_TRUE(a.completed()) << a.message;
  EXPECT_TRUE(traces_identical(whole, pieces));
  ASSERT_GT(whole.rbf_dim, 0);
  EXPECT_TRUE(whole.rbf_residual == pieces.rbf_residual);
  EXPECT_TRUE(whole.rbf_input == pieces.rbf_input);
  same_result(a, b);

  // Stopped early by its bounds (the diverging gains of the test above).
  const auto ct = make_controller("ct_pd", nominal());
  controllers::Params p = ct->default_params();
  p.values[static_cast<size_t>(ct->parameter_index("kp_arm"))] = 1e5;
  p.values[static_cast<size_t>(ct->parameter_index("kd_arm"))] = 0.1;
  const tuner::Scenario nominal_sc;
  const auto c = tuner::rollout_prepared(nominal(), *ct, p, nominal_sc, ref, sim, &whole);
  const auto d = in_pieces(*ct, p, nominal_sc, &pieces);
  ASSERT_FALSE(c.completed());
  EXPECT_TRUE(traces_identical(whole, pieces));
  same_result(c, d);

  // Abandoned after 300 samples: stops there, and finish() is refused before.
  tuner::RolloutRun r(nominal(), *fosmc, fosmc->default_params(), nominal_sc, ref, sim, pieces,
                      false);
  r.advance(300);
  ASSERT_TRUE(r.running());
  EXPECT_THROW(r.finish(), std::logic_error);
  r.abandon();
  EXPECT_FALSE(r.running());
  r.advance(1000);                 // no effect once stopped
  const auto e = r.finish(false);  // without metrics: all NaN
  EXPECT_TRUE(std::isnan(e.metrics.joint_rmse));
  EXPECT_TRUE(std::isnan(e.metrics.chattering));
  EXPECT_EQ(e.reason, tuner::StopReason::kAbandoned);
  EXPECT_EQ(e.samples, 300);
  EXPECT_EQ(e.stop_time, 299 * sim.control_period);
  EXPECT_EQ(pieces.eta.size(), 0);  // record_all = false: metric rows only
}

// advance_pair() gives each rollout exactly what it gets alone: a disturbed scenario (wind,
// unknown payload, i.e. a true plant with other parameters, sensor noise, RBF records) paired
// with a nominal one, advanced in pieces as the pruning evaluator does; and a diverging
// rollout paired with a healthy one, which goes on alone once its partner has stopped.
TEST(RolloutTest, AdvancePairEqualsTwoSeparateRollouts) {
  const tuner::SimulationSettings sim;
  const tuner::PreparedReference ref =
      tuner::prepare_reference(nominal(), tuner::default_reference(), sim);
  ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto fosmc = make_controller("fosmc", nominal(), cs);
  const auto ct = make_controller("ct_pd", nominal());
  controllers::Params diverging = ct->default_params();
  diverging.values[static_cast<size_t>(ct->parameter_index("kp_arm"))] = 1e5;
  diverging.values[static_cast<size_t>(ct->parameter_index("kd_arm"))] = 0.1;
  tuner::Scenario disturbed;
  disturbed.env.has_wind = true;
  disturbed.payload_mass = kSeedPayload;
  disturbed.noise.joint_angle = 1e-4;
  disturbed.noise_seed = 7;
  const tuner::Scenario plain;
  struct Case {
    const controllers::Controller* c;
    controllers::Params p;
    const tuner::Scenario* sc;
  };
  const std::vector<std::pair<Case, Case>> pairs = {
      {{fosmc.get(), fosmc->default_params(), &disturbed},
       {fosmc.get(), fosmc->default_params(), &plain}},
      {{ct.get(), diverging, &plain}, {fosmc.get(), fosmc->default_params(), &disturbed}}};
  for (const auto& [x, y] : pairs) {
    for (const int offset : {0, 137}) {
      const plant::Model tx = tuner::scenario_plant(nominal(), *x.sc);
      const plant::Model ty = tuner::scenario_plant(nominal(), *y.sc);
      tuner::Trace alone_x, alone_y, pair_x, pair_y;
      alone_x.record_rbf = alone_y.record_rbf = pair_x.record_rbf = pair_y.record_rbf = true;
      const auto rx = tuner::rollout_prepared(tx, *x.c, x.p, *x.sc, ref, sim, &alone_x);
      const auto ry = tuner::rollout_prepared(ty, *y.c, y.p, *y.sc, ref, sim, &alone_y);
      tuner::RolloutRun a(tx, *x.c, x.p, *x.sc, ref, sim, pair_x, true);
      tuner::RolloutRun b(ty, *y.c, y.p, *y.sc, ref, sim, pair_y, true);
      if (offset > 0) a.advance(offset);  // a ahead: the pair starts at different samples
      for (int n = 50; a.running() || b.running(); n += 50) {
        tuner::advance_pair(a, n + offset, b, n);
      }
      // Paired in every period both ran through, except the first lockstep sample (one of them
      // at its first sample, which takes no plant step).
      EXPECT_EQ(a.paired_steps(), b.paired_steps());
      EXPECT_EQ(a.paired_steps(), std::min(a.samples() - offset, b.samples()) - 1);
      const auto px = a.finish(), py = b.finish();
      EXPECT_TRUE(traces_identical(alone_x, pair_x));
      EXPECT_TRUE(traces_identical(alone_y, pair_y));
      // Residual columns 0 .. samples - 2 (one per plant step), when recorded.
      auto residuals = [](const tuner::Trace& t) {
        return t.rbf_dim > 0 ? tuner::TraceRows(t.rbf_residual.leftCols(t.samples - 1))
                             : tuner::TraceRows();
      };
      EXPECT_TRUE(residuals(alone_x) == residuals(pair_x));
      EXPECT_TRUE(residuals(alone_y) == residuals(pair_y));
      same_result(rx, px);
      same_result(ry, py);
    }
  }
  // The second pair really had one partner stop early.
  tuner::Trace t;
  EXPECT_FALSE(tuner::rollout_prepared(nominal(), *ct, diverging, plain, ref, sim, &t).completed());
}

TEST(RolloutTest, RbfRecordsGiveNearZeroResidualOnNominalPlant) {
  ControllerSettings cs;
  cs.rbf.enabled = true;
  tuner::Trace trace;
  trace.record_rbf = true;
  const auto r = run("fosmc", cs, {}, &trace);
  ASSERT_TRUE(r.completed());
  ASSERT_EQ(trace.rbf_dim, 2);  // [e, e_dot]
  Eigen::MatrixXd x;
  Eigen::VectorXd y;
  tuner::rbf_fit_samples(trace, 2, &x, &y);
  EXPECT_EQ(x.cols(), trace.samples - 1);
  EXPECT_TRUE(x.allFinite() && y.allFinite());
  // On the nominal plant the only residual is the discretisation of the acceleration (mean
  // over the period instead of instantaneous): small against the gravity torque (~10 N m).
  const int n = trace.samples - 1;
  EXPECT_LT(trace.rbf_residual.row(2).segment(100, n - 100).cwiseAbs().maxCoeff(),
            kNominalResidualBound);

  tuner::Scenario load;
  load.payload_mass = kSeedPayload;
  tuner::Trace tl;
  tl.record_rbf = true;
  run("fosmc", cs, load, &tl);
  // The payload's gravity torque on joint 1 is about m g l = 0.3 * 9.81 * 0.5 ~ 1.5 N m.
  const double r1 = tl.rbf_residual.row(2).segment(tl.samples - 101, 100).mean();
  std::printf("joint 1 residual with payload: %.4f N m\n", r1);
  EXPECT_GT(r1, 1.0);
  EXPECT_LT(r1, 2.0);
}

// A joint-space PD law that reports a numerical fallback in every control step with
// 0.0095 s <= t < 0.0195 s: ten steps at a 1 ms control period.
class FallbackInAWindow final : public controllers::Controller {
 public:
  explicit FallbackInAWindow(const plant::Model& m) : Controller("test_fallback", m, {}) {}

 protected:
  std::unique_ptr<controllers::ControllerState> create_state(
      const controllers::Params&) const override {
    return std::make_unique<controllers::ControllerState>(nominal_);
  }
  void control_law(controllers::ControllerState& st, const controllers::ControlInput& in,
                   plant::VecV& tau) const override {
    tau = 50.0 * st.error + 5.0 * st.error_rate;
    if (in.t >= 0.0095 && in.t < 0.0195) ++st.numerical_fallbacks;
  }
};

TEST(RolloutTest, ControllerFallbacksAreReported) {
  const FallbackInAWindow c(nominal());
  tuner::SimulationSettings sim;
  sim.duration = 0.05;
  const auto r = tuner::rollout(nominal(), c, c.default_params(), {}, tuner::default_reference(),
                                sim, nullptr);
  EXPECT_TRUE(r.completed()) << r.message;
  EXPECT_EQ(r.controller_fallbacks, 10);
  EXPECT_EQ(nlohmann::json::parse(tuner::to_json(r))["controller_fallbacks"], 10);
  EXPECT_EQ(run("smc").controller_fallbacks, 0);
}

TEST(RolloutTest, MetricsJsonIsValid) {
  const auto r = run("smc");
  const auto j = nlohmann::json::parse(tuner::to_json(r));
  EXPECT_EQ(j["stop_reason"], "completed");
  EXPECT_TRUE(j["metrics"].contains("lateral_rmse"));
}

TEST(RolloutTest, InvalidInputThrowsNamingTheField) {
  tuner::SimulationSettings s;
  s.control_period = 1.5e-3;
  std::string why;
  EXPECT_FALSE(s.IsValid(&why));
  EXPECT_NE(why.find("control_period"), std::string::npos);
  const auto c = make_controller("smc", nominal());
  controllers::Params p = c->default_params();
  p.values[0] = -1.0;
  EXPECT_THROW(tuner::rollout(nominal(), *c, p, {}, tuner::default_reference(), {}, nullptr),
               std::invalid_argument);
}

}  // namespace
