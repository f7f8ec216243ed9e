#include "plant/actuation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "plant/kinematics.hpp"

namespace plant {
namespace {

bool fail(std::string* why, const std::string& m) {
  if (why) *why = m;
  return false;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

bool prefixed(bool ok, std::string* why, const char* prefix) {
  if (!ok && why) *why = std::string(prefix) + "." + *why;
  return ok;
}

}  // namespace

bool ActuatorSpec::IsValid(std::string* why) const {
  if (!(std::isfinite(time_constant) && time_constant >= 0.0))
    return fail(why, "time_constant: must be finite and >= 0 s, got " + num(time_constant));
  if (delay < 0) return fail(why, "delay: must be >= 0 control periods, got " + num(delay));
  if (!(rate_limit > 0.0))
    return fail(why, "rate_limit: must be > 0 N m/s (or omitted for none), got " + num(rate_limit));
  return true;
}

Actuation Actuation::typical() {
  Actuation a;
  a.wheels.time_constant = 1e-3;
  a.wheels.delay = 1;
  a.joints.time_constant = 5e-4;
  a.joints.delay = 1;
  return a;
}

Sensing Sensing::typical() {
  Sensing s;
  s.wheels.delay = 1;
  s.wheels.counts_per_revolution = 4096;
  s.joints.delay = 1;
  s.joints.counts_per_revolution = 131072;
  return s;
}

bool Actuation::IsValid(std::string* why) const {
  return prefixed(wheels.IsValid(why), why, "wheels") &&
         prefixed(joints.IsValid(why), why, "joints");
}

bool SensorSpec::IsValid(std::string* why) const {
  if (delay < 0) return fail(why, "delay: must be >= 0 control periods, got " + num(delay));
  if (!(std::isfinite(counts_per_revolution) && counts_per_revolution >= 0.0))
    return fail(why, "counts_per_revolution: must be finite and >= 0 (0: exact), got " +
                         num(counts_per_revolution));
  return true;
}

double SensorSpec::resolution() const {
  return counts_per_revolution > 0.0 ? 2.0 * M_PI / counts_per_revolution : 0.0;
}

bool Sensing::IsValid(std::string* why) const {
  return prefixed(wheels.IsValid(why), why, "wheels") &&
         prefixed(joints.IsValid(why), why, "joints");
}

void quantise_angles(const Model& model, const Sensing& sensing, VecQ& q) {
  auto quantise = [](double& angle, double res) {
    if (res > 0.0) angle = res * std::round(angle / res);
  };
  if (!model.fixed_base()) {
    quantise(q(3), sensing.wheels.resolution());
    quantise(q(4), sensing.wheels.resolution());
  }
  const int qa = model.arm_q_offset();
  for (int i = 0; i < model.num_links(); ++i) quantise(q(qa + i), sensing.joints.resolution());
}

PoseEstimator::PoseEstimator(const Model& model, double gain)
    : model_(model),
      gain_(gain),
      q_(VecQ::Zero(model.nq())),
      q_dot_(VecQ::Zero(model.nq())),
      eta_prev_(VecV::Zero(model.nv())),
      eta_mean_(VecV::Zero(model.nv())) {
  if (model.fixed_base()) throw std::invalid_argument("PoseEstimator: the model has a fixed base");
  if (!(gain > 0.0 && gain <= 1.0)) {
    throw std::invalid_argument("PoseEstimator: gain must be in (0, 1], got " +
                                std::to_string(gain));
  }
}

double PoseEstimator::gain_for(double bandwidth_hz, double period) {
  return -std::expm1(-2.0 * M_PI * bandwidth_hz * period);
}

void PoseEstimator::start(const Eigen::Vector3d& pose, const VecV& eta) {
  q_.head<3>() = pose;
  eta_prev_ = eta;
  started_ = true;
}

void PoseEstimator::update(VecQ& q, const VecV& eta, double period) {
  if (started_) {
    // Odometry from the last estimate over the period (the mean of the velocities at its two
    // ends), then the pull towards the measurement.
    const Eigen::Vector3d last = q_.head<3>();
    q_ = q;
    q_.head<3>() = last;
    eta_mean_ = 0.5 * (eta_prev_ + eta);
    coordinate_rates(model_, q_, eta_mean_, q_dot_);
    Eigen::Vector3d p = last + period * q_dot_.head<3>();
    p += gain_ * (q.head<3>() - p);
    q_.head<3>() = p;
  } else {
    q_ = q;
    started_ = true;
  }
  eta_prev_ = eta;
  q.head<3>() = q_.head<3>();
}

ActuatorChain::ActuatorChain(const Model& model, const Actuation& a, double control_period,
                             double dt)
    : model_(model), ideal_(a.ideal()), T_(control_period) {
  std::string why;
  if (!a.IsValid(&why)) throw std::invalid_argument("actuation." + why);
  const int nv = model.nv();
  const int wheels = model.fixed_base() ? 0 : 2;
  for (int c = 0; c < nv; ++c) {
    const ActuatorSpec& s = c < wheels ? a.wheels : a.joints;
    decay_.push_back(s.time_constant > 0.0 ? std::exp(-dt / s.time_constant) : 0.0);
    rate_step_.push_back(s.rate_limit * control_period);
    delay_.push_back(s.delay);
    depth_ = std::max(depth_, s.delay + 1);
  }
  ring_.assign(static_cast<size_t>(depth_ * nv), 0.0);
  limited_ = VecV::Zero(nv);
  target_ = VecV::Zero(nv);
  delivered_ = VecV::Zero(nv);
}

void ActuatorChain::command(const VecV& tau_cmd) {
  const int nv = model_.nv();
  const VecV& lim = model_.torque_limits();
  for (int c = 0; c < nv; ++c) {
    const double sat = std::clamp(tau_cmd(c), -lim(c), lim(c));
    const double step = rate_step_[static_cast<size_t>(c)];
    limited_(c) = k_ == 0 || !(step < ActuatorSpec::kInf)
                      ? sat
                      : limited_(c) + std::clamp(sat - limited_(c), -step, step);
    // Ring buffer of the rate-limited commands: slot k mod depth holds r_k; before k = d the
    // chain delivers r_0 (as if the loop had held it).
    const size_t slot = static_cast<size_t>((k_ % depth_) * nv + c);
    if (k_ == 0)
      for (int j = 0; j < depth_; ++j) ring_[static_cast<size_t>(j * nv + c)] = sat;
    ring_[slot] = limited_(c);
    const int d = delay_[static_cast<size_t>(c)];
    const int from = k_ - d < 0 ? 0 : k_ - d;
    target_(c) = ring_[static_cast<size_t>((from % depth_) * nv + c)];
    if (k_ == 0 || decay_[static_cast<size_t>(c)] == 0.0) delivered_(c) = target_(c);
  }
  ++k_;
}

void ActuatorChain::advance_substep() {
  for (int c = 0; c < model_.nv(); ++c) {
    const double a = decay_[static_cast<size_t>(c)];
    if (a > 0.0) delivered_(c) = target_(c) + (delivered_(c) - target_(c)) * a;
  }
}

}  // namespace plant
