#include "tuner/rollout.hpp"
#include "common/validation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "common/random.hpp"
#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"
#include "tuner/metrics.hpp"

namespace tuner {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using common::fail;

bool pos(double x) {
  return std::isfinite(x) && x > 0;
}

// Environment forces plus the scenario's constant input disturbance.
struct ScenarioForces {
  plant::EnvironmentForces env;
  const Eigen::VectorXd* disturbance;
  void operator()(double t, const plant::VecQ& q, const plant::VecV& eta, plant::VecV& Q) const {
    env(t, q, eta, Q);
    if (disturbance->size() > 0) Q += *disturbance;
  }
};

// Sizes the trace for `cap` samples. Only columns 0 .. samples-1 are ever valid, so a trace
// reused with the same sizes is not cleared (no memory traffic). metrics_only: the rows that
// compute_metrics() does not read (eta, qd_ref, sliding, compensation) are left empty.
void allocate(Trace& tr, int nq, int nv, int cap, int rbf_dim, bool metrics_only) {
  tr.samples = 0;
  tr.nq = nq;
  tr.nv = nv;
  tr.t.resize(static_cast<size_t>(cap));
  tr.q.resize(nq, cap);
  tr.base_ref.resize(3, cap);
  for (TraceRows* m : {&tr.q_ref, &tr.error, &tr.tau_cmd, &tr.tau_applied}) m->resize(nv, cap);
  for (TraceRows* m : {&tr.eta, &tr.qd_ref, &tr.sliding, &tr.compensation}) {
    m->resize(metrics_only ? 0 : nv, metrics_only ? 0 : cap);
  }
  for (std::vector<double>* v :
       {&tr.base_speed, &tr.base_speed_ref, &tr.base_error, &tr.ee_error}) {
    v->assign(static_cast<size_t>(cap), 0.0);
  }
  tr.along_track.clear();
  tr.lateral.clear();
  tr.peak_speed.assign(static_cast<size_t>(nv), 0.0);
  tr.rbf_dim = tr.record_rbf ? rbf_dim : 0;
  tr.rbf_input.setZero(tr.rbf_dim * nv, tr.rbf_dim > 0 ? cap : 0);
  tr.rbf_residual.setZero(tr.rbf_dim > 0 ? nv : 0, tr.rbf_dim > 0 ? cap : 0);
  tr.rbf_scale.setZero(tr.rbf_dim > 0 ? nv : 0, tr.rbf_dim > 0 ? cap : 0);
}

bool all_finite(const plant::VecQ& q, const plant::VecV& eta) {
  return q.allFinite() && eta.allFinite();
}

// Every figure NaN (undefined), duration included.
Metrics undefined_metrics() {
  Metrics m;
  double* all[] = {&m.joint_rmse,
                   &m.joint_iae,
                   &m.joint_ise,
                   &m.joint_itae,
                   &m.joint_peak_after_transient,
                   &m.joint_steady_band,
                   &m.wheel_rmse,
                   &m.ee_rmse,
                   &m.ee_iae,
                   &m.ee_ise,
                   &m.ee_itae,
                   &m.ee_peak_after_transient,
                   &m.ee_steady_band,
                   &m.base_rmse,
                   &m.base_iae,
                   &m.base_ise,
                   &m.base_itae,
                   &m.lateral_rmse,
                   &m.along_track_rmse,
                   &m.lateral_steady_band,
                   &m.rise_time,
                   &m.overshoot_percent,
                   &m.settling_time,
                   &m.effort,
                   &m.peak_torque,
                   &m.saturation_fraction,
                   &m.chattering,
                   &m.reversal_fraction,
                   &m.peak_traction_ratio,
                   &m.traction_loss_fraction};
  for (double* p : all) *p = kNaN;
  m.duration = kNaN;
  return m;
}

}  // namespace

bool Scenario::IsValid(std::string* why) const {
  if (!(payload_mass >= 0) || !std::isfinite(payload_mass)) {
    return fail(why, "payload_mass", payload_mass, "must be finite and >= 0");
  }
  if (!payload_offset.allFinite())
    return fail(why, "payload_offset", "non-finite", "must be finite");
  if (!pos(chassis_mass_scale)) {
    return fail(why, "chassis_mass_scale", chassis_mass_scale, "must be finite and > 0");
  }
  if (!pos(link_mass_scale)) {
    return fail(why, "link_mass_scale", link_mass_scale, "must be finite and > 0");
  }
  if (!(traction_scale > 0) || !std::isfinite(traction_scale)) {
    return fail(why, "traction_scale", traction_scale, "must be finite and > 0");
  }
  if (!(friction_scale >= 0) || !std::isfinite(friction_scale)) {
    return fail(why, "friction_scale", friction_scale, "must be finite and >= 0");
  }
  if (!input_disturbance.allFinite()) {
    return fail(why, "input_disturbance", "non-finite", "must be finite");
  }
  if (!pos(weight)) return fail(why, "weight", weight, "must be finite and > 0");
  if (draw < 0) return fail(why, "draw", draw, "must be >= 0");
  std::string sub;
  if (!actuation.IsValid(&sub)) {
    if (why) *why = "actuation." + sub;
    return false;
  }
  if (!sensing.IsValid(&sub)) {
    if (why) *why = "sensing." + sub;
    return false;
  }
  return true;
}

bool SimulationSettings::IsValid(std::string* why) const {
  if (!pos(dt)) return fail(why, "dt", dt, "must be finite and > 0");
  if (!pos(control_period)) return fail(why, "control_period", control_period, "must be > 0");
  const double m = control_period / dt;
  if (std::abs(m - std::round(m)) > 1e-9 * m || std::round(m) < 1) {
    return fail(why, "control_period", control_period,
                "must be an integer multiple (>= 1) of dt = " + std::to_string(dt));
  }
  if (!pos(duration) || duration < control_period) {
    return fail(why, "duration", duration, "must be finite and >= control_period");
  }
  if (!(period_jitter >= 0.0) || !(period_jitter < control_period))
    return fail(why, "period_jitter", period_jitter, "must be in [0, control_period)");
  if (!pos(max_base_error)) return fail(why, "max_base_error", max_base_error, "must be > 0");
  if (!pos(max_joint_error)) return fail(why, "max_joint_error", max_joint_error, "must be > 0");
  if (!pos(max_velocity)) return fail(why, "max_velocity", max_velocity, "must be > 0");
  if (!pos(max_saturation_time)) {
    return fail(why, "max_saturation_time", max_saturation_time, "must be > 0");
  }
  if (!(transient_time >= 0) || !std::isfinite(transient_time)) {
    return fail(why, "transient_time", transient_time, "must be finite and >= 0");
  }
  if (!pos(steady_window)) return fail(why, "steady_window", steady_window, "must be > 0");
  if (!(velocity_filter_hz >= 0) || !std::isfinite(velocity_filter_hz)) {
    return fail(why, "velocity_filter_hz", velocity_filter_hz, "must be finite and >= 0");
  }
  if (!(pose_filter_hz >= 0) || !std::isfinite(pose_filter_hz)) {
    return fail(why, "pose_filter_hz", pose_filter_hz, "must be finite and >= 0");
  }
  return true;
}

ReferenceSpec default_reference() {
  ReferenceSpec r;
  r.base.kind = plant::BaseReference::Kind::kStraight;
  r.base.start = Eigen::Vector2d::Zero();
  r.base.heading = 0.0;
  r.base.speed = 0.5;
  r.arm.kind = plant::ArmTask::Kind::kHold;
  r.arm.centre = Eigen::Vector3d(0.45, 0.20, 0.0);
  return r;
}

PreparedReference prepare_reference(const plant::Model& model, const ReferenceSpec& spec,
                                    const SimulationSettings& settings) {
  std::string why;
  if (!model.fixed_base() && !spec.base.IsValid(&why))
    throw std::invalid_argument("ReferenceSpec.base." + why);
  PreparedReference p;
  p.base = spec.base;
  p.arm = spec.arm;
  const int n = model.num_links();
  if (n == 0) return p;
  Eigen::VectorXd guess = spec.arm_ik_guess;
  if (guess.size() == 0) {
    guess = Eigen::VectorXd::Zero(n);
    const double g[3] = {0.2, 0.6, -0.6};
    for (int i = 0; i < std::min(n, 3); ++i) guess(i) = g[i];
  }
  plant::check_size("ReferenceSpec.arm_ik_guess", guess.size(), n);
  // A held point needs one IK solution: a two-point grid (0 and duration) is enough.
  const double grid =
      spec.arm.kind == plant::ArmTask::Kind::kHold ? settings.duration : settings.control_period;
  p.arm_joints = plant::ArmJointReference(model, spec.arm, guess, grid, settings.duration);
  return p;
}

plant::Model scenario_plant(const plant::Model& nominal, const Scenario& sc) {
  std::string why;
  if (!sc.IsValid(&why)) throw std::invalid_argument("scenario \"" + sc.name + "\": " + why);
  plant::ModelDescription d = nominal.description();
  d.name += "+" + sc.name;
  d.base.chassis_mass *= sc.chassis_mass_scale;
  d.base.chassis_yaw_inertia *= sc.chassis_mass_scale;
  d.base.wheel_friction.coulomb *= sc.friction_scale;
  d.base.wheel_friction.viscous *= sc.friction_scale;
  d.base.traction_coefficient *= sc.traction_scale;
  for (auto& l : d.links) {
    l.mass *= sc.link_mass_scale;
    l.inertia *= sc.link_mass_scale;
    l.friction.coulomb *= sc.friction_scale;
    l.friction.viscous *= sc.friction_scale;
  }
  d.payload.mass = sc.payload_mass;
  d.payload.offset = sc.payload_offset;
  return plant::Model(std::move(d));
}

std::string to_string(StopReason r) {
  switch (r) {
    case StopReason::kCompleted:
      return "completed";
    case StopReason::kStateOutOfBounds:
      return "state_out_of_bounds";
    case StopReason::kNonFinite:
      return "non_finite";
    case StopReason::kSaturation:
      return "saturation";
    case StopReason::kAbandoned:
      return "abandoned";
  }
  return "unknown";
}

void rbf_fit_samples(const Trace& tr, int channel, Eigen::MatrixXd* inputs,
                     Eigen::VectorXd* targets) {
  if (tr.rbf_dim == 0) {
    throw std::invalid_argument(
        "rbf_fit_samples: trace has no RBF records (record_rbf off or "
        "controller without network)");
  }
  if (channel < 0 || channel >= tr.nv) {
    throw std::invalid_argument("rbf_fit_samples: channel = " + std::to_string(channel) +
                                ": must be in [0, " + std::to_string(tr.nv) + ")");
  }
  // The residual of the last sample needs the next state: it is not available.
  const int n = std::max(0, tr.samples - 1);
  inputs->resize(tr.rbf_dim, n);
  targets->resize(n);
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < tr.rbf_dim; ++i)
      (*inputs)(i, k) = tr.rbf_input(channel * tr.rbf_dim + i, k);
    (*targets)(k) = tr.rbf_residual(channel, k) / tr.rbf_scale(channel, k);
  }
}

int rollout_samples(const SimulationSettings& settings) {
  return static_cast<int>(std::floor(settings.duration / settings.control_period + 1e-9)) + 1;
}

RolloutResult rollout(const plant::Model& nominal_plant, const controllers::Controller& controller,
                      const controllers::Params& params, const Scenario& scenario,
                      const ReferenceSpec& reference, const SimulationSettings& settings,
                      Trace* trace) {
  std::string why;
  if (!settings.IsValid(&why)) throw std::invalid_argument("SimulationSettings." + why);
  const plant::Model truth = scenario_plant(nominal_plant, scenario);
  const PreparedReference prepared =
      prepare_reference(controller.nominal_model(), reference, settings);
  return rollout_prepared(truth, controller, params, scenario, prepared, settings, trace);
}

// The loop of rollout.hpp's file comment, paused between samples: sample() measures, computes
// and records sample k_ and checks the early-stop bounds; plant_step() then integrates over
// [t_k, t_k+1]. It runs only when the rollout goes on, so a rollout stopped at sample k (or
// paused and then abandoned there) never integrates past t_k, as in one uninterrupted loop.
struct RolloutRun::Impl {
  Impl(const plant::Model& model, const controllers::Controller& controller,
       const controllers::Params& params, const Scenario& scenario, const PreparedReference& ref,
       const SimulationSettings& settings, Trace& trace, bool record_all);
  void sample();
  void measure_through_sensors();
  void predict_measurement_delay();
  void plant_step();
  void begin_plant_step();
  void end_plant_step();
  /// True if both step their plants alike, so that advance_pair() can pair their steps.
  bool steps_like(const Impl& other) const;

  const plant::Model& model;
  const controllers::Controller& controller;
  const plant::Model& nominal;
  const Scenario& scenario;
  const PreparedReference& ref;
  const SimulationSettings& settings;
  Trace& tr;
  const bool record_all;
  const int nq, nv, n_arm;
  const bool mobile;
  const double T;
  const int substeps;
  const double dt;
  const int K;
  const int arm_q0, arm_v0;
  std::unique_ptr<controllers::ControllerState> state;
  plant::Data data;
  plant::Data nominal_data;  // residual records only
  plant::State x;
  controllers::ControlInput in;
  plant::VecV tau, tau_sat, eta_prev, fric;
  const double filter_gain;  // b of SimulationSettings::velocity_filter_hz (1: no filter)
  plant::VecV eta_filtered;
  // SimulationSettings::pose_filter_hz on a mobile base, else empty.
  std::optional<plant::PoseEstimator> pose_estimator;
  plant::VecV eta_measured;  // the velocities before the velocity filter (pose estimator only)
  plant::ActuatorChain act;
  const plant::VecV* drive;  // what the plant steps receive: tau (ideal) or act.delivered()
  // Measurement delay: ring buffers of the quantised measurements (depth = max delay + 1).
  const bool sensors_ideal;
  const int sensor_depth;
  std::vector<plant::VecQ> q_ring;
  std::vector<plant::VecV> eta_ring;
  void after_substep() {
    if (!act.ideal()) act.advance_substep();
  }
  plant::VecQ q_prev;
  plant::VecQ q_rates;  // q_dot of the measurement (delay prediction)
  common::Rng rng;
  common::Rng jitter_rng;  // SimulationSettings::period_jitter
  double late = 0.0;       // s, how late the last sample was taken
  ScenarioForces forces;
  double arm_q[plant::kMaxArmLinks], arm_qd[plant::kMaxArmLinks], arm_qdd[plant::kMaxArmLinks];
  RolloutResult result;
  double saturated_for = 0.0;
  int k = 0;  // next sample to record
  bool running = true;
  int paired_steps = 0;  // plant steps taken side by side with another rollout
};

namespace {

const plant::Model& checked_nominal(const plant::Model& model,
                                    const controllers::Controller& controller,
                                    const Scenario& scenario, const SimulationSettings& settings) {
  std::string why;
  if (!settings.IsValid(&why)) throw std::invalid_argument("SimulationSettings." + why);
  if (!scenario.IsValid(&why)) throw std::invalid_argument("Scenario." + why);
  const plant::Model& nominal = controller.nominal_model();
  if (nominal.nq() != model.nq() || nominal.nv() != model.nv() ||
      nominal.fixed_base() != model.fixed_base()) {
    throw std::invalid_argument(
        "rollout: the controller's nominal model (nq = " + std::to_string(nominal.nq()) +
        ") does not match the true plant (nq = " + std::to_string(model.nq()) + ")");
  }
  if (scenario.input_disturbance.size() != 0) {
    plant::check_size("Scenario.input_disturbance", scenario.input_disturbance.size(), model.nv());
  }
  if (std::abs(settings.control_period - controller.settings().control_period) >
      1e-12 * settings.control_period) {
    throw std::invalid_argument(
        "rollout: SimulationSettings.control_period = " + std::to_string(settings.control_period) +
        " differs from the controller's settings.control_period = " +
        std::to_string(controller.settings().control_period));
  }
  return nominal;
}

}  // namespace

RolloutRun::Impl::Impl(const plant::Model& model_, const controllers::Controller& controller_,
                       const controllers::Params& params, const Scenario& scenario_,
                       const PreparedReference& ref_, const SimulationSettings& settings_,
                       Trace& trace, bool record_all_)
    : model(model_),
      controller(controller_),
      nominal(checked_nominal(model_, controller_, scenario_, settings_)),
      scenario(scenario_),
      ref(ref_),
      settings(settings_),
      tr(trace),
      record_all(record_all_),
      nq(model.nq()),
      nv(model.nv()),
      n_arm(model.num_links()),
      mobile(!model.fixed_base()),
      T(settings.control_period),
      substeps(static_cast<int>(std::lround(T / settings.dt))),
      dt(T / substeps),
      K(rollout_samples(settings) - 1),
      arm_q0(model.arm_q_offset()),
      arm_v0(model.arm_v_offset()),
      state(controller.make_state(params)),  // throws for invalid params
      data(model),
      nominal_data(nominal),
      x(plant::zero_state(model)),
      in(controllers::ControlInput::zeros(nominal)),
      tau(plant::VecV::Zero(nv)),
      tau_sat(plant::VecV::Zero(nv)),
      eta_prev(plant::VecV::Zero(nv)),
      fric(plant::VecV::Zero(nv)),
      filter_gain(settings.velocity_filter_hz > 0.0
                      ? -std::expm1(-2.0 * M_PI * settings.velocity_filter_hz * T)
                      : 1.0),
      eta_filtered(plant::VecV::Zero(nv)),
      eta_measured(plant::VecV::Zero(nv)),
      act(model, scenario.actuation, T, dt),
      drive(act.ideal() ? &tau : &act.delivered()),
      sensors_ideal(scenario.sensing.ideal()),
      sensor_depth(std::max(scenario.sensing.wheels.delay, scenario.sensing.joints.delay) + 1),
      q_ring(sensors_ideal ? 0 : static_cast<size_t>(sensor_depth), plant::VecQ::Zero(nq)),
      eta_ring(sensors_ideal ? 0 : static_cast<size_t>(sensor_depth), plant::VecV::Zero(nv)),
      q_prev(plant::VecQ::Zero(nq)),
      q_rates(plant::VecQ::Zero(nq)),
      rng(scenario.noise_seed),
      jitter_rng(scenario.noise_seed ^ 0x6a09e667f3bcc909ull),
      forces{plant::EnvironmentForces{&model, &data, &scenario.env}, &scenario.input_disturbance} {
  if (mobile && settings.pose_filter_hz > 0.0) {
    pose_estimator.emplace(nominal, plant::PoseEstimator::gain_for(settings.pose_filter_hz, T));
  }
  // Only the rows the metrics need unless the caller keeps the trace.
  if (!record_all) tr.record_rbf = false;
  allocate(tr, nq, nv, K + 1, state->rbf_input_dim, !record_all);
  // Initial state.
  const plant::BaseReferenceSample b0 = ref.base.sample(0.0);
  if (mobile) {
    x.q(0) = b0.p.x();
    x.q(1) = b0.p.y();
    x.q(2) = b0.heading;
  }
  if (n_arm > 0 && !ref.arm_joints.empty()) {
    ref.arm_joints.sample(0.0, arm_q, nullptr, nullptr);
    for (int j = 0; j < n_arm; ++j) x.q(arm_q0 + j) = arm_q[j];
  }
}

void RolloutRun::Impl::sample() {
  const double t = k * T;
  x.t = t;
  // Measurement.
  in.t = t;
  in.period = T;
  in.q = x.q;
  in.eta = x.eta;
  if (!sensors_ideal) measure_through_sensors();
  if (scenario.noise.any()) plant::add_sensor_noise(model, scenario.noise, rng, in.q, in.eta);
  if (pose_estimator) eta_measured = in.eta;  // its odometry reads the unfiltered rates
  if (filter_gain < 1.0) {                    // the shared velocity estimator (SimulationSettings)
    if (k == 0) {
      eta_filtered = in.eta;
    } else {
      eta_filtered += filter_gain * (in.eta - eta_filtered);
    }
    in.eta = eta_filtered;
  }
  if (pose_estimator) {  // the shared pose estimator, converged on the start pose before t = 0
    if (k == 0) {
      pose_estimator->start(x.q.head<3>(), eta_measured);
      in.q.head<3>() = x.q.head<3>();
    } else {
      pose_estimator->update(in.q, eta_measured, T);
    }
  }
  if (!sensors_ideal && scenario.sensing.predict_delay) predict_measurement_delay();
  // References.
  in.base = ref.base.sample(t);
  if (n_arm > 0 && !ref.arm_joints.empty()) {
    ref.arm_joints.sample(t, arm_q, arm_qd, arm_qdd);
    for (int j = 0; j < n_arm; ++j) {
      in.q_ref(arm_v0 + j) = arm_q[j];
      in.qd_ref(arm_v0 + j) = arm_qd[j];
      in.qdd_ref(arm_v0 + j) = arm_qdd[j];
    }
  }
  controller.compute(*state, in, tau);
  plant::saturate(model, tau, tau_sat);
  if (!act.ideal()) act.command(tau);

  // Record.
  tr.t[static_cast<size_t>(k)] = t;
  tr.q.col(k) = x.q;
  if (record_all) tr.eta.col(k) = x.eta;
  for (int c = 0; c < nv; ++c)
    tr.peak_speed[static_cast<size_t>(c)] =
        std::max(tr.peak_speed[static_cast<size_t>(c)], std::abs(x.eta(c)));
  tr.base_ref(0, k) = in.base.p.x();
  tr.base_ref(1, k) = in.base.p.y();
  tr.base_ref(2, k) = in.base.heading;
  tr.q_ref.col(k) = state->q_ref;
  if (record_all) tr.qd_ref.col(k) = state->qd_ref;
  for (int c = 0; c < nv; ++c) {
    tr.error(c, k) = state->q_ref(c) - x.q(c + arm_q0 - arm_v0);
  }
  tr.tau_cmd.col(k) = tau;
  if (act.ideal()) {
    tr.tau_applied.col(k) = tau_sat;
  } else {
    tr.tau_applied.col(k) = act.delivered();
  }
  if (record_all) {
    tr.sliding.col(k) = state->sliding;
    tr.compensation.col(k) = state->compensation;
  }
  if (mobile) {
    tr.base_speed[static_cast<size_t>(k)] = plant::base_twist(model, x.eta(0), x.eta(1))(0);
    tr.base_speed_ref[static_cast<size_t>(k)] = in.base.speed;
    tr.base_error[static_cast<size_t>(k)] =
        std::hypot(x.q(0) - in.base.p.x(), x.q(1) - in.base.p.y());
  }
  if (n_arm > 0) {
    // ^0 p_n = R_0' (o_n - o_0) from the plant's kinematics at x.q, which the first
    // integrator stage of the next plant step reuses (plant::Data caches them by q).
    plant::arm_kinematics(model, data, x.q);
    const Eigen::Vector3d p0 = data.R[0].transpose() * (data.o[n_arm] - data.o[0]);
    Eigen::Vector3d pt, vt, at;
    ref.arm.sample(t, &pt, &vt, &at);
    tr.ee_error[static_cast<size_t>(k)] = (p0 - pt).norm();
  }
  if (tr.rbf_dim > 0) {
    for (int c = 0; c < nv; ++c) {
      for (int i = 0; i < tr.rbf_dim; ++i) {
        tr.rbf_input(c * tr.rbf_dim + i, k) = state->rbf_input(i, c);
      }
      tr.rbf_scale(c, k) = state->rbf_output_scale(c);
    }
  }
  tr.samples = k + 1;
  result.stop_time = t;
  ++k;
  running = false;  // until every check below has passed

  // Early stop.
  if (!all_finite(x.q, x.eta) || !tau.allFinite()) {
    result.reason = StopReason::kNonFinite;
    result.message = "non-finite state or command at t = " + std::to_string(t) + " s";
    return;
  }
  const int j = k - 1;  // the sample just recorded
  if (mobile && tr.base_error[static_cast<size_t>(j)] > settings.max_base_error) {
    result.reason = StopReason::kStateOutOfBounds;
    result.message = "base position error " + std::to_string(tr.base_error[j]) + " m > " +
                     std::to_string(settings.max_base_error) + " m at t = " + std::to_string(t);
    return;
  }
  bool out = false;
  for (int c = arm_v0; c < nv && !out; ++c) {
    if (std::abs(tr.error(c, j)) > settings.max_joint_error) {
      out = true;
      result.message = "joint " + std::to_string(c - arm_v0 + 1) + " error " +
                       std::to_string(tr.error(c, j)) + " rad beyond " +
                       std::to_string(settings.max_joint_error) +
                       " rad at t = " + std::to_string(t);
    }
  }
  for (int c = 0; c < nv && !out; ++c) {
    if (std::abs(x.eta(c)) > settings.max_velocity) {
      out = true;
      result.message = "velocity " + model.v_names()[c] + " = " + std::to_string(x.eta(c)) +
                       " rad/s beyond " + std::to_string(settings.max_velocity) +
                       " at t = " + std::to_string(t);
    }
  }
  if (out) {
    result.reason = StopReason::kStateOutOfBounds;
    return;
  }
  const plant::VecV& limits = model.torque_limits();
  bool any_sat = false;
  for (int c = 0; c < nv; ++c) any_sat = any_sat || std::abs(tau(c)) >= limits(c);
  saturated_for = any_sat ? saturated_for + T : 0.0;
  if (saturated_for > settings.max_saturation_time) {
    result.reason = StopReason::kSaturation;
    result.message =
        "torque saturated for " + std::to_string(saturated_for) + " s at t = " + std::to_string(t);
    return;
  }
  running = j < K;
}

void RolloutRun::Impl::measure_through_sensors() {
  // Quantised measurement of step k into the ring, then the one of step k - d of each group
  // (the first measurement before there is one that old).
  plant::quantise_angles(model, scenario.sensing, in.q);
  const auto slot = [&](int j) { return static_cast<size_t>(j % sensor_depth); };
  if (k == 0) {
    for (int j = 0; j < sensor_depth; ++j) {
      q_ring[static_cast<size_t>(j)] = in.q;
      eta_ring[static_cast<size_t>(j)] = in.eta;
    }
  }
  q_ring[slot(k)] = in.q;
  eta_ring[slot(k)] = in.eta;
  const int dw = scenario.sensing.wheels.delay, dj = scenario.sensing.joints.delay;
  const plant::VecQ& qw = q_ring[slot(std::max(k - dw, 0))];
  const plant::VecV& ew = eta_ring[slot(std::max(k - dw, 0))];
  const plant::VecQ& qj = q_ring[slot(std::max(k - dj, 0))];
  const plant::VecV& ej = eta_ring[slot(std::max(k - dj, 0))];
  for (int i = 0; i < arm_q0; ++i) in.q(i) = qw(i);  // base pose and wheel angles
  for (int i = arm_q0; i < nq; ++i) in.q(i) = qj(i);
  for (int i = 0; i < arm_v0; ++i) in.eta(i) = ew(i);
  for (int i = arm_v0; i < nv; ++i) in.eta(i) = ej(i);
}

void RolloutRun::Impl::predict_measurement_delay() {
  // The shared estimator's latency compensation (plant::Sensing::predict_delay).
  const double hw = scenario.sensing.wheels.delay * T, hj = scenario.sensing.joints.delay * T;
  if (hw == 0.0 && hj == 0.0) return;
  plant::coordinate_rates(nominal, in.q, in.eta, q_rates);  // the estimator's own model
  for (int i = 0; i < arm_q0; ++i) in.q(i) += hw * q_rates(i);
  for (int i = arm_q0; i < nq; ++i) in.q(i) += hj * q_rates(i);
}

void RolloutRun::Impl::plant_step() {
  // Plant over one control period (zero-order hold) from sample k - 1.
  begin_plant_step();
  double h = dt;
  if (settings.period_jitter > 0.0) {
    const double next = jitter_rng.uniform(0.0, settings.period_jitter);
    h = (T + next - late) / substeps;
    late = next;
  }
  for (int s = 0; s < substeps; ++s) {
    plant::step(model, data, settings.integrator, h, x, *drive, forces);
    after_substep();
  }
  end_plant_step();
}

void RolloutRun::Impl::begin_plant_step() {
  q_prev = x.q;
  eta_prev = x.eta;
}

void RolloutRun::Impl::end_plant_step() {
  if (tr.rbf_dim > 0) {
    // Torque residual of the nominal model over [t_k, t_k+1] on the true state.
    plant::VecV eta_dot = (x.eta - eta_prev) / T;
    const plant::MatV& M = plant::reduced_mass_matrix(nominal, nominal_data, q_prev);
    const plant::VecV& h = plant::nonlinear_effects(nominal, nominal_data, q_prev, eta_prev);
    if (controller.settings().friction_compensation) {
      plant::friction_torques(nominal, eta_prev, fric);
    } else {
      fric.setZero();
    }
    plant::VecV r = tau_sat - M * eta_dot - h - fric;
    tr.rbf_residual.col(k - 1) = r;
  }
}

bool RolloutRun::Impl::steps_like(const Impl& o) const {
  return substeps == o.substeps && dt == o.dt && settings.integrator == o.settings.integrator &&
         settings.period_jitter == 0.0 && o.settings.period_jitter == 0.0 && nq == o.nq &&
         nv == o.nv && n_arm == o.n_arm && mobile == o.mobile && &data != &o.data;
}

void advance_pair(RolloutRun& a, int samples_a, RolloutRun& b, int samples_b) {
  RolloutRun::Impl& A = *a.impl_;
  RolloutRun::Impl& B = *b.impl_;
  // Lockstep while both run: each rollout does exactly what advance() does (plant step unless
  // at its first sample, then sample); the two plant steps share their dynamics evaluations.
  if (&A != &B && A.steps_like(B)) {
    while (A.running && B.running && A.k < samples_a && B.k < samples_b) {
      if (A.k > 0 && B.k > 0) {
        A.begin_plant_step();
        B.begin_plant_step();
        const std::array<plant::StepLane<ScenarioForces>, 2> lanes{
            {{&A.model, &A.data, &A.x, A.drive, &A.forces},
             {&B.model, &B.data, &B.x, B.drive, &B.forces}}};
        for (int s = 0; s < A.substeps; ++s) {
          plant::step_pair(A.settings.integrator, A.dt, lanes);
          A.after_substep();
          B.after_substep();
        }
        A.end_plant_step();
        B.end_plant_step();
        ++A.paired_steps;
        ++B.paired_steps;
      } else {
        if (A.k > 0) A.plant_step();
        if (B.k > 0) B.plant_step();
      }
      A.sample();
      B.sample();
    }
  }
  a.advance(samples_a);  // the rest, one at a time (one stopped or reached its target first)
  b.advance(samples_b);
}

void advance_pair(RolloutRun& a, RolloutRun& b, int samples) {
  advance_pair(a, samples, b, samples);
}

RolloutRun::RolloutRun(const plant::Model& true_plant, const controllers::Controller& controller,
                       const controllers::Params& params, const Scenario& scenario,
                       const PreparedReference& reference, const SimulationSettings& settings,
                       Trace& trace, bool record_all)
    : impl_(std::make_unique<Impl>(true_plant, controller, params, scenario, reference, settings,
                                   trace, record_all)) {}

RolloutRun::~RolloutRun() = default;

void RolloutRun::advance(int samples) {
  Impl& r = *impl_;
  while (r.running && r.k < samples) {
    if (r.k > 0) r.plant_step();
    r.sample();
  }
}

bool RolloutRun::running() const {
  return impl_->running;
}

int RolloutRun::samples() const {
  return impl_->tr.samples;
}

int RolloutRun::paired_steps() const {
  return impl_->paired_steps;
}

void RolloutRun::abandon() {
  Impl& r = *impl_;
  if (!r.running) return;
  r.running = false;
  r.result.reason = StopReason::kAbandoned;
  r.result.message = "abandoned at t = " + std::to_string(r.result.stop_time) +
                     " s: its cost cannot beat the optimizer's threshold";
}

const Trace& RolloutRun::trace() const {
  return impl_->tr;
}

RolloutResult RolloutRun::finish(bool with_metrics) {
  Impl& r = *impl_;
  if (r.running) {
    throw std::logic_error("RolloutRun::finish: the rollout is still running (advance() it to " +
                           std::to_string(r.K + 1) + " samples or abandon() it first)");
  }
  Trace& tr = r.tr;
  RolloutResult result = std::move(r.result);
  result.samples = tr.samples;
  result.controller_fallbacks = r.state->numerical_fallbacks;
  if (!with_metrics) {
    result.metrics = undefined_metrics();
    return result;
  }
  // Path errors of the base (tuner metrics), then the scalar metrics.
  if (r.mobile && tr.samples >= 1) {
    const auto n = static_cast<size_t>(tr.samples);
    PathErrors pe =
        path_errors({tr.q.data(), n}, {tr.q.data() + tr.q.cols(), n}, tr.row(tr.base_ref, 0),
                    tr.row(tr.base_ref, 1), tr.row(tr.base_ref, 2));
    tr.along_track = std::move(pe.along_track);
    tr.lateral = std::move(pe.lateral);
  }
  result.metrics =
      compute_metrics(tr, r.model, r.settings, r.mobile ? r.ref.base.ramp_time() : 0.0);
  return result;
}

RolloutResult rollout_prepared(const plant::Model& model, const controllers::Controller& controller,
                               const controllers::Params& params, const Scenario& scenario,
                               const PreparedReference& ref, const SimulationSettings& settings,
                               Trace* trace, RolloutMonitor* monitor) {
  // Without a caller trace, record into a per-thread buffer reused across rollouts (no
  // allocation or page faults per rollout) and only the rows the metrics need.
  thread_local Trace scratch;
  const bool record_all = trace != nullptr;
  Trace& tr = record_all ? *trace : scratch;
  RolloutRun run(model, controller, params, scenario, ref, settings, tr, record_all);
  if (monitor == nullptr) {
    run.advance(rollout_samples(settings));
  } else {
    for (int n = monitor->period(); run.running(); n += monitor->period()) {
      run.advance(n);
      if (run.running() && monitor->abandon(tr)) run.abandon();
    }
  }
  return run.finish();
}

std::array<RolloutResult, 2> rollout_pair_prepared(const RolloutSpec& a, const RolloutSpec& b,
                                                   RolloutMonitor* monitor) {
  thread_local std::array<Trace, 2> scratch;  // as rollout_prepared()'s, one per lane
  RolloutRun ra(*a.true_plant, *a.controller, *a.params, *a.scenario, *a.reference, *a.settings,
                scratch[0], false);
  RolloutRun rb(*b.true_plant, *b.controller, *b.params, *b.scenario, *b.reference, *b.settings,
                scratch[1], false);
  if (monitor == nullptr) {
    advance_pair(ra, rb, std::max(rollout_samples(*a.settings), rollout_samples(*b.settings)));
  } else {
    for (int n = monitor->period(); ra.running() || rb.running(); n += monitor->period()) {
      advance_pair(ra, rb, n);
      for (RolloutRun* r : {&ra, &rb}) {
        if (r->running() && monitor->abandon(r->trace())) r->abandon();
      }
    }
  }
  return {ra.finish(), rb.finish()};
}

double steady_window_start(const SimulationSettings& settings, double reference_settled_at) {
  return std::max(reference_settled_at, 0.0) + settings.transient_time;
}

Metrics compute_metrics(const Trace& tr, const plant::Model& model,
                        const SimulationSettings& settings, double reference_settled_at) {
  Metrics m;
  const int N = tr.samples;
  if (N < 2) {
    m = undefined_metrics();
    m.duration = N == 1 ? 0.0 : kNaN;
    return m;
  }
  const auto n = static_cast<size_t>(N);
  const std::span<const double> t = tr.time();
  const double t_end = t.back();
  m.duration = t_end - t.front();
  const bool mobile = !model.fixed_base();
  const int arm0 = model.arm_v_offset(), nv = tr.nv, n_arm = model.num_links();
  const double t_settle = steady_window_start(settings, reference_settled_at);
  const double t_tr = std::min(t_settle, t_end);
  // Steady-state window: from t_settle when that leaves at least steady_window, else the final
  // steady_window.
  const double band_window =
      t_end - t_settle >= settings.steady_window ? t_end - t_settle : settings.steady_window;
  // Joint (arm) errors.
  if (n_arm > 0) {
    double sq = 0.0;
    m.joint_iae = m.joint_ise = m.joint_itae = m.joint_peak_after_transient = 0.0;
    m.joint_steady_band = 0.0;
    for (int c = arm0; c < nv; ++c) {
      const auto e = tr.row(tr.error, c);
      const double r = rmse(e);
      sq += r * r;
      m.joint_iae += iae(t, e);
      m.joint_ise += ise(t, e);
      m.joint_itae += itae(t, e);
      m.joint_peak_after_transient =
          std::max(m.joint_peak_after_transient, peak_error_after(t, e, t_tr));
      m.joint_steady_band =
          std::max(m.joint_steady_band, steady_state_band(t, e, band_window).band);
    }
    m.joint_rmse = std::sqrt(sq / n_arm);
    const std::span<const double> ee(tr.ee_error.data(), n);
    m.ee_rmse = rmse(ee);
    m.ee_iae = iae(t, ee);
    m.ee_ise = ise(t, ee);
    m.ee_itae = itae(t, ee);
    m.ee_peak_after_transient = peak_error_after(t, ee, t_tr);
    m.ee_steady_band = steady_state_band(t, ee, band_window).band;
  } else {
    m.joint_rmse = m.joint_iae = m.joint_ise = m.joint_itae = m.joint_peak_after_transient =
        m.joint_steady_band = m.ee_rmse = m.ee_iae = m.ee_ise = m.ee_itae =
            m.ee_peak_after_transient = m.ee_steady_band = kNaN;
  }
  StepResponseOptions so;
  if (mobile) {
    const auto e0 = tr.row(tr.error, 0), e1 = tr.row(tr.error, 1);
    m.wheel_rmse = std::sqrt(0.5 * (std::pow(rmse(e0), 2) + std::pow(rmse(e1), 2)));
    const std::span<const double> be(tr.base_error.data(), n);
    m.base_rmse = rmse(be);
    m.base_iae = iae(t, be);
    m.base_ise = ise(t, be);
    m.base_itae = itae(t, be);
    if (tr.lateral.size() == n) {
      m.lateral_rmse = rmse(tr.lateral);
      m.along_track_rmse = rmse(tr.along_track);
      m.lateral_steady_band = steady_state_band(t, tr.lateral, band_window).band;
    }
    so.y_initial = 0.0;
    so.y_final = tr.base_speed_ref[n - 1];
    const StepResponse sr = step_response(t, {tr.base_speed.data(), n}, so);
    m.rise_time = sr.rise_defined ? sr.rise_time : kNaN;
    m.overshoot_percent = sr.step_defined ? sr.overshoot_percent : kNaN;
    m.settling_time = sr.settled ? sr.settling_time : kNaN;
  } else {
    m.wheel_rmse = m.base_rmse = m.base_iae = m.base_ise = m.base_itae = m.lateral_rmse =
        m.along_track_rmse = m.lateral_steady_band = kNaN;
    const int qi = model.arm_q_offset();
    so.y_initial = tr.q(qi, 0);
    so.y_final = tr.q_ref(arm0, N - 1);
    const StepResponse sr = step_response(t, tr.row(tr.q, qi), so);
    m.rise_time = sr.rise_defined ? sr.rise_time : kNaN;
    m.overshoot_percent = sr.step_defined ? sr.overshoot_percent : kNaN;
    m.settling_time = sr.settled ? sr.settling_time : kNaN;
  }
  m.effort = m.peak_torque = m.saturation_fraction = m.chattering = m.reversal_fraction = 0.0;
  for (int c = 0; c < nv; ++c) {
    const auto ta = tr.row(tr.tau_applied, c), tc = tr.row(tr.tau_cmd, c);
    const double limit = model.torque_limits()(c);
    m.effort += control_effort(t, ta);
    m.peak_torque = std::max(m.peak_torque, max_abs(tc));
    // A channel without a limit (+inf) never saturates.
    if (std::isfinite(limit))
      m.saturation_fraction = std::max(m.saturation_fraction, saturation_fraction(t, tc, limit));
    m.chattering += chattering(t, ta);
    m.reversal_fraction =
        std::max(m.reversal_fraction, reversal_fraction(ta, reversal_deadband(limit)));
  }
  if (mobile) {
    m.peak_traction_ratio = 0.0;
    int lost = 0;
    for (int k = 1; k + 1 < N; ++k) {
      const double worst =
          std::max(traction_ratio(tr, model, 0, k), traction_ratio(tr, model, 1, k));
      m.peak_traction_ratio = std::max(m.peak_traction_ratio, worst);
      lost += worst > 1.0;
    }
    m.traction_loss_fraction = N > 2 ? static_cast<double>(lost) / (N - 2) : 0.0;
  } else {
    m.peak_traction_ratio = m.traction_loss_fraction = kNaN;
  }
  return m;
}

// Metrics::peak_traction_ratio: the wheel's spin balance (rollout.hpp), at sample k of wheel w
// (0 = R, 1 = L), 0 < k < samples - 1.
double traction_ratio(const Trace& tr, const plant::Model& model, int w, int k) {
  const plant::BaseParams& b = model.base();
  const double limit = b.traction_coefficient * b.drive_load_share * model.total_mass() *
                       model.gravity() / 2.0;   // mu N per drive wheel, N
  const int qw = model.arm_q_offset() - 2 + w;  // theta_R, theta_L precede the arm
  const double h0 = tr.t[static_cast<size_t>(k)] - tr.t[static_cast<size_t>(k - 1)];
  const double h1 = tr.t[static_cast<size_t>(k + 1)] - tr.t[static_cast<size_t>(k)];
  const double a = tr.q(qw, k - 1), c = tr.q(qw, k), d = tr.q(qw, k + 1);
  plant::VecV rate = plant::VecV::Zero(model.nv()), friction;
  rate(w) = (d - a) / (h0 + h1);
  plant::friction_torques(model, rate, friction);  // the plant's own bearing friction
  const double accel = 2.0 * ((d - c) / h1 - (c - a) / h0) / (h0 + h1);
  // The centred difference spans [t_k-1, t_k+1]: the torques held over its two periods.
  const double torque = 0.5 * (tr.tau_applied(w, k - 1) + tr.tau_applied(w, k));
  return std::abs((torque - friction(w) - b.wheel_spin_inertia * accel) / b.wheel_radius) / limit;
}

void traction_ratios(const Trace& tr, const plant::Model& model, Eigen::MatrixXd& out) {
  const int N = tr.samples;
  if (model.fixed_base()) {
    out.resize(0, N);
    return;
  }
  out = Eigen::MatrixXd::Zero(2, N);
  for (int w = 0; w < 2; ++w)
    for (int k = 1; k + 1 < N; ++k) out(w, k) = traction_ratio(tr, model, w, k);
}

std::vector<std::pair<std::string, double>> Metrics::to_map() const {
  return {{"joint_rmse", joint_rmse},
          {"joint_iae", joint_iae},
          {"joint_ise", joint_ise},
          {"joint_itae", joint_itae},
          {"joint_peak_after_transient", joint_peak_after_transient},
          {"joint_steady_band", joint_steady_band},
          {"wheel_rmse", wheel_rmse},
          {"ee_rmse", ee_rmse},
          {"ee_iae", ee_iae},
          {"ee_ise", ee_ise},
          {"ee_itae", ee_itae},
          {"ee_peak_after_transient", ee_peak_after_transient},
          {"ee_steady_band", ee_steady_band},
          {"base_rmse", base_rmse},
          {"base_iae", base_iae},
          {"base_ise", base_ise},
          {"base_itae", base_itae},
          {"lateral_rmse", lateral_rmse},
          {"along_track_rmse", along_track_rmse},
          {"lateral_steady_band", lateral_steady_band},
          {"rise_time", rise_time},
          {"overshoot_percent", overshoot_percent},
          {"settling_time", settling_time},
          {"effort", effort},
          {"peak_torque", peak_torque},
          {"saturation_fraction", saturation_fraction},
          {"chattering", chattering},
          {"reversal_fraction", reversal_fraction},
          {"peak_traction_ratio", peak_traction_ratio},
          {"traction_loss_fraction", traction_loss_fraction},
          {"duration", duration}};
}

namespace {
nlohmann::json metrics_json(const Metrics& m) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, v] : m.to_map()) {
    if (std::isfinite(v)) {
      j[name] = v;
    } else {
      j[name] = nullptr;
    }
  }
  return j;
}
}  // namespace

std::string to_json(const Metrics& m) {
  return metrics_json(m).dump();
}

std::string to_json(const RolloutResult& r) {
  nlohmann::json j;
  j["stop_reason"] = to_string(r.reason);
  j["message"] = r.message;
  j["stop_time"] = r.stop_time;
  j["samples"] = r.samples;
  j["controller_fallbacks"] = r.controller_fallbacks;
  j["metrics"] = metrics_json(r.metrics);
  return j.dump();
}

}  // namespace tuner
