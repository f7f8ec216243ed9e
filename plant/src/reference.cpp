#include "plant/reference.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "plant/kinematics.hpp"
#include "plant/trig.hpp"

namespace plant {
namespace {

// Heading, speed and yaw-rate derivatives from the path derivatives (planar curve).
void fill_derived(BaseReferenceSample& s) {
  const double v2 = s.v.squaredNorm();
  s.speed = std::sqrt(v2);
  if (s.speed < 1e-12) {
    s.speed_dot = 0.0;
    s.yaw_rate = 0.0;
    s.yaw_rate_dot = 0.0;
    return;  // heading keeps the value the kind set
  }
  s.heading = std::atan2(s.v.y(), s.v.x());
  const double num = s.v.x() * s.a.y() - s.v.y() * s.a.x();
  const double num_dot = s.v.x() * s.j.y() - s.v.y() * s.j.x();
  const double den_dot = 2.0 * s.v.dot(s.a);
  s.speed_dot = s.v.dot(s.a) / s.speed;
  s.yaw_rate = num / v2;
  s.yaw_rate_dot = (num_dot * v2 - num * den_dot) / (v2 * v2);
}

}  // namespace

BaseReference BaseReference::seed_run(double speed) {
  BaseReference r;
  r.kind = Kind::kStraight;
  r.speed = speed;
  r.length = 15.0;
  return r;
}

double BaseReference::start_speed() const {
  switch (kind) {
    case Kind::kHold:
      return 0.0;
    case Kind::kFigureEight:
      return std::sqrt(2.0) * speed;  // |P'(0)| = A W sqrt(cos^2 0 + cos^2 0)
    case Kind::kStraight:
    case Kind::kCircle:
      break;
  }
  return speed;
}

double BaseReference::ramp_time() const {
  const double v = start_speed();
  if (start_profile == Start::kStep || !(v > 0.0)) return 0.0;
  // tau' = 3u^2 - 2u^3 gives a peak acceleration 1.5 v / T and a peak jerk 6 v / T^2.
  return std::max(1.5 * v / max_acceleration, std::sqrt(6.0 * v / max_jerk));
}

bool BaseReference::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(std::isfinite(speed) && speed >= 0.0)) return fail("speed: must be finite and >= 0");
  if (start_profile == Start::kRamp) {
    if (!(std::isfinite(max_acceleration) && max_acceleration > 0.0))
      return fail("max_acceleration: must be finite and > 0 (m/s^2)");
    if (!(std::isfinite(max_jerk) && max_jerk > 0.0))
      return fail("max_jerk: must be finite and > 0 (m/s^3)");
  }
  return true;
}

BaseReferenceSample BaseReference::sample(double t) const {
  // Time warp tau(t) and its time derivatives g, gd, gdd (first, second, third).
  double tau = t, g = 1.0, gd = 0.0, gdd = 0.0;
  const double T = ramp_time();
  if (T > 0.0 && t < T) {
    const double u = std::max(t, 0.0) / T;
    tau = T * u * u * u * (1.0 - 0.5 * u);
    g = u * u * (3.0 - 2.0 * u);
    gd = 6.0 * u * (1.0 - u) / T;
    gdd = 6.0 * (1.0 - 2.0 * u) / (T * T);
  } else if (T > 0.0) {
    tau = t - 0.5 * T;
  }
  // Full-speed path P(tau) and its derivatives P1, P2, P3 with respect to tau.
  Eigen::Vector2d P = start, P1 = Eigen::Vector2d::Zero(), P2 = Eigen::Vector2d::Zero(),
                  P3 = Eigen::Vector2d::Zero();
  BaseReferenceSample s;
  s.heading = heading;
  switch (kind) {
    case Kind::kHold:
      break;
    case Kind::kStraight: {
      double sh, ch;
      sin_cos(heading, &sh, &ch);
      const Eigen::Vector2d u(ch, sh);
      const double dist = std::min(speed * tau, length);
      P = start + dist * u;
      if (speed * tau < length) P1 = speed * u;
      break;
    }
    case Kind::kCircle: {
      const double w = (counter_clockwise ? 1.0 : -1.0) * speed / radius;
      const double th = heading + w * tau;
      double st, ct;
      sin_cos(th, &st, &ct);
      const Eigen::Vector2d e(ct, st), n(-st, ct);
      P = start + radius * e;
      P1 = radius * w * n;
      P2 = -radius * w * w * e;
      P3 = -radius * w * w * w * n;
      break;
    }
    case Kind::kFigureEight: {
      // Lemniscate of Gerono: x = A sin(W tau), y = A/2 sin(2 W tau), W = speed / A.
      const double A = radius, W = speed / radius;
      double s1, c1, s2, c2;
      sin_cos(W * tau, &s1, &c1);
      sin_cos(2 * W * tau, &s2, &c2);
      P = start + Eigen::Vector2d(A * s1, 0.5 * A * s2);
      P1 = Eigen::Vector2d(A * W * c1, A * W * c2);
      P2 = Eigen::Vector2d(-A * W * W * s1, -2 * A * W * W * s2);
      P3 = Eigen::Vector2d(-A * W * W * W * c1, -4 * A * W * W * W * c2);
      break;
    }
  }
  // Chain rule (exact for the step profile: g = 1, gd = gdd = 0).
  s.p = P;
  s.v = g * P1;
  s.a = (g * g) * P2 + gd * P1;
  s.j = (g * g * g) * P3 + (3.0 * g * gd) * P2 + gdd * P1;
  // At rest (the start of a ramp) the heading is the path tangent, where the base will go.
  if (P1.squaredNorm() > 0.0) s.heading = std::atan2(P1.y(), P1.x());
  fill_derived(s);
  return s;
}

std::string to_string(BaseReference::Kind k) {
  switch (k) {
    case BaseReference::Kind::kStraight:
      return "straight";
    case BaseReference::Kind::kCircle:
      return "circle";
    case BaseReference::Kind::kFigureEight:
      return "figure_eight";
    case BaseReference::Kind::kHold:
      return "hold";
  }
  return "unknown";
}

std::string to_string(BaseReference::Start s) {
  return s == BaseReference::Start::kStep ? "step" : "ramp";
}

BaseReference::Start base_start_from_string(const std::string& name) {
  if (name == "ramp") return BaseReference::Start::kRamp;
  if (name == "step") return BaseReference::Start::kStep;
  throw std::invalid_argument("unknown start profile \"" + name +
                              "\": allowed values are ramp, step");
}

BaseReference::Kind base_reference_kind_from_string(const std::string& name) {
  if (name == "straight") return BaseReference::Kind::kStraight;
  if (name == "circle") return BaseReference::Kind::kCircle;
  if (name == "figure_eight") return BaseReference::Kind::kFigureEight;
  if (name == "hold") return BaseReference::Kind::kHold;
  throw std::invalid_argument("unknown base reference \"" + name +
                              "\": allowed values are straight, circle, figure_eight, hold");
}

void ArmTask::sample(double t, Eigen::Vector3d* p, Eigen::Vector3d* v, Eigen::Vector3d* a) const {
  *p = centre;
  v->setZero();
  a->setZero();
  if (kind == Kind::kCircle) {
    const double w = 2.0 * M_PI / period;
    double s, c;
    sin_cos(w * t, &s, &c);
    // Starts at the circle's +x point and runs counter-clockwise in the x-y plane of {0}.
    *p = centre + radius * Eigen::Vector3d(c, s, 0.0);
    *v = radius * w * Eigen::Vector3d(-s, c, 0.0);
    *a = -radius * w * w * Eigen::Vector3d(c, s, 0.0);
  }
}

ArmJointReference::ArmJointReference(const Model& model, const ArmTask& task,
                                     const Eigen::VectorXd& q_guess, double dt, double duration,
                                     const IkOptions& ik)
    : n_(model.num_links()), dt_(dt) {
  if (!(dt > 0)) throw std::invalid_argument("ArmJointReference: dt must be > 0");
  const int steps = static_cast<int>(std::floor(duration / dt + 1e-9)) + 1;
  q_.resize(static_cast<size_t>(steps * n_));
  qd_.resize(q_.size());
  qdd_.resize(q_.size());
  const std::array<bool, 3> axes = ik.axes ? *ik.axes : arm_task_axes(model);
  std::array<int, 3> rows{};
  int m = 0;
  for (int k = 0; k < 3; ++k)
    if (axes[static_cast<size_t>(k)]) rows[static_cast<size_t>(m++)] = k;
  Eigen::VectorXd q = q_guess;
  for (int s = 0; s < steps; ++s) {
    const double t = s * dt;
    Eigen::Vector3d p, v, a;
    task.sample(t, &p, &v, &a);
    // The first point may restart from other configurations; the later ones follow the
    // previous solution only, so the reference never jumps to another branch (elbow flip).
    IkOptions step_ik = ik;
    if (s > 0) step_ik.restarts = 0;
    const IkResult r = solve_ik(model, p, q, step_ik);
    if (r.status != IkStatus::kConverged) {
      throw std::runtime_error("arm task point at t = " + std::to_string(t) + " s: IK " +
                               to_string(r.status) + (r.message.empty() ? "" : ": " + r.message));
    }
    q = r.q;
    // An axis the arm cannot move along (z of a planar arm) must already agree.
    const Eigen::Vector3d reached = end_effector_pose_arm(model, q).translation();
    for (int k = 0; k < 3; ++k)
      if (!axes[static_cast<size_t>(k)] && std::abs(reached(k) - p(k)) > 1e-9)
        throw std::runtime_error(
            "arm task point at t = " + std::to_string(t) + " s: the IK's task axes leave out " +
            "xyz"[k] +
            (ik.axes ? ""
                     : std::string(" (a planar arm: every revolute joint axis parallel to ") +
                           "xyz"[k] + " of {0})") +
            " and the end effector stays at " + "xyz"[k] + " = " + std::to_string(reached(k)) +
            " m, but the task point has " + "xyz"[k] + " = " + std::to_string(p(k)) + " m");
    const Eigen::MatrixXd J6 = arm_jacobian(model, q);
    Eigen::MatrixXd J(m, n_);
    Eigen::VectorXd vt(m), at(m);
    for (int k = 0; k < m; ++k) {
      J.row(k) = J6.row(rows[k]);
      vt(k) = v(rows[k]);
    }
    const Eigen::MatrixXd Jp = J.completeOrthogonalDecomposition().pseudoInverse();
    const Eigen::VectorXd qd = Jp * vt;  // minimum-norm joint rates, seed eq. 14
    const Eigen::Vector3d jdqd = arm_jacobian_dot_times_qdot(model, q, qd);
    for (int k = 0; k < m; ++k) at(k) = a(rows[k]) - jdqd(rows[k]);
    const Eigen::VectorXd qdd = Jp * at;
    for (int j = 0; j < n_; ++j) {
      q_[static_cast<size_t>(s * n_ + j)] = q(j);
      qd_[static_cast<size_t>(s * n_ + j)] = qd(j);
      qdd_[static_cast<size_t>(s * n_ + j)] = qdd(j);
    }
  }
}

void ArmJointReference::sample(double t, double* q, double* qd, double* qdd) const {
  const int steps = static_cast<int>(q_.size()) / std::max(1, n_);
  int s = static_cast<int>(std::floor(t / dt_ + 1e-9));
  s = std::clamp(s, 0, steps - 1);
  for (int j = 0; j < n_; ++j) {
    const size_t k = static_cast<size_t>(s * n_ + j);
    if (q) q[j] = q_[k];
    if (qd) qd[j] = qd_[k];
    if (qdd) qdd[j] = qdd_[k];
  }
}

}  // namespace plant
