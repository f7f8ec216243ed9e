// Kinematic outer loop of the mobile base: Kanayama, Kimura, Miyazaki & Noguchi (1990),
// "A stable tracking control method for an autonomous mobile robot", ICRA 1990.
//
// Posture errors in the robot frame (x, y, phi measured; x_r, y_r, theta_r reference):
//   e_x  =  cos(phi) (x_r - x) + sin(phi) (y_r - y)      (m, ahead of the robot positive)
//   e_y  = -sin(phi) (x_r - x) + cos(phi) (y_r - y)      (m, left of the robot positive)
//   e_th =  wrap(theta_r - phi)                          (rad, in (-pi, pi])
// Velocity command:
//   v = v_r cos(e_th) + k_x e_x                          (m/s)
//   w = w_r + v_r (k_y e_y + k_th sin(e_th))             (rad/s)
// and wheel rates from plant::wheel_rates(model, v, w). Units: k_x 1/s, k_y 1/m^2, k_th 1/m.
// Linearised about zero error at constant v_r the lateral error obeys
//   e_y'' + v_r k_th e_y' + v_r^2 k_y e_y = 0,
// so k_y = k_th^2 / 4 is critically damped (defaults: k_th = 12, k_y = 36, k_x = 3 give
// 3 rad/s at v_r = 0.5 m/s). Limit: with v_r = 0 the lateral error is not corrected (the law
// is only asymptotically stable for v_r > 0, Kanayama's theorem).
//
// Wheel position references (so every channel is a position channel): the wheel angle
// references start at the measured wheel angles on the first step and are integrated from the
// commanded rates, theta_ref,k = theta_ref,k-1 + T w_cmd,k (T = control period). The wheel
// acceleration reference is either the feedforward wheel_rates(speed_dot_r, yaw_rate_dot_r)
// of the reference (default; exact for the unperturbed path and free of measurement noise) or
// the finite difference (w_cmd,k - w_cmd,k-1) / T (0 on the first step), which follows the
// feedback part too but amplifies noise by 1/T.
//
// Thread safety: pure functions; WheelReference is per-rollout state.
#pragma once

#include <Eigen/Core>

#include "plant/model.hpp"
#include "plant/reference.hpp"

namespace controllers {

struct KanayamaGains {
  double k_x = 3.0;    ///< 1/s
  double k_y = 36.0;   ///< 1/m^2
  double k_th = 12.0;  ///< 1/m
};

/// Posture error in the robot frame (see file comment).
struct PostureError {
  double e_x = 0.0, e_y = 0.0, e_th = 0.0;
};

/// Wraps an angle to (-pi, pi].
double wrap_angle(double a);

/// Posture error of the measured pose (x, y, phi) against the reference sample.
PostureError posture_error(const plant::BaseReferenceSample& ref, double x, double y, double phi);

/// Kanayama velocity command (v in m/s, w in rad/s) for a posture error.
Eigen::Vector2d kanayama_command(const KanayamaGains& gains, const plant::BaseReferenceSample& ref,
                                 const PostureError& err);

/// Outer-loop memory of one rollout.
struct WheelReference {
  bool initialised = false;
  Eigen::Vector2d angle = Eigen::Vector2d::Zero();      ///< theta_ref R, L (rad)
  Eigen::Vector2d rate = Eigen::Vector2d::Zero();       ///< commanded rates (rad/s)
  Eigen::Vector2d rate_prev = Eigen::Vector2d::Zero();  ///< previous step's rates
  Eigen::Vector2d accel = Eigen::Vector2d::Zero();      ///< acceleration reference (rad/s^2)
  Eigen::Vector2d twist = Eigen::Vector2d::Zero();      ///< (v, w) command
  void reset() { *this = WheelReference{}; }
};

/// Wheel references from a base velocity command `twist` = (v m/s, w rad/s) at the control
/// period T: commanded rates, integrated angles (measured wheel angles q(3), q(4) on the first
/// call) and the acceleration reference (see file comment). Shared by every outer loop (this
/// one and the predictive ones). Requires a mobile model.
void set_wheel_command(const plant::Model& model, const Eigen::Vector2d& twist,
                       const plant::BaseReferenceSample& ref, const plant::VecQ& q, double T,
                       bool finite_difference, WheelReference& w);

/// One outer-loop update at the control period T: posture error from the measured q (x, y,
/// phi = q(0..2)), command, wheel rates, integrated wheel angles. `finite_difference` selects
/// the acceleration reference (see file comment). Requires a mobile model.
void update_wheel_reference(const plant::Model& model, const KanayamaGains& gains,
                            const plant::BaseReferenceSample& ref, const plant::VecQ& q, double T,
                            bool finite_difference, WheelReference& w);

}  // namespace controllers
