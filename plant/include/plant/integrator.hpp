// Fixed-step integrators of the reduced dynamics: state (q, eta), q_dot = S(q) eta and
// eta_dot from forward_dynamics(). The actuator torque is held constant over a step (zero-order
// hold); external generalised forces may depend on time and state and are re-evaluated at every
// stage through a callable `external(t, q, eta, Q)` writing Q (nv).
//
// The plant may step finer than the controller period: call step() several times per control
// update. No allocation: every stage buffer lives in Data. Thread safety: as Data.
#pragma once

#include <array>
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

namespace detail {
// The pieces of one integrator step around its forward-dynamics evaluations, shared by step()
// and step_pair() so that both do exactly the same arithmetic.
constexpr double rk4_stage_time(int s, double dt) {
  return s == 0 ? 0.0 : (s == 3 ? dt : 0.5 * dt);
}
// RK4 stage s input into data.q_tmp, data.v_tmp.
inline void rk4_stage_state(Data& data, const State& state, int s, double dt) {
  if (s == 0) {
    data.q_tmp = state.q;
    data.v_tmp = state.eta;
  } else {
    const double c = rk4_stage_time(s, dt);
    data.q_tmp = state.q + c * data.kq[s - 1];
    data.v_tmp = state.eta + c * data.kv[s - 1];
  }
}
// RK4 stage s output from data.eta_dot: k_s = (S(q_s) eta_s, eta_dot(q_s, eta_s)).
inline void rk4_stage_rates(const Model& model, Data& data, int s) {
  data.kv[s] = data.eta_dot;
  coordinate_rates(model, data.q_tmp, data.v_tmp, data.kq[s]);
}
inline void rk4_combine(Data& data, State& state, double dt) {
  state.q += (dt / 6.0) * (data.kq[0] + 2.0 * data.kq[1] + 2.0 * data.kq[2] + data.kq[3]);
  state.eta += (dt / 6.0) * (data.kv[0] + 2.0 * data.kv[1] + 2.0 * data.kv[2] + data.kv[3]);
  state.t += dt;
}
// Semi-implicit Euler update from data.eta_dot at (state.q, state.eta).
inline void semi_implicit_euler_update(const Model& model, Data& data, State& state, double dt) {
  state.eta += dt * data.eta_dot;
  coordinate_rates(model, state.q, state.eta, data.kq[0]);
  state.q += dt * data.kq[0];
  state.t += dt;
}
}  // namespace detail

/// Advances `state` by dt seconds with the actuator command tau (nv) held constant.
template <typename External = NoExternalForces>
void step(const Model& model, Data& data, Integrator method, double dt, State& state,
          const VecV& tau, const External& external = External{}) {
  VecV& Q = data.tau_external;  // reused as the stage buffer of external forces
  if (method == Integrator::kSemiImplicitEuler) {
    external(state.t, state.q, state.eta, Q);
    forward_dynamics(model, data, state.q, state.eta, tau, Q);
    detail::semi_implicit_euler_update(model, data, state, dt);
    return;
  }
  // RK4 on y = (q, eta): k_i = (S(q_i) eta_i, eta_dot(q_i, eta_i)).
  for (int s = 0; s < 4; ++s) {
    detail::rk4_stage_state(data, state, s, dt);
    external(state.t + detail::rk4_stage_time(s, dt), data.q_tmp, data.v_tmp, Q);
    // forward_dynamics() reads Q = data.tau_external and v_tmp in place (it writes neither).
    forward_dynamics(model, data, data.q_tmp, data.v_tmp, tau, Q);
    detail::rk4_stage_rates(model, data, s);
  }
  detail::rk4_combine(data, state, dt);
}

/// One plant of step_pair(): the arguments of step() for one state.
template <typename External = NoExternalForces>
struct StepLane {
  const Model* model;
  Data* data;  ///< distinct per lane
  State* state;
  const VecV* tau;
  const External* external;
};

/// step() of two plants at once, their forward dynamics evaluated together
/// (forward_dynamics_pair()): each lane's state afterwards is bit-identical to step() of that
/// lane alone; only the dynamics run in SIMD lanes (the stage bookkeeping, external forces and
/// coordinate rates run per lane). The models may differ in parameters, not in structure
/// (forward_dynamics_pair()). Unlike step(), it leaves Mbar, h, M_factor, tau_applied and
/// tau_friction of each Data as they were (forward_dynamics_pair() does not write them).
template <typename External = NoExternalForces>
void step_pair(Integrator method, double dt, const std::array<StepLane<External>, 2>& lanes) {
  auto fd_lane = [&](int l, const VecQ& q, const VecV& eta) {
    const StepLane<External>& x = lanes[static_cast<std::size_t>(l)];
    return DynamicsLane{x.model, x.data, &q, &eta, x.tau, &x.data->tau_external};
  };
  if (method == Integrator::kSemiImplicitEuler) {
    for (const StepLane<External>& x : lanes) {
      (*x.external)(x.state->t, x.state->q, x.state->eta, x.data->tau_external);
    }
    forward_dynamics_pair({fd_lane(0, lanes[0].state->q, lanes[0].state->eta),
                           fd_lane(1, lanes[1].state->q, lanes[1].state->eta)});
    for (const StepLane<External>& x : lanes) {
      detail::semi_implicit_euler_update(*x.model, *x.data, *x.state, dt);
    }
    return;
  }
  for (int s = 0; s < 4; ++s) {
    for (const StepLane<External>& x : lanes) {
      detail::rk4_stage_state(*x.data, *x.state, s, dt);
      (*x.external)(x.state->t + detail::rk4_stage_time(s, dt), x.data->q_tmp, x.data->v_tmp,
                    x.data->tau_external);
    }
    forward_dynamics_pair({fd_lane(0, lanes[0].data->q_tmp, lanes[0].data->v_tmp),
                           fd_lane(1, lanes[1].data->q_tmp, lanes[1].data->v_tmp)});
    for (const StepLane<External>& x : lanes) detail::rk4_stage_rates(*x.model, *x.data, s);
  }
  for (const StepLane<External>& x : lanes) detail::rk4_combine(*x.data, *x.state, dt);
}

}  // namespace plant
