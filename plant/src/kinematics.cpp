#include "plant/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kinematics_impl.hpp"
#include "plant/trig.hpp"
#include "small_vec.hpp"

namespace plant {

void check_size(const char* what, Eigen::Index got, Eigen::Index expected) {
  if (got != expected) {
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(expected) +
                                ", got " + std::to_string(got));
  }
}

void arm_kinematics(const Model& model, Data& data, const VecQ& q) {
  const int n = model.num_links();
  const double* qa = q.data() + model.arm_q_offset();
  if (data.kinematics_valid && std::equal(qa, qa + n, data.kinematics_q.begin())) return;
  detail::arm_frames<double>(model, qa, data.R.data(), data.o.data(), data.axis.data(),
                             data.pivot.data());
  for (int i = 0; i < n; ++i) {
    const Link& l = model.link(i);
    data.com[i] = data.o[i + 1] + data.R[i + 1] * l.com;
    const Eigen::Matrix3d& I = l.inertia;
    const Eigen::Matrix3d& R = data.R[i + 1];
    if (I(0, 1) == 0.0 && I(0, 2) == 0.0 && I(1, 2) == 0.0) {
      // Principal axes along the link frame (slender rods, boxes): R diag(d) R', six entries.
      const detail::Sym3 S = detail::rotate_diagonal(R, I.diagonal());
      Eigen::Matrix3d& out = data.inertia_B[i];
      out(0, 0) = S.xx;
      out(1, 1) = S.yy;
      out(2, 2) = S.zz;
      out(0, 1) = out(1, 0) = S.xy;
      out(0, 2) = out(2, 0) = S.xz;
      out(1, 2) = out(2, 1) = S.yz;
    } else {
      data.inertia_B[i] = R * I * R.transpose();
    }
  }
  std::copy(qa, qa + n, data.kinematics_q.begin());
  data.kinematics_valid = true;
}

Eigen::Isometry3d end_effector_pose_arm(const Model& model, const Eigen::VectorXd& q_arm) {
  check_size("end_effector_pose_arm: q_arm", q_arm.size(), model.num_links());
  std::array<Eigen::Matrix3d, kMaxArmLinks + 1> R;
  std::array<Eigen::Vector3d, kMaxArmLinks + 1> o;
  std::array<Eigen::Vector3d, kMaxArmLinks> z, p;
  detail::arm_frames<double>(model, q_arm.data(), R.data(), o.data(), z.data(), p.data());
  // Express in frame {0}: ^0T_n = (^B T_0)^-1 ^B T_n.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const int n = model.num_links();
  T.linear() = R[0].transpose() * R[n];
  T.translation() = R[0].transpose() * (o[n] - o[0]);
  return T;
}

Eigen::Isometry3d base_pose(const Model& model, const VecQ& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (model.fixed_base()) return T;
  check_size("base_pose: q", q.size(), model.nq());
  T.translation() = Eigen::Vector3d(q(0), q(1), 0.0);
  T.linear() = Eigen::AngleAxisd(q(2), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

Eigen::Isometry3d end_effector_pose_world(const Model& model, const VecQ& q) {
  check_size("end_effector_pose_world: q", q.size(), model.nq());
  const int n = model.num_links();
  Eigen::VectorXd qa = q.segment(model.arm_q_offset(), n);
  return base_pose(model, q) * model.mount() * end_effector_pose_arm(model, qa);
}

Eigen::MatrixXd arm_jacobian(const Model& model, const Eigen::VectorXd& q_arm) {
  const int n = model.num_links();
  check_size("arm_jacobian: q_arm", q_arm.size(), n);
  std::array<Eigen::Matrix3d, kMaxArmLinks + 1> R;
  std::array<Eigen::Vector3d, kMaxArmLinks + 1> o;
  std::array<Eigen::Vector3d, kMaxArmLinks> z, p;
  detail::arm_frames<double>(model, q_arm.data(), R.data(), o.data(), z.data(), p.data());
  const Eigen::Matrix3d R0t = R[0].transpose();
  Eigen::MatrixXd J(6, n);
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d zj = R0t * z[j];
    if (model.link(j).type == JointType::prismatic) {
      J.block<3, 1>(0, j) = zj;
      J.block<3, 1>(3, j).setZero();
    } else {
      J.block<3, 1>(0, j) = zj.cross(R0t * (o[n] - p[j]));
      J.block<3, 1>(3, j) = zj;
    }
  }
  return J;
}

Eigen::Vector3d arm_jacobian_dot_times_qdot(const Model& model, const Eigen::VectorXd& q_arm,
                                            const Eigen::VectorXd& q_arm_dot) {
  const int n = model.num_links();
  check_size("arm_jacobian_dot_times_qdot: q_arm", q_arm.size(), n);
  check_size("arm_jacobian_dot_times_qdot: q_arm_dot", q_arm_dot.size(), n);
  std::array<Eigen::Matrix3d, kMaxArmLinks + 1> R;
  std::array<Eigen::Vector3d, kMaxArmLinks + 1> o;
  std::array<Eigen::Vector3d, kMaxArmLinks> z, p;
  detail::arm_frames<double>(model, q_arm.data(), R.data(), o.data(), z.data(), p.data());
  // Forward recursion of angular velocity, angular and linear acceleration with q_ddot = 0
  // (frame {0} is at rest). a is the acceleration of the point reached so far (p[i], then the
  // next joint's point, and finally o[n]); a prismatic joint adds its Coriolis term 2 w x v.
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), dw = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d r = (i + 1 < n ? p[i + 1] : o[n]) - p[i];
    if (model.link(i).type == JointType::prismatic) {
      a += 2.0 * w.cross(q_arm_dot(i) * z[i]);
    } else {
      const Eigen::Vector3d wz = q_arm_dot(i) * z[i];
      dw = dw + w.cross(wz);
      w = w + wz;
    }
    a = a + dw.cross(r) + w.cross(w.cross(r));
  }
  return R[0].transpose() * a;
}

Eigen::Vector2d base_twist(const Model& model, double wr, double wl) {
  const double r = model.base().wheel_radius, b = model.base().half_track;
  return Eigen::Vector2d(0.5 * r * (wr + wl), 0.5 * r * (wr - wl) / b);
}

Eigen::Vector2d wheel_rates(const Model& model, double v, double omega) {
  const double r = model.base().wheel_radius, b = model.base().half_track;
  return Eigen::Vector2d((v + b * omega) / r, (v - b * omega) / r);
}

void nullspace_matrix(const Model& model, const VecQ& q, MatQV& S) {
  S.setZero(model.nq(), model.nv());
  if (!model.fixed_base()) {
    const double r = model.base().wheel_radius, b = model.base().half_track;
    const double c = std::cos(q(2)), s = std::sin(q(2));
    S(0, 0) = S(0, 1) = 0.5 * r * c;
    S(1, 0) = S(1, 1) = 0.5 * r * s;
    S(2, 0) = 0.5 * r / b;
    S(2, 1) = -0.5 * r / b;
    S(3, 0) = 1.0;
    S(4, 1) = 1.0;
  }
  for (int i = 0; i < model.num_links(); ++i)
    S(model.arm_q_offset() + i, model.arm_v_offset() + i) = 1.0;
}

void nullspace_matrix_dot(const Model& model, const VecQ& q, const VecV& eta, MatQV& S_dot) {
  S_dot.setZero(model.nq(), model.nv());
  if (model.fixed_base()) return;
  const double r = model.base().wheel_radius, b = model.base().half_track;
  const double phi_dot = 0.5 * r * (eta(0) - eta(1)) / b;
  const double c = std::cos(q(2)), s = std::sin(q(2));
  S_dot(0, 0) = S_dot(0, 1) = -0.5 * r * s * phi_dot;
  S_dot(1, 0) = S_dot(1, 1) = 0.5 * r * c * phi_dot;
}

void coordinate_rates(const Model& model, const VecQ& q, const VecV& eta, VecQ& q_dot) {
  q_dot.resize(model.nq());
  const int qa = model.arm_q_offset(), va = model.arm_v_offset();
  if (!model.fixed_base()) {
    const double r = model.base().wheel_radius, b = model.base().half_track;
    const double v = 0.5 * r * (eta(0) + eta(1));
    double s, c;
    sin_cos(q(2), &s, &c);
    q_dot(0) = v * c;
    q_dot(1) = v * s;
    q_dot(2) = 0.5 * r * (eta(0) - eta(1)) / b;
    q_dot(3) = eta(0);
    q_dot(4) = eta(1);
  }
  for (int i = 0; i < model.num_links(); ++i) q_dot(qa + i) = eta(va + i);
}

Eigen::MatrixXd constraint_matrix(const Model& model, const VecQ& q) {
  if (model.fixed_base()) return Eigen::MatrixXd(0, model.nq());
  const double r = model.base().wheel_radius, b = model.base().half_track;
  const double c = std::cos(q(2)), s = std::sin(q(2));
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, model.nq());
  // No side slip: -sin(phi) x_dot + cos(phi) y_dot = 0.
  A(0, 0) = -s;
  A(0, 1) = c;
  // Rolling of the right wheel (at y_B = -b): forward speed of its centre = r theta_R_dot.
  A(1, 0) = c;
  A(1, 1) = s;
  A(1, 2) = b;
  A(1, 3) = -r;
  // Rolling of the left wheel (at y_B = +b).
  A(2, 0) = c;
  A(2, 1) = s;
  A(2, 2) = -b;
  A(2, 4) = -r;
  return A;
}

}  // namespace plant
