// plant::Data: every scratch buffer and result of the plant algorithms for one rollout.
//
// Built once per rollout as `plant::Data data(model);` and then reused: no algorithm of the
// plant allocates after that. Not thread safe: one Data per thread/rollout.
#pragma once

#include <array>

#include "plant/model.hpp"

namespace plant {

struct Data {
  explicit Data(const Model& model);

  // --- Arm kinematics, expressed in the base frame B (or the world for a fixed base). ---
  // Frame i = 0..n: rotation and origin; frame 0 is the mount. Filled by arm_kinematics().
  std::array<Eigen::Matrix3d, kMaxArmLinks + 1> R;
  std::array<Eigen::Vector3d, kMaxArmLinks + 1> o;
  /// Joint i = 0..n-1: unit axis and a point on it (for a standard-DH joint, the third column
  /// of R[i] and o[i]).
  std::array<Eigen::Vector3d, kMaxArmLinks> axis;
  std::array<Eigen::Vector3d, kMaxArmLinks> pivot;
  std::array<Eigen::Vector3d, kMaxArmLinks> com;        ///< CoM of link i+1 in B.
  std::array<Eigen::Matrix3d, kMaxArmLinks> inertia_B;  ///< Inertia of link i+1 about CoM, B axes.
  /// Arm joint angles the kinematics above were computed for (arm_kinematics() skips the work
  /// when called again with the same angles, e.g. Mbar then inverse dynamics at one state).
  std::array<double, kMaxArmLinks> kinematics_q{};
  bool kinematics_valid = false;

  // --- Constant composite inertia of chassis + wheels (about its CoM, B axes; wheel spin
  // inertia excluded). Filled at construction.
  double base_mass = 0.0;
  Eigen::Vector3d base_com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d base_inertia = Eigen::Matrix3d::Zero();

  // --- Dynamics results. ---
  MatV Mbar;          ///< Reduced mass matrix S'MS (nv x nv), kg m^2.
  VecV h;             ///< Cbar eta + Gbar (nv), N m.
  VecV tau_id;        ///< Last inverse-dynamics result (nv), N m.
  VecV tau_friction;  ///< Friction torques of the last forward-dynamics call (nv), N m.
  VecV tau_applied;   ///< Saturated actuator torques of the last call (nv), N m.
  VecV tau_external;  ///< Generalised external forces of the last call (nv), N m.
  VecV eta_dot;       ///< Last forward-dynamics result (nv).
  MatV M_factor;      ///< Mbar = L D L' of the last forward-dynamics call: D on the diagonal,
                      ///< the unit lower triangular L below it (the upper part is not set).

  // --- Integrator stages (RK4). ---
  std::array<VecQ, 4> kq;
  std::array<VecV, 4> kv;
  VecQ q_tmp;
  VecV v_tmp;

  // --- Arm workspace (Jacobians, IK). ---
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxArmLinks> J_arm;  ///< 6 x n, frame {0}.
};

}  // namespace plant
