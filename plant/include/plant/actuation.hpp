// What sits between the controller and the rigid body: the actuator chain from a torque command
// to the torque the joint receives, and the sensor chain from the true state to the
// measurement. The same for every controller (the rollout applies them, docs/plant.md).
//
// Actuator chain, per channel c, at control step k (period T) and plant substep dt:
//   c_k  = clamp(command_k, +-torque limit)                        (saturation of the drive)
//   r_k  = r_{k-1} + clamp(c_k - r_{k-1}, +-rate_limit T)          (torque-rate limit; r_0 = c_0)
//   u_k  = r_{k-d}                                                 (transport delay of d periods;
//                                                                   u_k = r_0 for k < d)
//   tau' = (u_k - tau) / time_constant  over [t_k, t_k+1), exact:  tau <- u + (tau - u) e^(-dt/Ta)
//          after each plant substep (the substep itself sees tau held, zero-order hold at dt);
//          tau(0) = u_0, time_constant 0: tau = u_k at once.
// Before t = 0 the loop is taken to have held its first command (no start-up transient of the
// chain itself). Ideal settings (no lag, no delay, no rate limit) pass c_k through unchanged.
//
// Sensor chain per channel group: angles quantised to the encoder resolution 2 pi / counts
// (q <- res round(q / res)), then the measurement of step k - d reaches the controller at step k
// (the first measurement before that), then Gaussian noise (SensorNoise), then the shared
// velocity filter (tuner::SimulationSettings::velocity_filter_hz), then (predict_delay) the
// shared estimator's forward prediction of the delayed angles by their age. The base pose can
// also pass through a shared pose estimator (PoseEstimator, tuner::SimulationSettings::
// pose_filter_hz), whose odometry reads the rates before the velocity filter.
//
// Thread safety: the specs are values; an ActuatorChain belongs to one rollout.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "plant/model.hpp"

namespace plant {

/// One channel group's drive.
struct ActuatorSpec {
  double time_constant = 0.0;  ///< s, first-order lag of the delivered torque (0: none), >= 0
  int delay = 0;               ///< control periods of transport delay, >= 0
  /// N m/s, largest |dr/dt| of the (saturated) command; +inf: none. > 0.
  double rate_limit = std::numeric_limits<double>::infinity();
  bool ideal() const { return time_constant == 0.0 && delay == 0 && !(rate_limit < kInf); }
  bool operator==(const ActuatorSpec&) const = default;
  /// Names the field and the rule ("time_constant: must be finite and >= 0, got -1").
  bool IsValid(std::string* why) const;
  static constexpr double kInf = std::numeric_limits<double>::infinity();
};

/// Actuators of the wheel channels and of the arm joints.
struct Actuation {
  ActuatorSpec wheels{}, joints{};
  bool ideal() const { return wheels.ideal() && joints.ideal(); }
  bool operator==(const Actuation&) const = default;
  /// The drives of a typical mobile manipulator (the job's default; docs/plant.md gives the
  /// reasoning behind each figure): wheels (hub motors) lag 1 ms, joints 0.5 ms, one control
  /// period of transport delay each, no torque-rate limit.
  static Actuation typical();
  bool IsValid(std::string* why) const;  ///< "wheels.delay: ..."
};

/// One channel group's sensors (its noise is SensorNoise).
struct SensorSpec {
  int delay = 0;                     ///< control periods of measurement delay, >= 0
  double counts_per_revolution = 0;  ///< encoder counts per revolution of the angle (0: exact)
  bool ideal() const { return delay == 0 && counts_per_revolution == 0.0; }
  bool IsValid(std::string* why) const;
  /// Angle resolution 2 pi / counts_per_revolution, rad (0 when exact).
  double resolution() const;
};

/// Sensors of the wheel channels (wheel angles and rates) and of the arm joints. The base pose
/// (x, y, heading) comes with the wheels' delay (odometry) and is not quantised.
struct Sensing {
  SensorSpec wheels{}, joints{};
  /// The shared state estimator advances each delayed angle (and the base pose) by its age,
  /// q <- q + d T q_dot(q, eta) from the delayed measurement itself (the latency of a
  /// sensor is known): a constant-speed path is then read without the lag v d T.
  bool predict_delay = true;
  bool ideal() const { return wheels.ideal() && joints.ideal(); }
  /// The sensors of a typical mobile manipulator (the job's default; docs/plant.md): one control
  /// period of measurement delay, 4096-count wheel encoders, 2^17-count joint encoders.
  static Sensing typical();
  bool IsValid(std::string* why) const;
};

/// q <- resolution * round(q / resolution) for the wheel and arm angles (base pose untouched).
void quantise_angles(const Model& model, const Sensing& sensing, VecQ& q);

/// The base-pose estimator every controller reads through (tuner::SimulationSettings::
/// pose_filter_hz): a complementary filter of odometry and the measured pose. At control step k
/// (period T), with the measured pose p_meas,k = (x, y, heading) and velocities eta_k:
///   p_pred,k = p_hat,k-1 + T pdot(p_hat,k-1, (eta_k-1 + eta_k) / 2)   (odometry, the model's
///                                                                      base kinematics)
///   p_hat,k  = p_pred,k + b (p_meas,k - p_pred,k),
/// b = 1 - exp(-2 pi f T) for a bandwidth f, started at the first measurement or at start().
/// A constant pose offset decays as (1 - b)^k; white position noise of standard deviation sigma
/// leaves sqrt(b / (2 - b)) sigma in the estimate; exact odometry on a straight run at constant
/// speed is followed exactly. Allocates only in its constructor; belongs to one rollout. Mobile
/// bases only.
class PoseEstimator {
 public:
  /// Throws std::invalid_argument for a fixed base or a gain outside (0, 1].
  PoseEstimator(const Model& model, double gain);
  /// b = 1 - exp(-2 pi bandwidth_hz period) (-), for bandwidth_hz >= 0 Hz and period > 0 s.
  static double gain_for(double bandwidth_hz, double period);
  /// Starts the estimate at a known pose (x m, y m, heading rad) with the velocities eta (nv) of
  /// that instant, e.g. the pose at which the robot stood before the run; the next update()
  /// predicts from it.
  void start(const Eigen::Vector3d& pose, const VecV& eta);
  /// Step k = 0, 1, ... in order: replaces q(0..2) of the measurement q (nq) by the estimate;
  /// eta (nv) are the measured velocities of this step. The first call without start() takes
  /// the measured pose as the estimate.
  void update(VecQ& q, const VecV& eta, double period);

 private:
  const Model& model_;
  double gain_;
  bool started_ = false;
  VecQ q_, q_dot_;
  VecV eta_prev_, eta_mean_;
};

/// The actuator chain of every channel of one rollout (file comment). Allocates only in its
/// constructor.
class ActuatorChain {
 public:
  ActuatorChain(const Model& model, const Actuation& actuation, double control_period, double dt);
  /// Control step k (k = 0, 1, ... in order): takes the controller's command (nv).
  void command(const VecV& tau_cmd);
  /// After one plant substep of dt: advances the lag.
  void advance_substep();
  /// The torque the joints receive now (nv), before the plant's own saturation.
  const VecV& delivered() const { return delivered_; }
  bool ideal() const { return ideal_; }

 private:
  const Model& model_;
  bool ideal_;
  double T_;
  std::vector<double> decay_;          // e^(-dt/Ta) per channel (0: no lag)
  std::vector<double> rate_step_;      // rate_limit T per channel
  std::vector<int> delay_;             // per channel
  int depth_ = 1;                      // ring buffer length (max delay + 1)
  std::vector<double> ring_;           // depth_ x nv, rate-limited commands
  int k_ = 0;                          // commands taken
  VecV limited_, target_, delivered_;  // r_k, u_k, tau
};

}  // namespace plant
