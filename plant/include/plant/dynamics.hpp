// Lagrangian dynamics of the mobile manipulator (seed eq. 15-18).
//
// Full model in q (size nq):           M(q) q_ddot + C(q, q_dot) q_dot + G(q) = B tau + A' lambda
// with the Pfaffian constraints A(q) q_dot = 0 and q_dot = S(q) eta. Reduced model in the
// independent velocities eta (size nv):
//     Mbar(q) eta_dot + Cbar(q, eta) eta + Gbar(q) = tau - tau_friction + tau_external,
//     Mbar = S'MS,  Cbar = S'(M S_dot + C S),  Gbar = S'G,  S'B = I,  S'A' = 0.
//
// Two independent algorithms compute these terms and the tests cross-check them:
//  * The Lagrangian path (christoffel.cpp): M(q) = sum_k m_k Jv_k'Jv_k + Jw_k' I_k Jw_k from the
//    link Jacobians (seed eq. 16), G = dV/dq from the potential (eq. 17), C from the
//    Christoffel symbols of M with dM/dq computed exactly by forward-mode automatic
//    differentiation (no finite differences). Used for the matrices Cbar (skew-symmetry) and
//    for validation; cost grows like nq^3.
//  * The recursive path (dynamics.cpp), used in every simulation step: Mbar from the link
//    Jacobians in the base frame, and Cbar eta + Gbar from a Newton-Euler recursion run in the
//    instantaneous base frame. It yields exactly the vector C q_dot of the Christoffel form
//    (the identity C q_dot = M_dot q_dot - 1/2 d(q_dot'M q_dot)/dq holds for any exact
//    method), at a fraction of the cost.
//
// Units: SI (m, rad, kg, s, N m). Sizes as stated per function; sizes are checked and a wrong
// size throws std::invalid_argument "expected N, got M". Functions taking Data never allocate.
// Thread safety: reentrant given distinct Data; Model is shared read-only.
#pragma once

#include <array>

#include "plant/data.hpp"
#include "plant/model.hpp"

namespace plant {

// ---------------------------------------------------------------- recursive (fast) path ----

/// Mbar(q) (nv x nv) into data.Mbar from the link Jacobians with respect to eta, expressed in
/// the base frame (Mbar does not depend on x, y, phi or the wheel angles). Seed eq. 16.
const MatV& reduced_mass_matrix(const Model& model, Data& data, const VecQ& q);

/// Reduced inverse dynamics S' tau_full = Mbar eta_dot + Cbar eta + [Gbar if with_gravity]
/// (nv) by a Newton-Euler recursion. Result in data.tau_id.
const VecV& inverse_dynamics(const Model& model, Data& data, const VecQ& q, const VecV& eta,
                             const VecV& eta_dot, bool with_gravity = true);

/// Cbar(q, eta) eta + Gbar(q) (nv) into data.h.
const VecV& nonlinear_effects(const Model& model, Data& data, const VecQ& q, const VecV& eta);

/// Friction torques (nv) opposing eta: coulomb tanh(eta / eps) + viscous eta, per channel.
void friction_torques(const Model& model, const VecV& eta, VecV& tau_f);

/// Saturates commanded torques to the model's limits (nv).
void saturate(const Model& model, const VecV& tau_cmd, VecV& tau_sat);

/// Forward dynamics: eta_dot (nv) = Mbar^-1 (sat(tau_cmd) - tau_friction + tau_external - h).
/// tau_external: generalised external forces (nv), e.g. from wind or surface resistance.
/// Results and intermediate terms are kept in data (tau_applied, tau_friction, eta_dot).
/// eta and tau_cmd must not be data.eta_dot (it is written before they are read).
const VecV& forward_dynamics(const Model& model, Data& data, const VecQ& q, const VecV& eta,
                             const VecV& tau_cmd, const VecV& tau_external);

/// One state of forward_dynamics_pair(): the arguments of forward_dynamics().
struct DynamicsLane {
  const Model* model;
  Data* data;
  const VecQ* q;
  const VecV* eta;
  const VecV* tau_cmd;
  const VecV* tau_external;
};

/// forward_dynamics() of two states at once, each with its own model and Data: lane l's
/// result goes to lanes[l].data->eta_dot (nv), bit-identical to forward_dynamics() of that
/// lane alone (the same code, instantiated for two doubles per SSE2 register: every operation
/// is the IEEE operation of each lane). One call took 331-342 ns where two forward_dynamics()
/// calls took 450-643 ns (bench_plant, docs/plant.md); the kinematics stay scalar per lane. The
/// models may differ in parameters (masses, friction, limits), not in structure (nq, nv,
/// links, fixed base): otherwise std::invalid_argument. Of the other results in Data only the
/// kinematics are updated (not Mbar, h, M_factor, tau_applied, tau_friction, tau_external).
/// The two Data must be distinct.
void forward_dynamics_pair(const std::array<DynamicsLane, 2>& lanes);

/// Generalised force (nv) of a world-frame force `force_world` (N) applied at `point_B` (m),
/// a point fixed in the base frame B: Q = Jv(point)' F. Zero for a fixed base.
void base_point_force(const Model& model, const VecQ& q, const Eigen::Vector3d& point_B,
                      const Eigen::Vector3d& force_world, VecV& Q);

/// Generalised force (nv) of a world-frame force (N) applied at the end-effector origin.
void end_effector_force(const Model& model, Data& data, const VecQ& q,
                        const Eigen::Vector3d& force_world, VecV& Q);

/// Kinetic energy 1/2 eta' Mbar eta (J).
double kinetic_energy(const Model& model, Data& data, const VecQ& q, const VecV& eta);
/// Potential energy sum_k m_k g z_k (J), seed eq. 17, with z measured from the axle height.
double potential_energy(const Model& model, Data& data, const VecQ& q);

// ------------------------------------------------------------ Lagrangian (exact) path ------

/// Full mass matrix M(q) (nq x nq) in world coordinates, seed eq. 16.
MatQ mass_matrix(const Model& model, const VecQ& q);
/// Gravity vector G(q) = dV/dq (nq), seed eq. 17.
VecQ gravity_vector(const Model& model, const VecQ& q);
/// Coriolis/centrifugal matrix C(q, q_dot) (nq x nq) from the Christoffel symbols of M,
/// C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) q_dot_k, with dM/dq exact (AD).
MatQ coriolis_matrix(const Model& model, const VecQ& q, const VecQ& q_dot);
/// dM/dt along q_dot (nq x nq), exact.
MatQ mass_matrix_dot(const Model& model, const VecQ& q, const VecQ& q_dot);

/// Reduced terms built from the full ones: Mbar = S'MS, Cbar = S'(M S_dot + C S), Gbar = S'G.
struct ReducedTerms {
  MatV Mbar, Cbar, Mbar_dot;
  VecV Gbar;
};
ReducedTerms reduced_terms_lagrangian(const Model& model, const VecQ& q, const VecV& eta);

}  // namespace plant
