// The actuator and sensor chains (plant/actuation.hpp) against closed forms: the lag's step
// response, the delay as a pure shift, the rate limit's slope, saturation first, and the
// encoder quantisation bound.
#include "plant/actuation.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "common/random.hpp"

namespace plant {
namespace {

Model one_joint(double limit) {
  ModelDescription d;
  d.fixed_base = true;
  Link l;
  l.a = 0.5;
  l.mass = 1.0;
  l.com = Eigen::Vector3d(-0.25, 0, 0);
  l.inertia = Eigen::Vector3d(1e-4, 1.0 / 48, 1.0 / 48).asDiagonal();
  l.torque_limit = limit;
  d.links = {l};
  return Model(d);
}

VecV one(double v) {
  VecV x(1);
  x(0) = v;
  return x;
}

TEST(Actuation, IdealChainPassesTheSaturatedCommandThrough) {
  const Model m = one_joint(10.0);
  ActuatorChain a(m, Actuation{}, 1e-3, 1e-3);
  EXPECT_TRUE(a.ideal());
  a.command(one(3.0));
  EXPECT_EQ(a.delivered()(0), 3.0);
  a.command(one(-50.0));
  EXPECT_EQ(a.delivered()(0), -10.0);
}

TEST(Actuation, ALagStepReaches63PercentAtTheTimeConstant) {
  const Model m = one_joint(100.0);
  Actuation spec;
  spec.joints.time_constant = 0.02;  // 20 ms, 20 substeps of 1 ms... over 4 control periods
  const double T = 5e-3, dt = 1e-3;
  ActuatorChain a(m, spec, T, dt);
  a.command(one(0.0));  // the chain starts settled at its first command
  EXPECT_EQ(a.delivered()(0), 0.0);
  for (int s = 0; s < 5; ++s) a.advance_substep();
  double t = 0.0;
  for (int k = 0; k < 4; ++k) {  // step to 1 N m at t = 5 ms, held for 20 ms
    a.command(one(1.0));
    for (int s = 0; s < 5; ++s) {
      a.advance_substep();
      t += dt;
    }
  }
  EXPECT_NEAR(t, 0.02, 1e-15);
  EXPECT_NEAR(a.delivered()(0), 1.0 - std::exp(-1.0), 1e-12);  // 63.2 %
}

TEST(Actuation, ADelayIsAPureShiftOfTheCommands) {
  const Model m = one_joint(1e3);
  Actuation spec;
  spec.joints.delay = 3;
  ActuatorChain a(m, spec, 1e-3, 1e-3);
  for (int k = 0; k < 10; ++k) {
    a.command(one(1.0 + k));
    // u_k = c_{k-3}, and the first command before that.
    EXPECT_EQ(a.delivered()(0), 1.0 + std::max(k - 3, 0)) << k;
  }
}

TEST(Actuation, TheRateLimitBoundsTheSlopeAfterSaturation) {
  const Model m = one_joint(10.0);
  Actuation spec;
  spec.joints.rate_limit = 1000.0;  // N m/s: 1 N m per 1 ms period
  ActuatorChain a(m, spec, 1e-3, 1e-3);
  a.command(one(0.0));
  for (int k = 1; k <= 12; ++k) {
    a.command(one(50.0));  // saturates to 10 N m first
    EXPECT_NEAR(a.delivered()(0), std::min(1.0 * k, 10.0), 1e-12) << k;
  }
}

TEST(Actuation, QuantisationErrorIsAtMostHalfACount) {
  const Model m = one_joint(10.0);
  Sensing s;
  s.joints.counts_per_revolution = 4096;
  const double res = 2 * M_PI / 4096;
  EXPECT_DOUBLE_EQ(s.joints.resolution(), res);
  common::Rng rng(3);
  for (int i = 0; i < 10000; ++i) {
    VecQ q(1);
    q(0) = rng.uniform(-10.0, 10.0);
    const double before = q(0);
    quantise_angles(m, s, q);
    EXPECT_LE(std::abs(q(0) - before), 0.5 * res * (1 + 1e-12));
    EXPECT_NEAR(q(0) / res, std::round(q(0) / res), 1e-9);
  }
}

TEST(Actuation, InvalidSpecsNameTheField) {
  std::string why;
  Actuation a;
  a.wheels.time_constant = -1.0;
  EXPECT_FALSE(a.IsValid(&why));
  EXPECT_EQ(why.rfind("wheels.time_constant", 0), 0u) << why;
  a = Actuation{};
  a.joints.rate_limit = 0.0;
  EXPECT_FALSE(a.IsValid(&why));
  EXPECT_EQ(why.rfind("joints.rate_limit", 0), 0u) << why;
  Sensing s;
  s.joints.delay = -2;
  EXPECT_FALSE(s.IsValid(&why));
  EXPECT_EQ(why.rfind("joints.delay", 0), 0u) << why;
  EXPECT_THROW(ActuatorChain(one_joint(1.0), a, 1e-3, 1e-3), std::invalid_argument);
}

}  // namespace
}  // namespace plant
