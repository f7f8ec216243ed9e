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
/// eq. 12: ^B T_i = ^B T_0 ^0T_1 ... ^{i-1}T_i. Outputs R[0..n], o[0..n].
/// Each factor is the standard-DH transform of seed eq. 11, T_{i-1,i} = Rz(theta) Tz(d) Tx(a)
/// Rx(alpha), i.e. rotation Rz(theta) Rx(alpha) and offset p = (a cos theta, a sin theta, d).
/// It is applied column by column rather than as a 3x3 product (same result, a third of the
/// arithmetic): R Rz(theta) mixes the first two columns of R, R Rx(alpha) the last two, and
/// R p = a (R Rz)_x + d r_z.
template <typename S>
void arm_frames(const Model& model, const S* q_arm, Mat3<S>* R, Vec3<S>* o) {
  using std::cos;
  using std::sin;
  R[0] = model.mount().linear().template cast<S>();
  o[0] = model.mount().translation().template cast<S>();
  // Every joint's sine and cosine first: they are independent, so the processor overlaps their
  // evaluation instead of waiting for each inside the chain product.
  S cth[kMaxArmLinks], sth[kMaxArmLinks];
  for (int i = 0; i < model.num_links(); ++i) {
    const S th = q_arm[i] + S(model.link(i).theta_offset);
    if constexpr (std::is_same_v<S, double>) {
      sin_cos(th, &sth[i], &cth[i]);
    } else {
      cth[i] = cos(th);
      sth[i] = sin(th);
    }
  }
  for (int i = 0; i < model.num_links(); ++i) {
    const DhLink& l = model.link(i);
    const S& ct = cth[i];
    const S& st = sth[i];
    const Vec3<S> x = R[i].col(0) * ct + R[i].col(1) * st;  // first column of R Rz
    const Vec3<S> y = R[i].col(1) * ct - R[i].col(0) * st;  // second column of R Rz
    const Vec3<S> z = R[i].col(2);
    o[i + 1] = o[i] + x * S(l.a) + z * S(l.d);
    R[i + 1].col(0) = x;
    if (l.alpha == 0.0) {
      R[i + 1].col(1) = y;
      R[i + 1].col(2) = z;
    } else {
      const double ca = std::cos(l.alpha), sa = std::sin(l.alpha);
      R[i + 1].col(1) = y * S(ca) + z * S(sa);
      R[i + 1].col(2) = z * S(ca) - y * S(sa);
    }
  }
}

}  // namespace plant::detail
