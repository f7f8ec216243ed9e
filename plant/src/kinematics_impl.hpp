// Private: scalar-generic arm forward kinematics, shared by the double-precision algorithms
// and by the automatic-differentiation path of christoffel.cpp (one definition of eq. 11-12).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <type_traits>

#include "plant/model.hpp"
#include "plant/trig.hpp"

namespace plant::detail {

template <typename S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S>
using Vec3 = Eigen::Matrix<S, 3, 1>;

/// Chain product ^0T_i for i = 0..n in the frame of the mount's parent (B or world), seed
/// eq. 12: ^B T_i = ^B T_0 ^0T_1 ... ^{i-1}T_i. Outputs the link frames R[0..n], o[0..n] and,
/// for every joint i = 0..n-1 (0-based), its axis z[i] (unit) and a point p[i] on it, in the
/// same frame.
/// Each factor is the general joint frame of Link, T_{i-1,i} = origin Motion(axis, q_i +
/// theta_offset) Tz(d) Tx(a) Rx(alpha) after. For a standard-DH revolute joint (seed eq. 11) this
/// is Rz(theta) Tz(d) Tx(a) Rx(alpha), i.e. rotation Rz(theta) Rx(alpha) and offset p = (a cos
/// theta, a sin theta, d), applied column by column rather than as a 3x3 product (same result, a
/// third of the arithmetic): R Rz(theta) mixes the first two columns of R, R Rx(alpha) the last
/// two, and R p = a (R Rz)_x + d r_z. Other joints rotate by Rodrigues' formula about their axis
/// (or translate along it) after their origin.
template <typename S>
void arm_frames(const Model& model, const S* q_arm, Mat3<S>* R, Vec3<S>* o, Vec3<S>* z_axis,
                Vec3<S>* pivot) {
  using std::cos;
  using std::sin;
  R[0] = model.mount().linear().template cast<S>();
  o[0] = model.mount().translation().template cast<S>();
  // Every joint's sine and cosine first: they are independent, so the processor overlaps their
  // evaluation instead of waiting for each inside the chain product.
  S cth[kMaxArmLinks], sth[kMaxArmLinks];
  for (int i = 0; i < model.num_links(); ++i) {
    if (model.link(i).type == JointType::prismatic) continue;
    const S th = q_arm[i] + S(model.link(i).theta_offset);
    if constexpr (std::is_same_v<S, double>) {
      sin_cos(th, &sth[i], &cth[i]);
    } else {
      cth[i] = cos(th);
      sth[i] = sin(th);
    }
  }
  for (int i = 0; i < model.num_links(); ++i) {
    const Link& l = model.link(i);
    Vec3<S> x, y, z, p;
    if (model.standard_dh(i)) {
      const S& ct = cth[i];
      const S& st = sth[i];
      x = R[i].col(0) * ct + R[i].col(1) * st;  // first column of R Rz
      y = R[i].col(1) * ct - R[i].col(0) * st;  // second column of R Rz
      z = R[i].col(2);
      p = o[i];
      z_axis[i] = z;
    } else {
      const Mat3<S> Rj = R[i] * l.origin.linear().template cast<S>();  // joint frame
      p = o[i] + R[i] * l.origin.translation().template cast<S>();
      const Vec3<S> k = Rj * l.axis.template cast<S>();
      z_axis[i] = k;
      Mat3<S> Rm = Rj;
      if (l.type == JointType::revolute) {
        // Rodrigues: Rot(k, th) v = c v + s k x v + (1 - c) (k . v) k, column by column.
        const S& c = cth[i];
        const S& s = sth[i];
        for (int col = 0; col < 3; ++col) {
          const Vec3<S> v = Rj.col(col);
          Rm.col(col) = c * v + s * k.cross(v) + (S(1) - c) * k.dot(v) * k;
        }
      } else {
        p += k * (q_arm[i] + S(l.theta_offset));
      }
      x = Rm.col(0);
      y = Rm.col(1);
      z = Rm.col(2);
    }
    pivot[i] = p;
    o[i + 1] = p + x * S(l.a) + z * S(l.d);
    R[i + 1].col(0) = x;
    if (l.alpha == 0.0) {
      R[i + 1].col(1) = y;
      R[i + 1].col(2) = z;
    } else {
      const double ca = std::cos(l.alpha), sa = std::sin(l.alpha);
      R[i + 1].col(1) = y * S(ca) + z * S(sa);
      R[i + 1].col(2) = z * S(ca) - y * S(sa);
    }
    if (model.has_after(i)) {
      o[i + 1] += R[i + 1] * l.after.translation().template cast<S>();
      R[i + 1] = (R[i + 1] * l.after.linear().template cast<S>()).eval();
    }
  }
}

}  // namespace plant::detail
