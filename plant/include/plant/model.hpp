// plant::Model: the immutable description of a wheeled mobile manipulator.
//
// A differential-drive base (two driven wheels, passive casters carry no inertia) with a
// serial arm of revolute and prismatic joints, each a general joint frame (a standard
// Denavit-Hartenberg row is one way to write it), mounted on the base at a fixed pose; or,
// with `fixed_base`, the arm alone on a fixed mount (seed section 3.2).
//
// Coordinates (seed eq. 15, generalised coordinates q):
//   mobile:     q   = [x, y, phi, theta_R, theta_L, q_1 .. q_n]   (m, m, rad, rad, rad, rad..)
//               eta = [theta_R_dot, theta_L_dot, q_1_dot .. q_n_dot]  (independent velocities)
//               tau = [tau_R, tau_L, tau_1 .. tau_n]                  (N m)
//   fixed base: q = [q_1 .. q_n], eta = q_dot, tau = [tau_1 .. tau_n].
// x, y: world position of the axle midpoint; phi: heading (x_B axis) from world x, CCW.
// theta_R/L: wheel angles relative to the chassis about the base y axis; positive drives the
// robot forward. The right wheel sits at y_B = -half_track, the left at +half_track.
// World z is up; gravity acts along -z. Base frame B: origin at the axle midpoint, x_B forward,
// y_B left, z_B up.
//
// Thread safety: a Model is immutable after construction and may be shared by any number of
// threads (Pinocchio's Model/Data split: every per-rollout buffer lives in plant::Data).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace plant {

/// Largest supported arm (number of actuated joints). Buffers are fixed-capacity so that no rollout
/// allocates: raise this constant (and rebuild) for longer chains.
inline constexpr int kMaxArmLinks = 8;
inline constexpr int kMaxQ = 5 + kMaxArmLinks;  ///< Largest full coordinate vector.
inline constexpr int kMaxV = 2 + kMaxArmLinks;  ///< Largest independent velocity vector.

/// Fixed-capacity Eigen types: dynamic size, static storage, never allocate.
using VecQ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxQ, 1>;
using VecV = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxV, 1>;
using MatV = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxV, kMaxV>;
using MatQ = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxQ, kMaxQ>;
using MatQV = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxQ, kMaxV>;

/// Joint friction: tau_f = coulomb * tanh(qdot / smoothing_velocity) + viscous * qdot,
/// opposing motion. Units: coulomb N m, viscous N m s/rad, smoothing_velocity rad/s (> 0).
struct Friction {
  double coulomb = 0.0;
  double viscous = 0.0;
  double smoothing_velocity = 0.01;
};

/// Differential-drive base. See docs/plant.md for the default numbers.
struct BaseParams {
  double chassis_mass = 16.0;           ///< kg, chassis without wheels.
  double chassis_yaw_inertia = 0.0537;  ///< kg m^2, about the vertical axis through its CoM.
  double com_offset = 0.05;             ///< m, chassis CoM ahead of the axle midpoint (x_B).
  double wheel_radius = 0.095;          ///< m.
  double half_track = 0.24;             ///< m, axle midpoint to each wheel centre.
  double wheel_mass = 0.25;             ///< kg, each wheel (with motor rotor).
  double wheel_spin_inertia = 0.0011;   ///< kg m^2, each wheel about its axle.
  /// kg m^2, each wheel and motor about a wheel diameter (Dhaouadi & Hatab's I_m): it enters
  /// the yaw inertia of the robot as 2 I_m.
  double motor_inertia = 0.0023;
  double wheel_torque_limit = 10.0;  ///< N m, symmetric saturation of each wheel motor.
  /// rad/s, the wheels' rated speed (> 0; +inf: none). Not enforced by the plant: the
  /// deployability diagnostics flag tuned gains that exceed it.
  double wheel_velocity_limit = std::numeric_limits<double>::infinity();
  /// -, tyre-floor friction coefficient mu: a wheel keeps traction while the longitudinal
  /// force it must transmit stays below mu times its normal load (0.6: rubber on a dry
  /// indoor floor; docs/plant.md, Traction).
  double traction_coefficient = 0.6;
  /// -, share of the robot's weight (payload included) on the two drive wheels, split
  /// equally between them; the casters carry the rest. In (0, 1].
  double drive_load_share = 0.8;
  Friction wheel_friction{};  ///< Bearing/rolling friction of each wheel.
  /// m^2 and -, the exposed area and drag coefficient used by the wind model; point of
  /// application (centre of pressure) in B.
  double frontal_area = 0.25;
  double drag_coefficient = 1.0;
  Eigen::Vector3d centre_of_pressure{0.05, 0.0, 0.25};
};

/// Kind of an arm joint: a revolute joint turns its link about the axis (coordinate in rad,
/// effort in N m); a prismatic joint slides it along the axis (coordinate in m, effort in N).
enum class JointType { revolute, prismatic };

/// One arm link i and the joint that moves it, as a general joint frame:
///   T_{i-1,i} = origin * Motion(axis, q_i + theta_offset) * Tz(d) Tx(a) Rx(alpha) * after,
/// Motion being a rotation about `axis` (revolute) or a translation along it (prismatic).
/// Two ways to write the same thing:
///   - standard Denavit-Hartenberg (seed eq. 11): origin = identity, axis = z, revolute, and
///     the table's a, alpha, d, theta_offset; the link frame {i} is the DH frame;
///   - URDF-like: origin = the joint's <origin xyz rpy> in the parent link frame, axis = its
///     <axis>, a = alpha = d = 0; the link frame {i} is the child link's frame. `after` is a
///     fixed transform from there to the link frame {i} (the URDF import puts the fixed
///     joints between the last moving joint and the tip link there).
/// Inertial data are expressed in link frame {i}. Thread safety: plain value.
struct Link {
  std::string name;  ///< Joint name (coordinate names, gain files); "" gives q1, q2, ...
  JointType type = JointType::revolute;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< Joint frame in frame {i-1}.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           ///< Unit vector, joint frame axes.
  Eigen::Isometry3d after = Eigen::Isometry3d::Identity();   ///< Fixed tail, see above.
  double a = 0.0;                                            ///< m
  double alpha = 0.0;                                        ///< rad
  double d = 0.0;                                            ///< m
  double theta_offset = 0.0;                                 ///< rad (revolute) or m (prismatic)
  double mass = 0.0;                                         ///< kg (> 0)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();             ///< m, CoM in frame {i}.
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  ///< kg m^2 about the CoM, frame {i} axes.
  /// N m (revolute) or N (prismatic), > 0; +inf: no saturation.
  double torque_limit = std::numeric_limits<double>::infinity();
  /// rad/s (m/s prismatic), > 0; +inf: none. The joint's rated speed (a URDF <limit
  /// velocity>): not enforced by the plant, flagged by the deployability diagnostics.
  double velocity_limit = std::numeric_limits<double>::infinity();
  /// kg m^2 (kg prismatic), >= 0: the drive's rotor inertia reflected through its gear, N^2
  /// I_rotor, added to the joint's own diagonal entry of M (what a URDF has no field for; on a
  /// geared arm it often exceeds the link's own inertia about the axis).
  double armature = 0.0;
  Friction friction{};  ///< In N and N s/m for a prismatic joint.

  /// True when the joint is a plain standard-DH revolute joint (identity origin, z axis): the
  /// kinematics take a shorter path for it.
  bool standard_dh() const;
};

/// A point mass rigidly attached to the last link (e.g. the seed's 300 g payload).
struct Payload {
  double mass = 0.0;                                 ///< kg (>= 0)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< m, in the last link frame {n}.
};

/// Everything needed to build a Model. Plain value; validated by Model's constructor.
struct ModelDescription {
  std::string name = "default";
  bool fixed_base = false;
  double gravity = 9.81;  ///< m/s^2, along -z (the seed's eq. 17 uses 9.8).
  BaseParams base{};
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();  ///< DH frame {0} in B (or world).
  std::vector<Link> links;
  Payload payload{};
};

/// One problem found in a description: a JSON-pointer-like path and what is wrong.
struct ModelIssue {
  std::string path;     ///< e.g. "/base/wheel_radius" or "/arm/links/1/mass"
  std::string message;  ///< e.g. "must be > 0, got 0"
};

/// Thrown by Model's constructor when the description is invalid; lists every problem.
class ModelError : public std::invalid_argument {
 public:
  explicit ModelError(std::vector<ModelIssue> issues);
  const std::vector<ModelIssue>& issues() const { return issues_; }

 private:
  std::vector<ModelIssue> issues_;
};

/// Returns every problem of a description (empty when valid). Paths are relative to the
/// plant section ("/base/wheel_radius").
std::vector<ModelIssue> validate(const ModelDescription& description);

/// The default preset: the differential-drive base above with the seed's planar 3R arm
/// (eq. 13-14) mounted 0.10 m ahead of the axle and 0.25 m up, moving in the vertical plane of
/// the heading (DH z_0 = -y_B, x_0 = x_B, so q_1 = 0 points the arm forward and positive
/// angles lift it). Links 0.30/0.25/0.15 m, 2.0/1.5/0.5 kg, slender rods (CoM mid-link),
/// torque limits 20/10/5 N m, wheels 10 N m, small Coulomb and viscous friction.
ModelDescription default_description();
/// The base alone (no arm): the classical differential-drive robot.
ModelDescription base_only_description();
/// The default arm on a fixed mount (no base), frame {0} = world with z_0 horizontal.
ModelDescription fixed_arm_description();

/// Immutable model. Construction validates the description and throws ModelError.
class Model {
 public:
  explicit Model(ModelDescription description);

  const ModelDescription& description() const { return d_; }
  bool fixed_base() const { return d_.fixed_base; }
  int num_links() const { return n_; }
  int nq() const { return nq_; }  ///< full coordinates
  int nv() const { return nv_; }  ///< independent velocities = inputs
  double gravity() const { return d_.gravity; }
  const BaseParams& base() const { return d_.base; }
  const Eigen::Isometry3d& mount() const { return d_.mount; }
  const Link& link(int i) const { return links_[static_cast<size_t>(i)]; }
  /// link(i).standard_dh(), cached for the kinematics.
  bool standard_dh(int i) const { return standard_dh_[static_cast<size_t>(i)]; }
  /// True when link(i).after is not the identity.
  bool has_after(int i) const { return has_after_[static_cast<size_t>(i)]; }
  /// True when every joint is revolute (all coordinates in rad).
  bool all_revolute() const { return all_revolute_; }
  /// True when independent velocity `v` (0..nv-1) is a prismatic joint's (m/s; its
  /// coordinate in m, its effort in N) rather than a wheel's or a revolute joint's.
  bool prismatic_channel(int v) const {
    const int i = v - arm_v_offset();
    return i >= 0 && i < n_ && links_[static_cast<size_t>(i)].type == JointType::prismatic;
  }

  /// Index of the first arm coordinate in q and in eta.
  int arm_q_offset() const { return d_.fixed_base ? 0 : 5; }
  int arm_v_offset() const { return d_.fixed_base ? 0 : 2; }

  /// Torque limits per input (size nv), N m.
  const VecV& torque_limits() const { return torque_limits_; }
  /// Rated speeds per independent velocity (size nv; +inf where none is given).
  const VecV& velocity_limits() const { return velocity_limits_; }
  /// Friction per input channel (size nv).
  const Friction& friction(int input) const { return friction_[static_cast<size_t>(input)]; }

  /// Total mass (base, wheels, links, payload), kg.
  double total_mass() const { return total_mass_; }

  /// Names of the coordinates, independent velocities and inputs (for traces, CSV headers).
  const std::vector<std::string>& q_names() const { return q_names_; }
  const std::vector<std::string>& v_names() const { return v_names_; }
  const std::vector<std::string>& tau_names() const { return tau_names_; }

  /// A copy of this model with a payload point mass on the last link (replacing any payload).
  Model with_payload(const Payload& payload) const;

 private:
  ModelDescription d_;
  std::vector<Link> links_;  // links with the payload merged into the last one
  std::array<bool, kMaxArmLinks> standard_dh_{}, has_after_{};
  bool all_revolute_ = true;
  int n_ = 0, nq_ = 0, nv_ = 0;
  VecV torque_limits_, velocity_limits_;
  std::vector<Friction> friction_;
  double total_mass_ = 0.0;
  std::vector<std::string> q_names_, v_names_, tau_names_;
};

/// Rotation of URDF/ROS roll-pitch-yaw angles (rad): Rz(yaw) Ry(pitch) Rx(roll), fixed axes.
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy);

/// Inertia tensor of a slender rod of mass m and length L along the x axis, about its CoM.
Eigen::Matrix3d slender_rod_inertia(double mass, double length);

}  // namespace plant
