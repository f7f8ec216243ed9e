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
#include <utility>

#include "plant/kinematics.hpp"
#include "plant/trig.hpp"
#include "small_vec.hpp"

namespace plant {
namespace {

using detail::column;
using detail::Sym3;
using detail::sym3;
using detail::V3;
using detail::v3;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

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
struct Composite {  // deliberately not zero-initialised: every use assigns all fields
  double m;
  V3 c;
  Sym3 I;
};

// Adds body b into composite a (both about their own centres of mass).
inline void merge(Composite& a, const Composite& b) {
  const double m = a.m + b.m, inv_m = 1.0 / m;
  const V3 c = inv_m * (a.m * a.c + b.m * b.c);
  // Both parallel-axis terms at once: m_a r_a r_a' + m_b r_b r_b' with m_a r_a = -m_b r_b,
  // so the sum is mu d d' (mu = m_a m_b / m, d = c_b - c_a), and likewise for |r|^2.
  const double mu = a.m * b.m * inv_m;
  a.I = a.I + b.I + parallel_axis(mu, b.c - a.c);
  a.c = c;
  a.m = m;
}

// Mbar assuming arm_kinematics() has filled data for this q. Seed eq. 16 in eta, evaluated by
// the composite-rigid-body algorithm: for the unit motion of joint k only the subtree of
// links k..n moves, as one rigid body with the composite inertia (m_k, c_k, I_k); the wrench it
// needs, f_k = m_k z_k x (c_k - o_k) and n_k = I_k z_k about c_k, projected on the axis of
// joint j <= k gives M_jk = z_j . (n_k + (c_k - o_j) x f_k). The base moves the whole robot
// with the twist (v along x_B, w about z_B), mapped to the wheel rates by (kv, kw).
void mass_matrix_from_kinematics(const Model& model, Data& data) {
  const int nv = model.nv(), n = model.num_links(), va = model.arm_v_offset();
  MatV& Mbar = data.Mbar;
  Mbar.setZero(nv, nv);
  std::array<Composite, kMaxArmLinks + 1> sub;  // sub[k]: links k..n-1 (0-based)
  std::array<V3, kMaxArmLinks> f, nn, z, o;
  for (int k = n - 1; k >= 0; --k) {
    Composite body{model.link(k).mass, v3(data.com[k]), sym3(data.inertia_B[k])};
    if (k + 1 < n) merge(body, sub[k + 1]);
    sub[k] = body;
  }
  for (int k = 0; k < n; ++k) {
    z[k] = column(data.R[k], 2);
    o[k] = v3(data.o[k]);
    f[k] = sub[k].m * cross(z[k], sub[k].c - o[k]);
    nn[k] = sub[k].I * z[k];
    for (int j = 0; j <= k; ++j) {
      const double e = dot(z[j], nn[k] + cross(sub[k].c - o[j], f[k]));
      Mbar(va + j, va + k) = e;
      Mbar(va + k, va + j) = e;
    }
  }
  if (model.fixed_base()) return;
  const BaseParams& b = model.base();
  const BaseRates br = base_rates(model);
  // Whole robot as one composite: chassis and two wheels (constant, cached in Data; wheel
  // spin handled separately) and the arm.
  Composite all{data.base_mass, v3(data.base_com), sym3(data.base_inertia)};
  if (n > 0) merge(all, sub[0]);
  // Twist block [v, w]: M_vv = m, M_vw = -m c_y, M_ww = I_zz + m (c_x^2 + c_y^2).
  const double Mvv = all.m, Mvw = -all.m * all.c.y;
  const double Mww = all.I.zz + all.m * (all.c.x * all.c.x + all.c.y * all.c.y);
  const double kv = br.kv, kw = br.kw;
  Mbar(0, 0) = kv * kv * Mvv + 2 * kv * kw * Mvw + kw * kw * Mww + b.wheel_spin_inertia;
  Mbar(1, 1) = kv * kv * Mvv - 2 * kv * kw * Mvw + kw * kw * Mww + b.wheel_spin_inertia;
  Mbar(0, 1) = Mbar(1, 0) = kv * kv * Mvv - kw * kw * Mww;
  // Base-arm coupling: wrench of subtree k for unit joint k motion, seen by the base twist.
  for (int k = 0; k < n; ++k) {
    const double Mv = f[k].x;
    const double Mw = (nn[k] + cross(sub[k].c, f[k])).z;
    Mbar(0, va + k) = Mbar(va + k, 0) = kv * Mv + kw * Mw;
    Mbar(1, va + k) = Mbar(va + k, 1) = kv * Mv - kw * Mw;
  }
}

// Newton-Euler recursion assuming arm_kinematics() has filled data for this q. kAccel = false:
// eta_dot is taken as zero (h = Cbar eta + Gbar) and not read.
template <bool kAccel>
void rnea_from_kinematics(const Model& model, const Data& data, const VecV& eta,
                          const VecV* eta_dot, bool with_gravity, VecV& out) {
  const int nv = model.nv(), n = model.num_links(), va = model.arm_v_offset();
  const BaseRates br = base_rates(model);
  out.resize(nv);
  auto acc = [&](int i) { return kAccel ? (*eta_dot)(i) : 0.0; };
  // Gravity enters as an upward acceleration of the base (the usual RNEA device). The base
  // moves in the plane: omega = (0, 0, w), alpha = (0, 0, w_dot), a0 = (v_dot, v w, g).
  const double g = with_gravity ? model.gravity() : 0.0;
  double v = 0.0, w = 0.0, vd = 0.0, wd = 0.0;
  if (!model.fixed_base()) {
    v = br.kv * (eta(0) + eta(1));
    w = br.kw * (eta(0) - eta(1));
    vd = br.kv * (acc(0) + acc(1));
    wd = br.kw * (acc(0) - acc(1));
  }
  const V3 a0{vd, v * w, g};
  // Acceleration of a point p fixed in B: a0 + alpha x p + omega x (omega x p).
  auto point_acc = [&](const V3& p) -> V3 {
    return {a0.x - wd * p.y - w * w * p.x, a0.y + wd * p.x - w * w * p.y, a0.z};
  };
  // Only the forward force F_x and the yaw moment N_z about the base origin reach the wheels.
  double Fx = 0.0, Nz = 0.0, spin[2] = {0.0, 0.0};
  if (!model.fixed_base()) {
    const BaseParams& b = model.base();
    // Chassis at (c, 0, 0): F = m a(pc), N_z = I_c w_dot + c F_y.
    const V3 Fc = b.chassis_mass * point_acc(V3{b.com_offset, 0.0, 0.0});
    Fx += Fc.x;
    Nz += b.chassis_yaw_inertia * wd + b.com_offset * Fc.y;
    // Wheels at (0, -+b, 0) spinning at theta_dot about y_B: with I_w = diag(I_m, I_s, I_m),
    // N_w = I_w a_w + w_w x I_w w_w = (-I_s theta_dot w, I_s theta_ddot, I_m w_dot).
    for (int k = 0; k < 2; ++k) {
      const double py = k == 0 ? -b.half_track : b.half_track;
      const V3 Fw = b.wheel_mass * point_acc(V3{0.0, py, 0.0});
      spin[k] = b.wheel_spin_inertia * acc(k);
      Fx += Fw.x;
      Nz += b.motor_inertia * wd - py * Fw.x;
    }
  }
  if (n > 0) {
    // Forward pass: angular velocity/acceleration and CoM accelerations of every link.
    std::array<V3, kMaxArmLinks> F, N, c, z;
    std::array<V3, kMaxArmLinks + 1> o;
    o[0] = v3(data.o[0]);
    V3 om{0.0, 0.0, w}, dom{0.0, 0.0, wd}, a = point_acc(o[0]);
    for (int i = 0; i < n; ++i) {
      z[i] = column(data.R[i], 2);
      o[i + 1] = v3(data.o[i + 1]);
      c[i] = v3(data.com[i]);
      const double qd = eta(va + i);
      if (kAccel) {
        dom += acc(va + i) * z[i] + qd * cross(om, z[i]);
      } else {
        dom += qd * cross(om, z[i]);
      }
      om += qd * z[i];
      // omega x (omega x r) = omega (omega . r) - r |omega|^2 (fewer operations than two cross
      // products).
      const double om2 = dot(om, om);
      const V3 r = o[i + 1] - o[i];
      a = a + cross(dom, r) + dot(om, r) * om - om2 * r;
      const V3 rc = c[i] - o[i + 1];
      const V3 ac = a + cross(dom, rc) + dot(om, rc) * om - om2 * rc;
      const Sym3 I = sym3(data.inertia_B[i]);
      F[i] = model.link(i).mass * ac;
      N[i] = I * dom + cross(om, I * om);
    }
    // Backward pass: wrench of links i..n about joint i's origin o[i].
    V3 f{0.0, 0.0, 0.0}, nn{0.0, 0.0, 0.0};
    for (int i = n - 1; i >= 0; --i) {
      nn = nn + N[i] + cross(c[i] - o[i], F[i]) + cross(o[i + 1] - o[i], f);
      f += F[i];
      out(va + i) = dot(nn, z[i]);
    }
    Fx += f.x;
    Nz += nn.z + o[0].x * f.y - o[0].y * f.x;
  }
  if (!model.fixed_base()) {
    out(0) = br.kv * Fx + br.kw * Nz + spin[0];
    out(1) = br.kv * Fx - br.kw * Nz + spin[1];
  }
}

// Solves A x = b for a small symmetric positive definite A by A = L D L' (L unit lower
// triangular): F (column-major, leading dimension N) receives L below its diagonal and D on it,
// b is overwritten by x. Plain loops over a compile-time size, which the compiler unrolls: at
// nv <= 10 this is several times faster than a generic blocked factorisation (or the same loops
// with a run-time size), and it never allocates. The work happens in local arrays (registers
// once unrolled); the square-root-free form and the substitutions by reciprocal pivots leave one
// chain of N divisions where the Cholesky form had N square roots and 3N divisions in series
// (those latencies were a fifth of the forward-dynamics time). A pivot that is not positive
// (Mbar not positive definite, or NaN) becomes NaN, which propagates to the result and is
// reported by the rollout.
template <int N>
void ldlt_solve(const double* A, double* F, double* b) {
  // Every value goes to its output when it is computed: a copy loop at the end became 16-byte
  // moves of values just stored one by one (a store-forwarding stall per pair).
  double l[N * N], d[N], inv[N], x[N];  // l[j * N + i]: L(i, j), i > j
  for (int j = 0; j < N; ++j) {
    double dj = A[j * N + j];
    for (int k = 0; k < j; ++k) dj -= l[k * N + j] * l[k * N + j] * d[k];
    if (!(dj > 0.0)) dj = std::numeric_limits<double>::quiet_NaN();
    F[j * N + j] = d[j] = dj;
    inv[j] = 1.0 / dj;
    for (int i = j + 1; i < N; ++i) {
      double s = A[j * N + i];
      for (int k = 0; k < j; ++k) s -= l[k * N + i] * l[k * N + j] * d[k];
      F[j * N + i] = l[j * N + i] = s * inv[j];
    }
  }
  for (int i = 0; i < N; ++i) {  // L y = b, then D z = y
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= l[k * N + i] * x[k];
    x[i] = s;
  }
  for (int i = 0; i < N; ++i) x[i] *= inv[i];
  for (int i = N - 1; i >= 0; --i) {  // L' x = z
    double s = x[i];
    for (int k = i + 1; k < N; ++k) s -= l[i * N + k] * x[k];
    b[i] = x[i] = s;
  }
}

template <int... Ns>
void ldlt_solve_dispatch(int n, const double* A, double* F, double* b,
                         std::integer_sequence<int, Ns...>) {
  ((n == Ns + 1 ? (ldlt_solve<Ns + 1>(A, F, b), true) : false) || ...);
}

// M_factor receives the L D L' factor of Mbar; b is overwritten by Mbar^-1 b.
void ldlt_solve(const MatV& Mbar, MatV& M_factor, VecV& b) {
  const int n = static_cast<int>(Mbar.rows());
  M_factor.resize(n, n);
  ldlt_solve_dispatch(n, Mbar.data(), M_factor.data(), b.data(),
                      std::make_integer_sequence<int, kMaxV>{});
}

}  // namespace

const MatV& reduced_mass_matrix(const Model& model, Data& data, const VecQ& q) {
  check_size("reduced_mass_matrix: q", q.size(), model.nq());
  arm_kinematics(model, data, q);
  mass_matrix_from_kinematics(model, data);
  return data.Mbar;
}

const VecV& inverse_dynamics(const Model& model, Data& data, const VecQ& q, const VecV& eta,
                             const VecV& eta_dot, bool with_gravity) {
  check_size("inverse_dynamics: q", q.size(), model.nq());
  check_size("inverse_dynamics: eta", eta.size(), model.nv());
  check_size("inverse_dynamics: eta_dot", eta_dot.size(), model.nv());
  arm_kinematics(model, data, q);
  rnea_from_kinematics<true>(model, data, eta, &eta_dot, with_gravity, data.tau_id);
  return data.tau_id;
}

const VecV& nonlinear_effects(const Model& model, Data& data, const VecQ& q, const VecV& eta) {
  check_size("nonlinear_effects: q", q.size(), model.nq());
  check_size("nonlinear_effects: eta", eta.size(), model.nv());
  arm_kinematics(model, data, q);
  rnea_from_kinematics<false>(model, data, eta, nullptr, true, data.h);
  return data.h;
}

void friction_torques(const Model& model, const VecV& eta, VecV& tau_f) {
  tau_f.resize(model.nv());
  for (int i = 0; i < model.nv(); ++i) {
    const Friction& f = model.friction(i);
    tau_f(i) = f.coulomb * tanh_fast(eta(i) / f.smoothing_velocity) + f.viscous * eta(i);
  }
}

void saturate(const Model& model, const VecV& tau_cmd, VecV& tau_sat) {
  tau_sat.resize(model.nv());
  const VecV& lim = model.torque_limits();
  for (int i = 0; i < model.nv(); ++i) {
    const double t = tau_cmd(i);
    // A NaN command stays NaN so that the rollout can detect and report it.
    tau_sat(i) = t > lim(i) ? lim(i) : (t < -lim(i) ? -lim(i) : t);
  }
}

const VecV& forward_dynamics(const Model& model, Data& data, const VecQ& q, const VecV& eta,
                             const VecV& tau_cmd, const VecV& tau_external) {
  check_size("forward_dynamics: q", q.size(), model.nq());
  check_size("forward_dynamics: eta", eta.size(), model.nv());
  check_size("forward_dynamics: tau", tau_cmd.size(), model.nv());
  check_size("forward_dynamics: tau_external", tau_external.size(), model.nv());
  arm_kinematics(model, data, q);
  mass_matrix_from_kinematics(model, data);
  rnea_from_kinematics<false>(model, data, eta, nullptr, true, data.h);
  saturate(model, tau_cmd, data.tau_applied);
  friction_torques(model, eta, data.tau_friction);
  if (&tau_external != &data.tau_external) data.tau_external = tau_external;
  data.eta_dot = data.tau_applied - data.tau_friction + data.tau_external - data.h;
  ldlt_solve(data.Mbar, data.M_factor, data.eta_dot);
  return data.eta_dot;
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
  // Joint j: Jv column z_j x (p - o_j).
  for (int j = 0; j < n; ++j) Q(va + j) = data.R[j].col(2).cross(p - data.o[j]).dot(F);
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
