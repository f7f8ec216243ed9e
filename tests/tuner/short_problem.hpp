// A short tuning problem shared by the engine tests: FOSMC with three tuned gains, 0.3 s
// rollouts, a nominal and a noisy tuning scenario (common random numbers matter), a held-out
// payload scenario.
#pragma once

#include "tuner/evaluator.hpp"

namespace tuner {

inline TuningProblem short_problem() {
  TuningProblem p;
  p.controller_type = "fosmc";
  p.tuned = {"lambda_arm", "k_arm", "lambda_wheel"};
  p.simulation.duration = 0.3;
  Scenario nominal;
  nominal.name = "nominal";
  Scenario noisy;
  noisy.name = "noise";
  noisy.noise.joint_angle = 1e-3;
  noisy.noise.joint_rate = 1e-2;
  p.scenarios = {nominal, noisy};
  Scenario payload;
  payload.name = "payload";
  payload.payload_mass = 0.3;
  p.validation = {payload};
  p.job_seed = 7;
  return p;
}

}  // namespace tuner
