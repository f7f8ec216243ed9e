// Recursive (fast) path of the reduced dynamics. See dynamics.hpp for the equations.
//
// Everything is computed in the instantaneous base frame B: at the current instant B is
// aligned with an inertial frame, so velocities and accelerations expressed in it are the
// inertial ones, and the reduced terms do not depend on x, y, phi (the physics is invariant
// under planar rigid motions). The base moves with forward speed v and yaw rate w, so the
// acceleration of its origin is (v_dot, v w, 0) in B.
#include "plant/dynamics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "lane2.hpp"
#include "plant/kinematics.hpp"
#include "plant/trig.hpp"
#include "small_vec.hpp"

namespace plant {
namespace {

using detail::column;
using detail::kLanes;
using detail::Lane2;
using detail::Sym3T;
using detail::V3T;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// What the recursive passes read, for each lane of the scalar type S: lane l is one state of
// models[l] with datas[l]'s kinematics filled by arm_kinematics(). Sizes and structure (nv,
// links, fixed or mobile base) are those of models[0], the same for every lane (checked by
// forward_dynamics_pair()); parameters (masses, inertias, wheel geometry) may differ per lane.
// With S = double this is one Model and one Data, and every get() is a plain load.
template <typename S>
struct Lanes {
  std::array<const Model*, kLanes<S>> model;
  std::array<const Data*, kLanes<S>> data;

  const Model& structure() const { return *model[0]; }
  /// f(model, data) of every lane, f returning a double.
  template <typename F>
  S get(const F& f) const {
    if constexpr (kLanes<S> == 1) {
      return f(*model[0], *data[0]);
    } else {
      return S::of(f(*model[0], *data[0]), f(*model[1], *data[1]));
    }
  }
  /// Same for f returning a 3-vector.
  template <typename F>
  V3T<S> get3(const F& f) const {
    if constexpr (kLanes<S> == 1) {
      return detail::v3(f(*model[0], *data[0]));
    } else {
      const Vec3 &a = f(*model[0], *data[0]), &b = f(*model[1], *data[1]);
      return {S::of(a.x(), b.x()), S::of(a.y(), b.y()), S::of(a.z(), b.z())};
    }
  }
  /// Same for f returning a symmetric 3x3 matrix (its six entries).
  template <typename F>
  Sym3T<S> get_sym(const F& f) const {
    if constexpr (kLanes<S> == 1) {
      return detail::sym3(f(*model[0], *data[0]));
    } else {
      const Mat3 &a = f(*model[0], *data[0]), &b = f(*model[1], *data[1]);
      auto e = [&](int i, int j) { return S::of(a(i, j), b(i, j)); };
      return {e(0, 0), e(1, 1), e(2, 2), e(0, 1), e(0, 2), e(1, 2)};
    }
  }
  V3T<S> o(int k) const {
    return get3([k](const Model&, const Data& d) -> const Vec3& { return d.o[k]; });
  }
  V3T<S> z(int k) const {  // unit axis of joint k
    return get3([k](const Model&, const Data& d) -> const Vec3& { return d.axis[k]; });
  }
  V3T<S> pivot(int k) const {  // a point on the axis of joint k
    return get3([k](const Model&, const Data& d) -> const Vec3& { return d.pivot[k]; });
  }
  /// The point the chain recursion goes to after joint k: the next joint's pivot, or the last
  /// link frame's origin.
  V3T<S> next_point(int k) const {
    return k + 1 < structure().num_links() ? pivot(k + 1) : o(k + 1);
  }
  bool prismatic(int k) const { return structure().link(k).type == JointType::prismatic; }
  V3T<S> com(int k) const {
    return get3([k](const Model&, const Data& d) -> const Vec3& { return d.com[k]; });
  }
  Sym3T<S> inertia(int k) const {
    return get_sym([k](const Model&, const Data& d) -> const Mat3& { return d.inertia_B[k]; });
  }
  S link_mass(int k) const {
    return get([k](const Model& m, const Data&) { return m.link(k).mass; });
  }
  template <typename Field>
  S base(Field field) const {
    return get([field](const Model& m, const Data&) { return m.base().*field; });
  }
};

struct BaseRates {
  double kv = 0.0, kw = 0.0;  // v = kv (wR + wL), w = kw (wR - wL)
};

BaseRates base_rates(const Model& model) {
  BaseRates br;
  if (!model.fixed_base()) {
    br.kv = 0.5 * model.base().wheel_radius;
    br.kw = 0.5 * model.base().wheel_radius / model.base().half_track;
  }
  return br;
}

template <typename S>
struct BaseRatesT {
  S kv, kw;
};
template <typename S>
BaseRatesT<S> base_rates(const Lanes<S>& L) {
  return {L.get([](const Model& m, const Data&) { return base_rates(m).kv; }),
          L.get([](const Model& m, const Data&) { return base_rates(m).kw; })};
}

// Generalised wheel forces Q(0), Q(1) = Jv' F of a force F (B axes) at a point p fixed in B:
// Jv, the linear-velocity Jacobian of p with respect to (wR, wL), has the columns
// kv x + kw z x p and kv x - kw z x p, so Q = kv F_x +- kw (z x p) . F.
void base_point_wheel_forces(const BaseRates& br, const Vec3& p, const Vec3& F, VecV& Q) {
  const double moment = p.x() * F.y() - p.y() * F.x();  // (z x p) . F
  Q(0) = br.kv * F.x() + br.kw * moment;
  Q(1) = br.kv * F.x() - br.kw * moment;
}

// Rigid-body inertia lumped at a point: mass, centre of mass (B) and rotational inertia about
// that centre (B axes). Used to build composite (subtree) inertias.
template <typename S>
struct Composite {  // deliberately not zero-initialised: every use assigns all fields
  S m;
  V3T<S> c;
  Sym3T<S> I;
};

// Adds body b into composite a (both about their own centres of mass).
template <typename S>
inline void merge(Composite<S>& a, const Composite<S>& b) {
  const S m = a.m + b.m, inv_m = S(1.0) / m;
  const V3T<S> c = inv_m * (a.m * a.c + b.m * b.c);
  // Both parallel-axis terms at once: m_a r_a r_a' + m_b r_b r_b' with m_a r_a = -m_b r_b,
  // so the sum is mu d d' (mu = m_a m_b / m, d = c_b - c_a), and likewise for |r|^2.
  const S mu = a.m * b.m * inv_m;
  a.I = a.I + b.I + parallel_axis(mu, b.c - a.c);
  a.c = c;
  a.m = m;
}

// Mbar (nv x nv, column-major into M) of every lane, assuming arm_kinematics() has filled its
// data. Seed eq. 16 in eta, evaluated by the composite-rigid-body algorithm: for the unit
// motion of joint k only the subtree of links k..n moves, as one rigid body with the composite
// inertia (m_k, c_k, I_k). The wrench it needs about c_k is, for a revolute joint (axis z_k
// through p_k), f_k = m_k z_k x (c_k - p_k) and n_k = I_k z_k; for a prismatic joint,
// f_k = m_k z_k and n_k = 0. Projected on joint j <= k it gives M_jk = z_j . (n_k + (c_k - p_j)
// x f_k) (revolute j) or z_j . f_k (prismatic j). The base moves the whole robot with the
// twist (v along x_B, w about z_B), mapped to the wheel rates by (kv, kw).
template <typename S>
void mass_matrix_from_kinematics(const Lanes<S>& L, S* M) {
  const Model& model = L.structure();
  const int nv = model.nv(), n = model.num_links(), va = model.arm_v_offset();
  auto Mbar = [M, nv](int i, int j) -> S& { return M[j * nv + i]; };
  std::array<Composite<S>, kMaxArmLinks + 1> sub;  // sub[k]: links k..n-1 (0-based)
  std::array<V3T<S>, kMaxArmLinks> f, nn, z, p;
  for (int k = n - 1; k >= 0; --k) {
    Composite<S> body{L.link_mass(k), L.com(k), L.inertia(k)};
    if (k + 1 < n) merge(body, sub[k + 1]);
    sub[k] = body;
  }
  for (int k = 0; k < n; ++k) {
    z[k] = L.z(k);
    p[k] = L.pivot(k);
    if (L.prismatic(k)) {
      f[k] = sub[k].m * z[k];
      nn[k] = V3T<S>{0.0, 0.0, 0.0};
    } else {
      f[k] = sub[k].m * cross(z[k], sub[k].c - p[k]);
      nn[k] = sub[k].I * z[k];
    }
    for (int j = 0; j <= k; ++j) {
      const S e =
          L.prismatic(j) ? dot(z[j], f[k]) : dot(z[j], nn[k] + cross(sub[k].c - p[j], f[k]));
      Mbar(va + j, va + k) = e;
      Mbar(va + k, va + j) = e;
    }
    // The drive's reflected rotor inertia acts on the joint's own coordinate only. Added in
    // every lane, as the two lanes' models may differ in it (+ 0.0 changes no bit).
    Mbar(va + k, va + k) += L.get([k](const Model& m, const Data&) { return m.link(k).armature; });
  }
  if (model.fixed_base()) return;
  const BaseRatesT<S> br = base_rates(L);
  // Whole robot as one composite: chassis and two wheels (constant, cached in Data; wheel
  // spin handled separately) and the arm.
  Composite<S> all{
      L.get([](const Model&, const Data& d) { return d.base_mass; }),
      L.get3([](const Model&, const Data& d) -> const Vec3& { return d.base_com; }),
      L.get_sym([](const Model&, const Data& d) -> const Mat3& { return d.base_inertia; })};
  if (n > 0) merge(all, sub[0]);
  // Twist block [v, w]: M_vv = m, M_vw = -m c_y, M_ww = I_zz + m (c_x^2 + c_y^2).
  const S Mvv = all.m, Mvw = -all.m * all.c.y;
  const S Mww = all.I.zz + all.m * (all.c.x * all.c.x + all.c.y * all.c.y);
  const S kv = br.kv, kw = br.kw, spin = L.base(&BaseParams::wheel_spin_inertia);
  Mbar(0, 0) = kv * kv * Mvv + S(2.0) * kv * kw * Mvw + kw * kw * Mww + spin;
  Mbar(1, 1) = kv * kv * Mvv - S(2.0) * kv * kw * Mvw + kw * kw * Mww + spin;
  Mbar(0, 1) = Mbar(1, 0) = kv * kv * Mvv - kw * kw * Mww;
  // Base-arm coupling: wrench of subtree k for unit joint k motion, seen by the base twist.
  for (int k = 0; k < n; ++k) {
    const S Mv = f[k].x;
    const S Mw = (nn[k] + cross(sub[k].c, f[k])).z;
    Mbar(0, va + k) = Mbar(va + k, 0) = kv * Mv + kw * Mw;
    Mbar(1, va + k) = Mbar(va + k, 1) = kv * Mv - kw * Mw;
  }
}

// Newton-Euler recursion (nv values into out) of every lane, assuming arm_kinematics() has
// filled its data. kAccel = false: eta_dot is taken as zero (h = Cbar eta + Gbar) and not read.
template <bool kAccel, typename S>
void rnea_from_kinematics(const Lanes<S>& L, const S* eta, const std::type_identity_t<S>* eta_dot,
                          bool with_gravity, S* out) {
  const Model& model = L.structure();
  const int n = model.num_links(), va = model.arm_v_offset();
  const BaseRatesT<S> br = base_rates(L);
  auto acc = [&](int i) { return kAccel ? eta_dot[i] : S(0.0); };
  // Gravity enters as an upward acceleration of the base (the usual RNEA device). The base
  // moves in the plane: omega = (0, 0, w), alpha = (0, 0, w_dot), a0 = (v_dot, v w, g).
  const S g =
      with_gravity ? L.get([](const Model& m, const Data&) { return m.gravity(); }) : S(0.0);
  S v = 0.0, w = 0.0, vd = 0.0, wd = 0.0;
  if (!model.fixed_base()) {
    v = br.kv * (eta[0] + eta[1]);
    w = br.kw * (eta[0] - eta[1]);
    vd = br.kv * (acc(0) + acc(1));
    wd = br.kw * (acc(0) - acc(1));
  }
  const V3T<S> a0{vd, v * w, g};
  // Acceleration of a point p fixed in B: a0 + alpha x p + omega x (omega x p).
  auto point_acc = [&](const V3T<S>& p) -> V3T<S> {
    return {a0.x - wd * p.y - w * w * p.x, a0.y + wd * p.x - w * w * p.y, a0.z};
  };
  // Only the forward force F_x and the yaw moment N_z about the base origin reach the wheels.
  S Fx = 0.0, Nz = 0.0, spin[2] = {0.0, 0.0};
  if (!model.fixed_base()) {
    // Chassis at (c, 0, 0): F = m a(pc), N_z = I_c w_dot + c F_y.
    const S com_offset = L.base(&BaseParams::com_offset);
    const V3T<S> Fc = L.base(&BaseParams::chassis_mass) * point_acc(V3T<S>{com_offset, 0.0, 0.0});
    Fx += Fc.x;
    Nz += L.base(&BaseParams::chassis_yaw_inertia) * wd + com_offset * Fc.y;
    // Wheels at (0, -+b, 0) spinning at theta_dot about y_B: with I_w = diag(I_m, I_s, I_m),
    // N_w = I_w a_w + w_w x I_w w_w = (-I_s theta_dot w, I_s theta_ddot, I_m w_dot).
    const S half_track = L.base(&BaseParams::half_track);
    const S wheel_mass = L.base(&BaseParams::wheel_mass);
    const S spin_inertia = L.base(&BaseParams::wheel_spin_inertia);
    const S motor_inertia = L.base(&BaseParams::motor_inertia);
    for (int k = 0; k < 2; ++k) {
      const S py = k == 0 ? -half_track : half_track;
      const V3T<S> Fw = wheel_mass * point_acc(V3T<S>{0.0, py, 0.0});
      spin[k] = spin_inertia * acc(k);
      Fx += Fw.x;
      Nz += motor_inertia * wd - py * Fw.x;
    }
  }
  if (n > 0) {
    // Forward pass: angular velocity/acceleration and CoM accelerations of every link. a is
    // the acceleration of the chain's current point: joint i's pivot p[i] (a point of link
    // i-1), then next[i] (the next pivot, a point of link i). A prismatic joint keeps the
    // angular motion and adds its Coriolis and sliding terms 2 omega x z qd + z qdd.
    std::array<V3T<S>, kMaxArmLinks> F, N, c, z, p, next;
    p[0] = L.pivot(0);
    V3T<S> om{0.0, 0.0, w}, dom{0.0, 0.0, wd}, a = point_acc(p[0]);
    for (int i = 0; i < n; ++i) {
      z[i] = L.z(i);
      next[i] = L.next_point(i);
      if (i + 1 < n) p[i + 1] = next[i];
      c[i] = L.com(i);
      const S qd = eta[va + i];
      if (L.prismatic(i)) {
        a += S(2.0) * qd * cross(om, z[i]);
        if (kAccel) a += acc(va + i) * z[i];
      } else {
        if (kAccel) {
          dom += acc(va + i) * z[i] + qd * cross(om, z[i]);
        } else {
          dom += qd * cross(om, z[i]);
        }
        om += qd * z[i];
      }
      // omega x (omega x r) = omega (omega . r) - r |omega|^2 (fewer operations than two cross
      // products).
      const S om2 = dot(om, om);
      const V3T<S> r = next[i] - p[i];
      a = a + cross(dom, r) + dot(om, r) * om - om2 * r;
      const V3T<S> rc = c[i] - next[i];
      const V3T<S> ac = a + cross(dom, rc) + dot(om, rc) * om - om2 * rc;
      const Sym3T<S> I = L.inertia(i);
      F[i] = L.link_mass(i) * ac;
      N[i] = I * dom + cross(om, I * om);
    }
    // Backward pass: wrench of links i..n about joint i's pivot p[i], projected on its axis
    // (a moment for a revolute joint, a force for a prismatic one).
    V3T<S> f{0.0, 0.0, 0.0}, nn{0.0, 0.0, 0.0};
    for (int i = n - 1; i >= 0; --i) {
      nn = nn + N[i] + cross(c[i] - p[i], F[i]) + cross(next[i] - p[i], f);
      f += F[i];
      out[va + i] = L.prismatic(i) ? dot(f, z[i]) : dot(nn, z[i]);
      if (kAccel && model.link(i).armature != 0.0)
        out[va + i] +=
            L.get([i](const Model& m, const Data&) { return m.link(i).armature; }) * acc(va + i);
    }
    Fx += f.x;
    Nz += nn.z + p[0].x * f.y - p[0].y * f.x;
  }
  if (!model.fixed_base()) {
    out[0] = br.kv * Fx + br.kw * Nz + spin[0];
    out[1] = br.kv * Fx - br.kw * Nz + spin[1];
  }
}

// Solves A x = b for a small symmetric positive definite A by A = L D L' (L unit lower
// triangular): F (column-major, leading dimension N; only when kFactor) receives L below its
// diagonal and D on it, b is overwritten by x. Plain loops over a compile-time size, which the
// compiler unrolls: at nv <= 10 this is several times faster than a generic blocked
// factorisation (or the same loops with a run-time size), and it never allocates. The work
// happens in local arrays (registers once unrolled); the square-root-free form and the
// substitutions by reciprocal pivots leave one chain of N divisions where the Cholesky form had
// N square roots and 3N divisions in series (those latencies were a fifth of the
// forward-dynamics time). A pivot that is not positive (Mbar not positive definite, or NaN)
// becomes NaN, which propagates to the result and is reported by the rollout.
template <int N, bool kFactor, typename S>
void ldlt_solve(const S* A, S* F, S* b) {
  // Every value goes to its output when it is computed: a copy loop at the end became 16-byte
  // moves of values just stored one by one (a store-forwarding stall per pair).
  S l[N * N], d[N], inv[N], x[N];  // l[j * N + i]: L(i, j), i > j
  for (int j = 0; j < N; ++j) {
    S dj = A[j * N + j];
    for (int k = 0; k < j; ++k) dj -= l[k * N + j] * l[k * N + j] * d[k];
    dj = detail::positive_or_nan(dj);
    d[j] = dj;
    if constexpr (kFactor) F[j * N + j] = dj;
    inv[j] = S(1.0) / dj;
    for (int i = j + 1; i < N; ++i) {
      S s = A[j * N + i];
      for (int k = 0; k < j; ++k) s -= l[k * N + i] * l[k * N + j] * d[k];
      l[j * N + i] = s * inv[j];
      if constexpr (kFactor) F[j * N + i] = l[j * N + i];
    }
  }
  for (int i = 0; i < N; ++i) {  // L y = b, then D z = y
    S s = b[i];
    for (int k = 0; k < i; ++k) s -= l[k * N + i] * x[k];
    x[i] = s;
  }
  for (int i = 0; i < N; ++i) x[i] *= inv[i];
  for (int i = N - 1; i >= 0; --i) {  // L' x = z
    S s = x[i];
    for (int k = i + 1; k < N; ++k) s -= l[i * N + k] * x[k];
    b[i] = x[i] = s;
  }
}

template <bool kFactor, typename S, int... Ns>
void ldlt_solve_dispatch(int n, const S* A, S* F, S* b, std::integer_sequence<int, Ns...>) {
  ((n == Ns + 1 ? (ldlt_solve<Ns + 1, kFactor>(A, F, b), true) : false) || ...);
}

// Smoothed Coulomb plus viscous friction of one channel (dynamics.hpp, friction_torques()).
template <typename S>
S friction_torque(S coulomb, S smoothing_velocity, S viscous, S eta) {
  return coulomb * detail::per_lane(eta / smoothing_velocity, tanh_fast) + viscous * eta;
}

// The right-hand side Mbar eta_dot = sat(tau) - tau_f(eta) + tau_ext - h, lane by lane, then
// the solve (seed eq. 18 for eta_dot). On entry x holds h; on exit eta_dot. Also writes the
// saturated and friction torques when the outputs are given.
template <bool kFactor, typename S>
void solve_accelerations(const Lanes<S>& L, const S* M, const S* eta, const S* tau,
                         const S* tau_external, S* x, std::type_identity_t<S>* M_factor,
                         std::type_identity_t<S>* tau_applied,
                         std::type_identity_t<S>* tau_friction) {
  const int nv = L.structure().nv();
  for (int i = 0; i < nv; ++i) {
    const S lim = L.get([i](const Model& m, const Data&) { return m.torque_limits()(i); });
    const S coulomb = L.get([i](const Model& m, const Data&) { return m.friction(i).coulomb; });
    const S eps =
        L.get([i](const Model& m, const Data&) { return m.friction(i).smoothing_velocity; });
    const S viscous = L.get([i](const Model& m, const Data&) { return m.friction(i).viscous; });
    // A NaN command stays NaN so that the rollout can detect and report it.
    const S ta = detail::clamp_symmetric(tau[i], lim);
    const S tf = friction_torque(coulomb, eps, viscous, eta[i]);
    if (tau_applied != nullptr) tau_applied[i] = ta;
    if (tau_friction != nullptr) tau_friction[i] = tf;
    x[i] = ta - tf + tau_external[i] - x[i];
  }
  ldlt_solve_dispatch<kFactor>(nv, M, M_factor, x, std::make_integer_sequence<int, kMaxV>{});
}

bool same_joint_types(const Model& a, const Model& b) {
  for (int i = 0; i < a.num_links(); ++i)
    if (a.link(i).type != b.link(i).type) return false;
  return true;
}

Lanes<double> one_lane(const Model& model, const Data& data) {
  return {{&model}, {&data}};
}

}  // namespace

const MatV& reduced_mass_matrix(const Model& model, Data& data, const VecQ& q) {
  check_size("reduced_mass_matrix: q", q.size(), model.nq());
  arm_kinematics(model, data, q);
  data.Mbar.setZero(model.nv(), model.nv());
  mass_matrix_from_kinematics(one_lane(model, data), data.Mbar.data());
  return data.Mbar;
}

const VecV& inverse_dynamics(const Model& model, Data& data, const VecQ& q, const VecV& eta,
                             const VecV& eta_dot, bool with_gravity) {
  check_size("inverse_dynamics: q", q.size(), model.nq());
  check_size("inverse_dynamics: eta", eta.size(), model.nv());
  check_size("inverse_dynamics: eta_dot", eta_dot.size(), model.nv());
  arm_kinematics(model, data, q);
  data.tau_id.resize(model.nv());
  rnea_from_kinematics<true>(one_lane(model, data), eta.data(), eta_dot.data(), with_gravity,
                             data.tau_id.data());
  return data.tau_id;
}

const VecV& nonlinear_effects(const Model& model, Data& data, const VecQ& q, const VecV& eta) {
  check_size("nonlinear_effects: q", q.size(), model.nq());
  check_size("nonlinear_effects: eta", eta.size(), model.nv());
  arm_kinematics(model, data, q);
  data.h.resize(model.nv());
  rnea_from_kinematics<false>(one_lane(model, data), eta.data(), nullptr, true, data.h.data());
  return data.h;
}

void friction_torques(const Model& model, const VecV& eta, VecV& tau_f) {
  tau_f.resize(model.nv());
  for (int i = 0; i < model.nv(); ++i) {
    const Friction& f = model.friction(i);
    tau_f(i) = friction_torque(f.coulomb, f.smoothing_velocity, f.viscous, eta(i));
  }
}

void saturate(const Model& model, const VecV& tau_cmd, VecV& tau_sat) {
  tau_sat.resize(model.nv());
  const VecV& lim = model.torque_limits();
  for (int i = 0; i < model.nv(); ++i) tau_sat(i) = detail::clamp_symmetric(tau_cmd(i), lim(i));
}

const VecV& forward_dynamics(const Model& model, Data& data, const VecQ& q, const VecV& eta,
                             const VecV& tau_cmd, const VecV& tau_external) {
  check_size("forward_dynamics: q", q.size(), model.nq());
  check_size("forward_dynamics: eta", eta.size(), model.nv());
  check_size("forward_dynamics: tau", tau_cmd.size(), model.nv());
  check_size("forward_dynamics: tau_external", tau_external.size(), model.nv());
  const int nv = model.nv();
  arm_kinematics(model, data, q);
  const Lanes<double> L = one_lane(model, data);
  data.Mbar.setZero(nv, nv);
  mass_matrix_from_kinematics(L, data.Mbar.data());
  data.h.resize(nv);
  rnea_from_kinematics<false>(L, eta.data(), nullptr, true, data.h.data());
  if (&tau_external != &data.tau_external) data.tau_external = tau_external;
  data.tau_applied.resize(nv);
  data.tau_friction.resize(nv);
  data.M_factor.resize(nv, nv);
  // Solved in place in eta_dot (a local copy cost 2-3 % of an RK4 step): eta and tau_cmd must
  // not be data.eta_dot (dynamics.hpp).
  data.eta_dot = data.h;
  solve_accelerations<true>(L, data.Mbar.data(), eta.data(), tau_cmd.data(),
                            data.tau_external.data(), data.eta_dot.data(), data.M_factor.data(),
                            data.tau_applied.data(), data.tau_friction.data());
  return data.eta_dot;
}

void forward_dynamics_pair(const std::array<DynamicsLane, 2>& lanes) {
  const Model& m0 = *lanes[0].model;
  const int nv = m0.nv();
  if (lanes[0].data == lanes[1].data) {
    throw std::invalid_argument("forward_dynamics_pair: the two lanes share one Data");
  }
  for (int l = 0; l < 2; ++l) {
    const DynamicsLane& d = lanes[static_cast<std::size_t>(l)];
    const Model& m = *d.model;
    if (m.nq() != m0.nq() || m.nv() != nv || m.num_links() != m0.num_links() ||
        m.fixed_base() != m0.fixed_base() || m.arm_v_offset() != m0.arm_v_offset() ||
        !same_joint_types(m, m0)) {
      throw std::invalid_argument(
          "forward_dynamics_pair: the two lanes' models differ in structure (nq " +
          std::to_string(m0.nq()) + " and " + std::to_string(m.nq()) + ", links " +
          std::to_string(m0.num_links()) + " and " + std::to_string(m.num_links()) +
          (same_joint_types(m, m0) ? "" : ", joint types differ") + ")");
    }
    check_size("forward_dynamics_pair: q", d.q->size(), m.nq());
    check_size("forward_dynamics_pair: eta", d.eta->size(), nv);
    check_size("forward_dynamics_pair: tau", d.tau_cmd->size(), nv);
    check_size("forward_dynamics_pair: tau_external", d.tau_external->size(), nv);
    arm_kinematics(m, *d.data, *d.q);
  }
  const Lanes<Lane2> L{{lanes[0].model, lanes[1].model}, {lanes[0].data, lanes[1].data}};
  Lane2 M[kMaxV * kMaxV], eta[kMaxV], tau[kMaxV], ext[kMaxV], x[kMaxV];
  for (int i = 0; i < nv; ++i) {
    eta[i] = Lane2::of((*lanes[0].eta)(i), (*lanes[1].eta)(i));
    tau[i] = Lane2::of((*lanes[0].tau_cmd)(i), (*lanes[1].tau_cmd)(i));
    ext[i] = Lane2::of((*lanes[0].tau_external)(i), (*lanes[1].tau_external)(i));
  }
  for (int i = 0; i < nv * nv; ++i) M[i] = 0.0;
  mass_matrix_from_kinematics(L, M);
  rnea_from_kinematics<false>(L, eta, nullptr, true, x);
  solve_accelerations<false>(L, M, eta, tau, ext, x, nullptr, nullptr, nullptr);
  VecV& out0 = lanes[0].data->eta_dot;
  VecV& out1 = lanes[1].data->eta_dot;
  out0.resize(nv);
  out1.resize(nv);
  for (int i = 0; i < nv; ++i) {
    out0(i) = x[i].lane0();
    out1(i) = x[i].lane1();
  }
}

void base_point_force(const Model& model, const VecQ& q, const Vec3& point_B,
                      const Vec3& force_world, VecV& Q) {
  Q.setZero(model.nv());
  if (model.fixed_base()) return;
  double s, c;
  sin_cos(q(2), &s, &c);
  const Vec3 F(c * force_world.x() + s * force_world.y(),
               -s * force_world.x() + c * force_world.y(), force_world.z());  // B axes
  base_point_wheel_forces(base_rates(model), point_B, F, Q);
}

void end_effector_force(const Model& model, Data& data, const VecQ& q, const Vec3& force_world,
                        VecV& Q) {
  check_size("end_effector_force: q", q.size(), model.nq());
  const int n = model.num_links(), va = model.arm_v_offset();
  Q.setZero(model.nv());
  if (n == 0) return;
  arm_kinematics(model, data, q);
  const Mat3 Rwb = base_pose(model, q).linear();
  const Vec3 F = Rwb.transpose() * force_world;
  const Vec3 p = data.o[n];
  if (!model.fixed_base()) base_point_wheel_forces(base_rates(model), p, F, Q);
  // Joint j: Jv column z_j x (p - p_j) (revolute) or z_j (prismatic).
  for (int j = 0; j < n; ++j) {
    const Vec3& z = data.axis[j];
    Q(va + j) =
        model.link(j).type == JointType::prismatic ? z.dot(F) : z.cross(p - data.pivot[j]).dot(F);
  }
}

double kinetic_energy(const Model& model, Data& data, const VecQ& q, const VecV& eta) {
  reduced_mass_matrix(model, data, q);
  return 0.5 * eta.dot(data.Mbar * eta);
}

double potential_energy(const Model& model, Data& data, const VecQ& q) {
  check_size("potential_energy: q", q.size(), model.nq());
  arm_kinematics(model, data, q);
  double V = 0.0;
  for (int i = 0; i < model.num_links(); ++i)
    V += model.link(i).mass * model.gravity() * data.com[i].z();
  return V;  // chassis and wheels stay at constant height: their potential is a constant 0
}

}  // namespace plant
