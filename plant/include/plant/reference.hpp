// Reference trajectories with analytic derivatives.
//
// Base paths in the world plane (straight line at a set speed, circle, figure-eight, the seed's
// 15 m run over three surfaces) and end-effector tasks in the arm plane (hold a point, trace a
// circle) turned into joint references by inverse kinematics (seed eq. 13-14): position by
// Newton-Raphson, velocity by J+ x_dot, acceleration by J+ (x_ddot - J_dot q_dot).
//
// Thread safety: BaseReference and ArmTask are immutable values; ArmJointReference is built
// once per rollout (it precomputes a table, which allocates) and then read-only.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "plant/ik.hpp"
#include "plant/model.hpp"

namespace plant {

/// Desired base motion at one instant (world frame; m, s, rad).
struct BaseReferenceSample {
  Eigen::Vector2d p, v, a, j;  ///< position, velocity, acceleration, jerk
  double heading = 0.0;        ///< rad, direction of travel
  double speed = 0.0;          ///< m/s
  double speed_dot = 0.0;      ///< m/s^2
  double yaw_rate = 0.0;       ///< rad/s (path curvature times speed)
  double yaw_rate_dot = 0.0;   ///< rad/s^2
};

struct BaseReference {
  enum class Kind { kStraight, kCircle, kFigureEight, kHold };
  Kind kind = Kind::kStraight;
  Eigen::Vector2d start =
      Eigen::Vector2d::Zero();  ///< m: start point (straight), centre (circle, figure-eight)
  double heading = 0.0;         ///< rad: straight-line direction; circle: initial polar angle
  double speed = 1.0;           ///< m/s: straight and circle; figure-eight: peak speed scale
  double radius = 1.0;          ///< m: circle radius; figure-eight half-width A
  double length = std::numeric_limits<double>::infinity();  ///< m: straight line stops after it
  bool counter_clockwise = true;
  /// How the reference leaves rest at t = 0 (kStep: the whole path at full speed from t = 0,
  /// so the base speed makes a step; kRamp: the path is time-warped so that the speed scale
  /// rises smoothly from 0 to 1, seed-independent choice documented in docs/jobs.md).
  enum class Start { kRamp, kStep };
  Start start_profile = Start::kRamp;
  /// m/s^2 and m/s^3: bounds on the ramp's speed profile (Start::kRamp): it lasts ramp_time()
  /// = max(1.5 v0 / a_max, sqrt(6 v0 / j_max)), v0 = start_speed(), so that the rate of the
  /// speed scale times v0 stays within a_max and its second derivative within j_max. On a
  /// straight path these are the base's acceleration and jerk; a curved path adds its own
  /// centripetal acceleration v^2 kappa and jerk, which the ramp does not bound (the
  /// figure-eight's speed also varies along the path).
  double max_acceleration = 1.0;
  double max_jerk = 5.0;

  /// m/s: the full-speed path's speed at its start (speed; sqrt(2) speed for the figure-eight;
  /// 0 for kHold).
  double start_speed() const;

  /// s: time at which the ramp ends and the reference moves at its cruise speed (0 for kStep,
  /// kHold or speed 0).
  double ramp_time() const;

  /// The seed's 15 m straight run along world x (tile -> carpet -> sand, 5 m each).
  static BaseReference seed_run(double speed = 1.0);
  /// Sample at time t (s). With Start::kRamp the path point is P(tau(t)), where P is the
  /// full-speed path and the warp tau(t) = T (u^3 - u^4 / 2), u = t / T, for t < T = ramp_time()
  /// (tau(t) = t - T / 2 after it): tau' = 3u^2 - 2u^3 rises from 0 to 1 with zero slope at
  /// both ends, so the speed is continuous, the acceleration is continuous and bounded by
  /// max_acceleration, and the jerk is bounded by max_jerk. v, a, j follow by the chain rule.
  BaseReferenceSample sample(double t) const;
  /// Names the field and the rule on failure ("max_acceleration: must be > 0 ...").
  bool IsValid(std::string* why) const;
};
std::string to_string(BaseReference::Kind kind);
std::string to_string(BaseReference::Start start);  ///< "ramp" | "step"
BaseReference::Start base_start_from_string(const std::string& name);
BaseReference::Kind base_reference_kind_from_string(const std::string& name);

/// End-effector task in frame {0} (the arm plane x-y for the seed's planar arm).
struct ArmTask {
  enum class Kind { kHold, kCircle };
  Kind kind = Kind::kHold;
  Eigen::Vector3d centre{0.45, 0.20, 0.0};  ///< m in {0}: held point or circle centre
  double radius = 0.05;                     ///< m
  double period = 2.0;                      ///< s per revolution
  /// Position, velocity, acceleration of the task point at t.
  void sample(double t, Eigen::Vector3d* p, Eigen::Vector3d* v, Eigen::Vector3d* a) const;
};

/// Joint reference for the arm from an ArmTask, precomputed on a uniform grid of step dt over
/// [0, duration] by warm-started Newton-Raphson IK. Sampling holds the last grid point
/// (zero-order hold at the control period).
class ArmJointReference {
 public:
  ArmJointReference() = default;
  /// Throws std::runtime_error with the time and IK status when a task point is unreachable.
  ArmJointReference(const Model& model, const ArmTask& task, const Eigen::VectorXd& q_guess,
                    double dt, double duration, const IkOptions& ik = {});
  bool empty() const { return q_.empty(); }
  int num_joints() const { return n_; }
  /// Writes q, q_dot, q_ddot (n each) at time t into the given pointers (any may be null).
  void sample(double t, double* q, double* qd, double* qdd) const;

 private:
  int n_ = 0;
  double dt_ = 0.0;
  std::vector<double> q_, qd_, qdd_;  // row-major [step][joint]
};

}  // namespace plant
