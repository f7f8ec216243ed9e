// bench_controllers: one FOSMC control step (GL memory 1000, Oustaloup, default = sum of
// exponentials) and one 2 s rollout at
// 1 kHz of RBF-FOSMC on the default plant with the default operator settings. Run:
//   build/bin/bench_controllers --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// The rollout benchmarks also report, as counters, how far the default short-memory operator
// is from full memory on the same rollout (max torque difference, N m, and joint RMSE ratio).
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "controllers/controller.hpp"
#include "plant/model.hpp"
#include "tuner/pruning.hpp"
#include "tuner/rollout.hpp"

namespace {

const plant::Model& model() {
  static const plant::Model m(plant::default_description());
  return m;
}

void fosmc_step(benchmark::State& st, controllers::FractionalSettings::Method method, int memory) {
  controllers::ControllerSettings cs;
  cs.rbf.enabled = true;
  cs.fractional.method = method;
  cs.fractional.memory_length = memory;
  const auto c = controllers::make_controller("fosmc", model(), cs);
  auto s = c->make_state(c->default_params());
  controllers::ControlInput in = controllers::ControlInput::zeros(model());
  in.q(5) = 0.3;
  in.q(6) = 0.6;
  in.q(7) = -0.5;
  in.q_ref(2) = 0.31;
  plant::BaseReference base;
  base.speed = 0.5;
  plant::VecV tau;
  for (int k = 0; k < 1200; ++k) {  // fill the memory window
    in.t = k * 1e-3;
    in.base = base.sample(in.t);
    c->compute(*s, in, tau);
  }
  for (auto _ : st) {
    in.q(5) += 1e-9;
    c->compute(*s, in, tau);
    benchmark::DoNotOptimize(tau.data());
  }
}
void BM_FosmcStepGL1000(benchmark::State& st) {
  fosmc_step(st, controllers::FractionalSettings::GrunwaldLetnikov, 1000);
}
BENCHMARK(BM_FosmcStepGL1000);
void BM_FosmcStepOustaloup(benchmark::State& st) {
  fosmc_step(st, controllers::FractionalSettings::Oustaloup, 0);
}
BENCHMARK(BM_FosmcStepOustaloup);
void BM_FosmcStepDefault(benchmark::State& st) {  // sum of exponentials (default settings)
  fosmc_step(st, controllers::ControllerSettings::default_fractional_settings().method, 1000);
}
BENCHMARK(BM_FosmcStepDefault);

// Times one rollout of `c` (default gains) on the default reference under `sc`; trace kept.
void time_rollouts(benchmark::State& st, const controllers::Controller& c,
                   const tuner::Scenario& sc, const tuner::SimulationSettings& sim,
                   tuner::Trace& trace) {
  const controllers::Params p = c.default_params();
  const plant::Model truth = tuner::scenario_plant(model(), sc);
  const tuner::PreparedReference ref =
      tuner::prepare_reference(model(), tuner::default_reference(), sim);
  for (auto _ : st) {
    const auto r = tuner::rollout_prepared(truth, c, p, sc, ref, sim, &trace);
    benchmark::DoNotOptimize(r.metrics.joint_rmse);
  }
}

// range(0): operator (0 = default settings, 1 = GL with memory range(1), 2 = Oustaloup,
// 3 = sum of exponentials with tolerance 10^-range(1)).
void rbf_fosmc_rollout(benchmark::State& st, plant::Integrator integrator) {
  controllers::ControllerSettings cs;
  cs.rbf.enabled = true;
  if (st.range(0) == 1) {
    cs.fractional.method = controllers::FractionalSettings::GrunwaldLetnikov;
    cs.fractional.memory_length = static_cast<int>(st.range(1));
  } else if (st.range(0) == 2) {
    cs.fractional.method = controllers::FractionalSettings::Oustaloup;
  } else if (st.range(0) == 3) {
    cs.fractional.method = controllers::FractionalSettings::SumOfExponentials;
    cs.fractional.soe_tolerance = std::pow(10.0, -static_cast<double>(st.range(1)));
  }
  const auto c = controllers::make_controller("fosmc", model(), cs);
  const controllers::Params p = c->default_params();
  tuner::SimulationSettings sim;
  sim.integrator = integrator;
  const tuner::Scenario sc;
  tuner::Trace trace;
  time_rollouts(st, *c, sc, sim, trace);
  const plant::Model truth = tuner::scenario_plant(model(), sc);
  const tuner::PreparedReference ref =
      tuner::prepare_reference(model(), tuner::default_reference(), sim);
  // Accuracy of the default operator settings against full memory (same rollout).
  controllers::ControllerSettings full = cs;
  full.fractional.method = controllers::FractionalSettings::GrunwaldLetnikov;
  full.fractional.memory_length = 0;
  const auto cf = controllers::make_controller("fosmc", model(), full);
  tuner::Trace tf;
  const auto rf = tuner::rollout_prepared(truth, *cf, p, sc, ref, sim, &tf);
  const auto rd = tuner::rollout_prepared(truth, *c, p, sc, ref, sim, &trace);
  double dtau = 0.0;
  for (int k = 0; k < trace.samples; ++k) {
    dtau = std::max(dtau, (trace.tau_cmd.col(k) - tf.tau_cmd.col(k)).cwiseAbs().maxCoeff());
  }
  st.counters["max_dtau_vs_full_Nm"] = dtau;
  st.counters["joint_rmse_default"] = rd.metrics.joint_rmse;
  st.counters["joint_rmse_full"] = rf.metrics.joint_rmse;
}
// The default RBF-FOSMC rollout through the ideal chain (range(0) = 0) and through the job's
// default drives and sensors (range(0) = 1: plant::Actuation::typical(), Sensing::typical()).
void BM_RbfFosmcRollout2sActuation(benchmark::State& st) {
  controllers::ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto c = controllers::make_controller("fosmc", model(), cs);
  tuner::Scenario sc;
  if (st.range(0) == 1) {
    sc.actuation = plant::Actuation::typical();
    sc.sensing = plant::Sensing::typical();
  }
  tuner::Trace trace;
  time_rollouts(st, *c, sc, tuner::SimulationSettings{}, trace);
}
BENCHMARK(BM_RbfFosmcRollout2sActuation)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1);

void BM_RbfFosmcRollout2sRk4(benchmark::State& st) {
  rbf_fosmc_rollout(st, plant::Integrator::kRk4);
}
BENCHMARK(BM_RbfFosmcRollout2sRk4)
    ->Unit(benchmark::kMillisecond)
    ->Args({0, 0})
    ->Args({1, 200})
    ->Args({1, 1000})
    ->Args({2, 0})
    ->Args({3, 3})
    ->Args({3, 6});
// One 2 s rollout of a controller type with its default parameters on the nominal plant;
// `monitored`: run as the pruning evaluator runs it (tuner::bounded_cost, advanced
// tuner::kPrunePeriods periods at a time with a cost bound after each, into a metrics-only
// trace), with a threshold it never reaches.
void rollout(benchmark::State& st, const char* type, const controllers::ControllerSettings& cs = {},
             bool monitored = false) {
  const auto c = controllers::make_controller(type, model(), cs);
  const controllers::Params p = c->default_params();
  const tuner::SimulationSettings sim;
  const tuner::Scenario sc;
  const plant::Model truth = tuner::scenario_plant(model(), sc);
  const tuner::PreparedReference ref =
      tuner::prepare_reference(model(), tuner::default_reference(), sim);
  const tuner::ObjectiveSpec objective;
  const int period = tuner::rollout_samples(sim) / tuner::kPrunePeriods;
  tuner::Trace trace;
  std::vector<tuner::RolloutResult> results;
  for (auto _ : st) {
    if (monitored) {
      tuner::RolloutRun run(truth, *c, p, sc, ref, sim, trace, false);
      const tuner::BoundedScenario one{&run, &truth, {}};
      const tuner::BoundedCost b =
          tuner::bounded_cost(objective, sim, {&one, 1}, 1e300, period, &results);
      benchmark::DoNotOptimize(b.cost);
    } else {
      const auto r = tuner::rollout_prepared(truth, *c, p, sc, ref, sim, &trace);
      benchmark::DoNotOptimize(r.metrics.joint_rmse);
    }
  }
}

// The default RBF-FOSMC rollout under the pruning evaluator's bounds: their overhead, side by
// side with BM_RbfFosmcRollout2sRk4/0/0 (which records the whole trace).
void BM_RbfFosmcRollout2sRk4PruningMonitor(benchmark::State& st) {
  controllers::ControllerSettings cs;
  cs.rbf.enabled = true;
  rollout(st, "fosmc", cs, true);
}
BENCHMARK(BM_RbfFosmcRollout2sRk4PruningMonitor)->Unit(benchmark::kMillisecond);

// Two candidates' 2 s rollouts (the default gains on the nominal plant, and on the plant with
// the seed's unknown 300 g payload) under the pruning evaluator's bounded_cost(), as above:
// range(0) = 0 evaluates them one after the other (two bounded_cost() calls), 1 together
// (bounded_cost_pair(), which advances them side by side with advance_pair(): both plants'
// dynamics in SIMD lanes). Time per iteration is for both rollouts; the counter s_per_rollout
// is half of it.
void BM_RbfFosmcTwoCandidates2sRk4(benchmark::State& st) {
  controllers::ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto c = controllers::make_controller("fosmc", model(), cs);
  const controllers::Params p = c->default_params();
  const tuner::SimulationSettings sim;
  tuner::Scenario sc[2];
  sc[1].payload_mass = 0.3;
  const plant::Model truth[2] = {tuner::scenario_plant(model(), sc[0]),
                                 tuner::scenario_plant(model(), sc[1])};
  const tuner::PreparedReference ref =
      tuner::prepare_reference(model(), tuner::default_reference(), sim);
  const tuner::ObjectiveSpec objective;
  const int period = tuner::rollout_samples(sim) / tuner::kPrunePeriods;
  tuner::Trace trace[2];
  std::vector<tuner::RolloutResult> results[2];
  const bool together = st.range(0) == 1;
  for (auto _ : st) {
    tuner::RolloutRun r0(truth[0], *c, p, sc[0], ref, sim, trace[0], false);
    tuner::RolloutRun r1(truth[1], *c, p, sc[1], ref, sim, trace[1], false);
    const tuner::BoundedScenario one[2] = {{&r0, &truth[0], {}}, {&r1, &truth[1], {}}};
    if (together) {
      const auto both =
          tuner::bounded_cost_pair(objective, sim,
                                   {tuner::BoundedCandidate{{&one[0], 1}, 1e300, &results[0]},
                                    tuner::BoundedCandidate{{&one[1], 1}, 1e300, &results[1]}},
                                   period);
      benchmark::DoNotOptimize(both[0].cost + both[1].cost);
    } else {
      for (int k = 0; k < 2; ++k) {
        benchmark::DoNotOptimize(
            tuner::bounded_cost(objective, sim, {&one[k], 1}, 1e300, period, &results[k]).cost);
      }
    }
  }
  // Seconds per rollout (Google Benchmark prints it with a unit prefix, e.g. 3.9m = 3.9 ms).
  st.counters["s_per_rollout"] =
      benchmark::Counter(2.0 * static_cast<double>(st.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RbfFosmcTwoCandidates2sRk4)->Unit(benchmark::kMillisecond)->Arg(0)->Arg(1);

void BM_RbfFosmcRollout2sSemiImplicitEuler(benchmark::State& st) {
  rbf_fosmc_rollout(st, plant::Integrator::kSemiImplicitEuler);
}
BENCHMARK(BM_RbfFosmcRollout2sSemiImplicitEuler)->Unit(benchmark::kMillisecond)->Args({0, 0});

}  // namespace

BENCHMARK_MAIN();

// Predictive controllers (predictive.hpp): one control step on the figure-eight (the base MPC
// model changes at every step, so the condensed QP of mpc_smc is rebuilt each time) and one 2 s
// rollout of the default reference. Counters: QP/filter fallbacks of the rollout.
namespace predictive {

void step(benchmark::State& st, const char* type) {
  const auto c = controllers::make_controller(type, model());
  auto s = c->make_state(c->default_params());
  controllers::ControlInput in = controllers::ControlInput::zeros(model());
  in.q(5) = 0.3;
  in.q(6) = 0.6;
  in.q(7) = -0.5;
  in.q_ref(2) = 0.31;
  in.q_ref(3) = 0.6;
  in.q_ref(4) = -0.5;
  plant::BaseReference base;
  base.kind = plant::BaseReference::Kind::kFigureEight;
  base.speed = 0.5;
  plant::VecV tau;
  int k = 0;
  for (; k < 200; ++k) {
    in.t = k * 1e-3;
    in.base = base.sample(in.t);
    c->compute(*s, in, tau);
  }
  for (auto _ : st) {
    in.t = (++k) * 1e-3;
    in.base = base.sample(in.t);
    in.q(5) += 1e-9;
    c->compute(*s, in, tau);
    benchmark::DoNotOptimize(tau.data());
  }
  st.counters["fallbacks"] = static_cast<double>(s->numerical_fallbacks);
}
void BM_MpcSmcStep(benchmark::State& st) {
  step(st, "mpc_smc");
}
BENCHMARK(BM_MpcSmcStep);
void BM_AukfNmpcStep(benchmark::State& st) {
  step(st, "aukf_nmpc");
}
BENCHMARK(BM_AukfNmpcStep);

void BM_MpcSmcRollout2s(benchmark::State& st) {
  rollout(st, "mpc_smc");
}
BENCHMARK(BM_MpcSmcRollout2s)->Unit(benchmark::kMillisecond);
void BM_AukfNmpcRollout2s(benchmark::State& st) {
  rollout(st, "aukf_nmpc");
}
BENCHMARK(BM_AukfNmpcRollout2s)->Unit(benchmark::kMillisecond);

}  // namespace predictive
