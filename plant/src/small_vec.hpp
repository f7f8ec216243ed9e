// Private: 3-vectors and symmetric 3x3 matrices as plain scalars, for the inner loops of the
// recursive dynamics (dynamics.cpp). Generic over the scalar S: double for one state, Lane2
// (lane2.hpp) for two states evaluated side by side with the same arithmetic.
//
// Why not Eigen::Vector3d there: at size 3 Eigen (and GCC's vectoriser) mix 8-byte and 16-byte
// accesses to the same temporaries, e.g. a cross product written as three scalars and read back
// as one packet plus one scalar. The 16-byte load of two values just stored separately cannot be
// forwarded from the store buffer and stalls for about a dozen cycles; the profile of the RK4
// step showed those stalls as the hottest instructions of the mass matrix and of the
// Newton-Euler pass. With plain structs the compiler keeps every component in a register.
// Same formulas as the Eigen expressions they replace; last-bit rounding can differ (the
// parallel-axis term, for one, sums r_y^2 + r_z^2 instead of subtracting r_x^2 from |r|^2).
#pragma once

#include <Eigen/Core>

namespace plant::detail {

template <typename S>
struct V3T {
  S x, y, z;
};
using V3 = V3T<double>;

inline V3 v3(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
inline V3 column(const Eigen::Matrix3d& R, int j) {
  return {R(0, j), R(1, j), R(2, j)};
}

template <typename S>
inline V3T<S> operator+(const V3T<S>& a, const V3T<S>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <typename S>
inline V3T<S> operator-(const V3T<S>& a, const V3T<S>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <typename S>
inline V3T<S> operator*(S s, const V3T<S>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <typename S>
inline V3T<S>& operator+=(V3T<S>& a, const V3T<S>& b) {
  return a = a + b;
}
template <typename S>
inline S dot(const V3T<S>& a, const V3T<S>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <typename S>
inline V3T<S> cross(const V3T<S>& a, const V3T<S>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// Symmetric 3x3 matrix (inertia tensors), six stored entries.
template <typename S>
struct Sym3T {
  S xx, yy, zz, xy, xz, yz;
};
using Sym3 = Sym3T<double>;

inline Sym3 sym3(const Eigen::Matrix3d& I) {
  return {I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)};
}
template <typename S>
inline V3T<S> operator*(const Sym3T<S>& I, const V3T<S>& v) {
  return {I.xx * v.x + I.xy * v.y + I.xz * v.z, I.xy * v.x + I.yy * v.y + I.yz * v.z,
          I.xz * v.x + I.yz * v.y + I.zz * v.z};
}
template <typename S>
inline Sym3T<S> operator+(const Sym3T<S>& a, const Sym3T<S>& b) {
  return {a.xx + b.xx, a.yy + b.yy, a.zz + b.zz, a.xy + b.xy, a.xz + b.xz, a.yz + b.yz};
}
/// m (|r|^2 1 - r r'): the parallel-axis term of a mass m at offset r.
template <typename S>
inline Sym3T<S> parallel_axis(S m, const V3T<S>& r) {
  return {m * (r.y * r.y + r.z * r.z),
          m * (r.x * r.x + r.z * r.z),
          m * (r.x * r.x + r.y * r.y),
          -m * r.x * r.y,
          -m * r.x * r.z,
          -m * r.y * r.z};
}
/// R diag(d) R' for a rotation R and principal moments d.
inline Sym3 rotate_diagonal(const Eigen::Matrix3d& R, const Eigen::Vector3d& d) {
  auto e = [&](int a, int b) {
    return R(a, 0) * R(b, 0) * d.x() + R(a, 1) * R(b, 1) * d.y() + R(a, 2) * R(b, 2) * d.z();
  };
  return {e(0, 0), e(1, 1), e(2, 2), e(0, 1), e(0, 2), e(1, 2)};
}

}  // namespace plant::detail
