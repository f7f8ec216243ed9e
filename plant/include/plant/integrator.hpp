// Fixed-step integrators of the reduced dynamics: state (q, eta), q_dot = S(q) eta and
// eta_dot from forward_dynamics(). The actuator torque is held constant over a step (zero-order
// hold); external generalised forces may depend on time and state and are re-evaluated at every
// stage through a callable `external(t, q, eta, Q)` writing Q (nv).
//
// The plant may step finer than the controller period: call step() several times per control
// update. No allocation: every stage buffer lives in Data. Thread safety: as Data.
#pragma once

#include <string>

#include "plant/data.hpp"
#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"
#include "plant/model.hpp"

namespace plant {

/// Simulation state. q: nq, eta: nv, t in s.
struct State {
  VecQ q;
  VecV eta;
  double t = 0.0;
};

/// A zero state of the right sizes for `model`.
State zero_state(const Model& model);

enum class Integrator {
  kRk4,               ///< classical 4th-order Runge-Kutta (default)
  kSemiImplicitEuler  ///< eta += dt eta_dot(q, eta); q += dt S(q) eta_new (symplectic Euler)
};

/// Parses "rk4" / "semi_implicit_euler"; throws std::invalid_argument naming the choices.
Integrator integrator_from_string(const std::string& name);
std::string to_string(Integrator integrator);

/// No external forces.
struct NoExternalForces {
  void operator()(double, const VecQ&, const VecV&, VecV& Q) const { Q.setZero(); }
};

/// Advances `state` by dt seconds with the actuator command tau (nv) held constant.
template <typename External = NoExternalForces>
void step(const Model& model, Data& data, Integrator method, double dt, State& state,
          const VecV& tau, const External& external = External{}) {
  VecV& Q = data.tau_external;  // reused as the stage buffer of external forces
  if (method == Integrator::kSemiImplicitEuler) {
    external(state.t, state.q, state.eta, Q);
    forward_dynamics(model, data, state.q, state.eta, tau, Q);
    state.eta += dt * data.eta_dot;
    coordinate_rates(model, state.q, state.eta, data.kq[0]);
    state.q += dt * data.kq[0];
    state.t += dt;
    return;
  }
  // RK4 on y = (q, eta): k_i = (S(q_i) eta_i, eta_dot(q_i, eta_i)).
  const double c[4] = {0.0, 0.5 * dt, 0.5 * dt, dt};
  for (int s = 0; s < 4; ++s) {
    if (s == 0) {
      data.q_tmp = state.q;
      data.v_tmp = state.eta;
    } else {
      data.q_tmp = state.q + c[s] * data.kq[s - 1];
      data.v_tmp = state.eta + c[s] * data.kv[s - 1];
    }
    external(state.t + c[s], data.q_tmp, data.v_tmp, Q);
    // forward_dynamics() reads Q = data.tau_external and v_tmp in place (it writes neither).
    forward_dynamics(model, data, data.q_tmp, data.v_tmp, tau, Q);
    data.kv[s] = data.eta_dot;
    coordinate_rates(model, data.q_tmp, data.v_tmp, data.kq[s]);
  }
  state.q += (dt / 6.0) * (data.kq[0] + 2.0 * data.kq[1] + 2.0 * data.kq[2] + data.kq[3]);
  state.eta += (dt / 6.0) * (data.kv[0] + 2.0 * data.kv[1] + 2.0 * data.kv[2] + data.kv[3]);
  state.t += dt;
}

}  // namespace plant
