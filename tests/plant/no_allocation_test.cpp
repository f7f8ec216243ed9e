// The simulation step must not allocate (DESIGN: no rollout allocates in its inner loop).
// This executable replaces the global operator new with a counting one (tests/support).
#include <gtest/gtest.h>

#include "../support/counting_new.hpp"
#include "plant/disturbance.hpp"
#include "plant/integrator.hpp"
#include "plant/model.hpp"

namespace plant {
namespace {

TEST(NoAllocation, Rk4AndEulerStepsWithEnvironmentDoNotAllocate) {
  const Model m(default_description());
  Data data(m);
  State s = zero_state(m);
  s.eta.setConstant(0.5);
  Environment env;
  env.has_wind = true;
  env.wind.profile = Wind::Profile::kRandom;
  env.wind.gust_amplitude = 2.0;
  env.has_surface = true;
  env.surface = SurfaceMap::seed_tile_carpet_sand();
  env.end_effector_force = Eigen::Vector3d(0, 0, -1);
  const VecV tau = VecV::Constant(m.nv(), 0.3);
  const EnvironmentForces ext{&m, &data, &env};
  SensorNoise noise;
  noise.position = 0.01;
  common::Rng rng(1);
  VecQ qm = s.q;
  VecV vm = s.eta;
  const long before = test_support::allocation_count();
  for (int k = 0; k < 1000; ++k) {
    step(m, data, Integrator::kRk4, 1e-3, s, tau, ext);
    step(m, data, Integrator::kSemiImplicitEuler, 1e-3, s, tau, ext);
    qm = s.q;
    vm = s.eta;
    add_sensor_noise(m, noise, rng, qm, vm);
  }
  EXPECT_EQ(test_support::allocation_count() - before, 0);
  EXPECT_TRUE(s.q.allFinite());
}

}  // namespace
}  // namespace plant
