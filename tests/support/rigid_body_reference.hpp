// Independent test reference: fixed-base serial-chain rigid-body dynamics in spatial-vector
// form, written from first principles after Featherstone, "Rigid Body Dynamics Algorithms"
// (Springer, 2008). Eigen only; it shares no code with plant/ so it can serve as an oracle.
//
// Conventions
//  * Spatial motion vectors are [angular; linear], spatial force vectors [moment; force], both
//    expressed in (and referred to the origin of) a body frame.
//  * Body i frame in world: T_i = T_{i-1} * origin_i * motion_i(q_i) * after_i, T_{-1} = identity.
//    motion = rotation by q about axis (revolute) or translation q * axis (prismatic).
//  * tau is the actuator torque (revolute, N m) or force (prismatic, N) required; the gravity
//    term holds the chain still: inverse_dynamics(q, 0, 0, g) = G(q) = dV/dq,
//    V = sum_i m_i * (-g) . c_i.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cassert>
#include <vector>

namespace reference {

enum class Joint { revolute, prismatic };

struct Body {
  Eigen::Isometry3d
      origin;  // joint frame in the parent body frame (world for body 0), before the motion
  Eigen::Vector3d axis;  // unit joint axis in the joint frame
  Joint type;
  Eigen::Isometry3d after = Eigen::Isometry3d::Identity();  // fixed transform after the motion
  double mass;
  Eigen::Vector3d com;      // in the body frame
  Eigen::Matrix3d inertia;  // about the CoM, body frame axes
};

namespace detail {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// Plucker transform  BX_A = [E 0; -E rx E]  (book eq. 2.24), for a frame B whose pose in A is
// T (rotation R, translation p): E = R^T, r = p.
inline Mat6 plucker(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d E = T.linear().transpose();
  Mat6 X = Mat6::Zero();
  X.topLeftCorner<3, 3>() = E;
  X.bottomRightCorner<3, 3>() = E;
  X.bottomLeftCorner<3, 3>() = -E * skew(T.translation());
  return X;
}

// Spatial cross products: v x (motion) = crm(v), v x* (force) = crf(v) = -crm(v)^T (eq. 2.31-2.32).
inline Mat6 crm(const Vec6& v) {
  Mat6 m = Mat6::Zero();
  m.topLeftCorner<3, 3>() = skew(v.head<3>());
  m.bottomRightCorner<3, 3>() = skew(v.head<3>());
  m.bottomLeftCorner<3, 3>() = skew(v.tail<3>());
  return m;
}
inline Mat6 crf(const Vec6& v) {
  return -crm(v).transpose();
}

// Spatial inertia about the body origin from mass, CoM c and rotational inertia about the CoM
// (eq. 2.63):  I = [Ic + m cx cx^T, m cx; m cx^T, m 1].
inline Mat6 spatial_inertia(double m, const Eigen::Vector3d& c, const Eigen::Matrix3d& Ic) {
  const Eigen::Matrix3d cx = skew(c);
  Mat6 I;
  I.topLeftCorner<3, 3>() = Ic + m * cx * cx.transpose();
  I.topRightCorner<3, 3>() = m * cx;
  I.bottomLeftCorner<3, 3>() = m * cx.transpose();
  I.bottomRightCorner<3, 3>() = m * Eigen::Matrix3d::Identity();
  return I;
}

// Joint transform motion_i(q) (the jcalc "XJ" part, as a pose).
inline Eigen::Isometry3d joint_motion(const Body& b, double q) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  if (b.type == Joint::revolute)
    M.linear() = Eigen::AngleAxisd(q, b.axis.normalized()).toRotationMatrix();
  else
    M.translation() = q * b.axis;
  return M;
}

// Parent-to-body pose origin * motion(q) * after.
inline Eigen::Isometry3d local_pose(const Body& b, double q) {
  return b.origin * joint_motion(b, q) * b.after;
}

// Motion subspace S_i in body coordinates (constant in the body frame): the joint-frame
// subspace [axis; 0] or [0; axis] carried through the fixed 'after' transform.
inline Vec6 motion_subspace(const Body& b) {
  Vec6 s = Vec6::Zero();
  if (b.type == Joint::revolute)
    s.head<3>() = b.axis.normalized();  // consistent with joint_motion
  else
    s.tail<3>() = b.axis;
  return plucker(b.after) * s;
}

}  // namespace detail

// Forward kinematics: T_i.
inline Eigen::Isometry3d body_pose(const std::vector<Body>& bodies, const Eigen::VectorXd& q,
                                   int i) {
  assert(i >= 0 && i < static_cast<int>(bodies.size()) &&
         q.size() == static_cast<int>(bodies.size()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int k = 0; k <= i; ++k) T = T * detail::local_pose(bodies[k], q(k));
  return T;
}

// Recursive Newton-Euler Algorithm (book Table 5.1), fixed base, parent(i) = i - 1;
// gravity enters as the fictitious base acceleration a_0 = -[0; g].
inline Eigen::VectorXd inverse_dynamics(const std::vector<Body>& bodies, const Eigen::VectorXd& q,
                                        const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                                        const Eigen::Vector3d& gravity) {
  using namespace detail;
  const int n = static_cast<int>(bodies.size());
  assert(q.size() == n && qd.size() == n && qdd.size() == n);
  std::vector<Mat6> Xup(n);
  std::vector<Vec6> S(n), f(n);
  Vec6 v_parent = Vec6::Zero(), a_parent = Vec6::Zero();
  a_parent.tail<3>() = -gravity;
  // Forward pass: velocities, accelerations and net body forces.
  for (int i = 0; i < n; ++i) {
    const Body& b = bodies[i];
    Xup[i] = plucker(local_pose(b, q(i)));  // iX_lambda(i)
    S[i] = motion_subspace(b);
    const Vec6 vJ = S[i] * qd(i);
    const Vec6 v = Xup[i] * v_parent + vJ;
    const Vec6 a = Xup[i] * a_parent + S[i] * qdd(i) + crm(v) * vJ;  // S constant: c_J = 0
    const Mat6 I = spatial_inertia(b.mass, b.com, b.inertia);
    f[i] = I * a + crf(v) * (I * v);
    v_parent = v;
    a_parent = a;
  }
  // Backward pass: project onto joint axes, transmit to the parent (lambda X*_i f = iX_lambda^T f).
  Eigen::VectorXd tau(n);
  for (int i = n - 1; i >= 0; --i) {
    tau(i) = S[i].dot(f[i]);
    if (i > 0) f[i - 1] += Xup[i].transpose() * f[i];
  }
  return tau;
}

// Composite-Rigid-Body Algorithm (book Table 6.2), fixed base, parent(i) = i - 1.
inline Eigen::MatrixXd mass_matrix(const std::vector<Body>& bodies, const Eigen::VectorXd& q) {
  using namespace detail;
  const int n = static_cast<int>(bodies.size());
  assert(q.size() == n);
  std::vector<Mat6> Xup(n), Ic(n);
  std::vector<Vec6> S(n);
  for (int i = 0; i < n; ++i) {
    const Body& b = bodies[i];
    Xup[i] = plucker(local_pose(b, q(i)));
    S[i] = motion_subspace(b);
    Ic[i] = spatial_inertia(b.mass, b.com, b.inertia);
  }
  // Composite inertias: I^c_lambda += lambda X*_i I^c_i iX_lambda.
  for (int i = n - 1; i > 0; --i) Ic[i - 1] += Xup[i].transpose() * Ic[i] * Xup[i];
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    Vec6 F = Ic[i] * S[i];
    H(i, i) = S[i].dot(F);
    for (int j = i; j > 0;) {
      F = Xup[j].transpose() * F;  // carry the force to the parent frame
      --j;
      H(i, j) = H(j, i) = F.dot(S[j]);
    }
  }
  return H;
}

}  // namespace reference
