// bench_plant: one reduced forward-dynamics evaluation and one RK4 step of the default preset,
// plus the exact Lagrangian (Christoffel) path for comparison. Run:
//   build/bin/bench_plant --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "plant/disturbance.hpp"
#include "plant/dynamics.hpp"
#include "plant/integrator.hpp"
#include "plant/model.hpp"

namespace {

plant::State moving_state(const plant::Model& m) {
  plant::State s = plant::zero_state(m);
  for (int i = 0; i < m.nv(); ++i) s.eta(i) = 0.3 + 0.1 * i;
  for (int i = 0; i < m.nq(); ++i) s.q(i) = 0.2 * i;
  return s;
}

void BM_ForwardDynamics(benchmark::State& st) {
  const plant::Model m(plant::default_description());
  plant::Data d(m);
  plant::State s = moving_state(m);
  const plant::VecV tau = plant::VecV::Constant(m.nv(), 0.5), ext = plant::VecV::Zero(m.nv());
  for (auto _ : st) {
    benchmark::DoNotOptimize(plant::forward_dynamics(m, d, s.q, s.eta, tau, ext).data());
    s.q(5) += 1e-9;  // defeat caching by the compiler
  }
}
BENCHMARK(BM_ForwardDynamics);

// Two different states per iteration: forward_dynamics() twice (TwoStates) against one
// forward_dynamics_pair() (Pair), side by side.
template <bool kPair>
void two_states(benchmark::State& st) {
  const plant::Model m(plant::default_description());
  plant::Data d0(m), d1(m);
  plant::State s0 = moving_state(m), s1 = moving_state(m);
  s1.q(6) += 0.3;
  s1.eta *= -0.5;
  const plant::VecV tau = plant::VecV::Constant(m.nv(), 0.5), ext = plant::VecV::Zero(m.nv());
  const std::array<plant::DynamicsLane, 2> lanes{
      {{&m, &d0, &s0.q, &s0.eta, &tau, &ext}, {&m, &d1, &s1.q, &s1.eta, &tau, &ext}}};
  for (auto _ : st) {
    if (kPair) {
      plant::forward_dynamics_pair(lanes);
    } else {
      plant::forward_dynamics(m, d0, s0.q, s0.eta, tau, ext);
      plant::forward_dynamics(m, d1, s1.q, s1.eta, tau, ext);
    }
    benchmark::DoNotOptimize(d0.eta_dot.data());
    benchmark::DoNotOptimize(d1.eta_dot.data());
    s0.q(5) += 1e-9;  // defeat caching
    s1.q(5) += 1e-9;
  }
}
void BM_ForwardDynamicsTwoStates(benchmark::State& st) {
  two_states<false>(st);
}
BENCHMARK(BM_ForwardDynamicsTwoStates);
void BM_ForwardDynamicsPair(benchmark::State& st) {
  two_states<true>(st);
}
BENCHMARK(BM_ForwardDynamicsPair);

void BM_Rk4Step(benchmark::State& st) {
  const plant::Model m(plant::default_description());
  plant::Data d(m);
  plant::State s = moving_state(m);
  const plant::VecV tau = plant::VecV::Constant(m.nv(), 0.1);
  for (auto _ : st) {
    plant::step(m, d, plant::Integrator::kRk4, 1e-3, s, tau);
    benchmark::DoNotOptimize(s.q.data());
  }
}
BENCHMARK(BM_Rk4Step);

void BM_Rk4StepWithWindAndSurface(benchmark::State& st) {
  const plant::Model m(plant::default_description());
  plant::Data d(m);
  plant::State s = moving_state(m);
  plant::Environment env;
  env.has_wind = true;
  env.has_surface = true;
  env.surface = plant::SurfaceMap::seed_tile_carpet_sand();
  const plant::VecV tau = plant::VecV::Constant(m.nv(), 0.1);
  const plant::EnvironmentForces ext{&m, &d, &env};
  for (auto _ : st) {
    plant::step(m, d, plant::Integrator::kRk4, 1e-3, s, tau, ext);
    benchmark::DoNotOptimize(s.q.data());
  }
}
BENCHMARK(BM_Rk4StepWithWindAndSurface);

void BM_LagrangianReducedTerms(benchmark::State& st) {
  const plant::Model m(plant::default_description());
  plant::State s = moving_state(m);
  for (auto _ : st) {
    auto t = plant::reduced_terms_lagrangian(m, s.q, s.eta);
    benchmark::DoNotOptimize(t.Cbar.data());
  }
}
BENCHMARK(BM_LagrangianReducedTerms);

}  // namespace

BENCHMARK_MAIN();
