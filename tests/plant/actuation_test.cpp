// The actuator and sensor chains (plant/actuation.hpp) against closed forms: the lag's step
// response, the delay as a pure shift, the rate limit's slope, saturation first, and the
// encoder quantisation bound; the shared pose estimator's offset decay, its exact following of
// exact odometry and its noise attenuation sqrt(b / (2 - b)).
#include "plant/actuation.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "common/random.hpp"
#include "plant/kinematics.hpp"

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

TEST(PoseEstimator, GainIsTheFirstOrderPoleOfTheBandwidth) {
  // 1 - exp(-x) loses digits to cancellation at small x; gain_for keeps them (expm1).
  EXPECT_NEAR(PoseEstimator::gain_for(1.0, 1e-3), 1.0 - std::exp(-2.0 * M_PI * 1e-3), 1e-15);
  EXPECT_EQ(PoseEstimator::gain_for(0.0, 1e-3), 0.0);
}

TEST(PoseEstimator, RefusesAFixedBaseAndGainsOutsideTheUnitInterval) {
  EXPECT_THROW(PoseEstimator(one_joint(1.0), 0.5), std::invalid_argument);
  const Model m(default_description());
  EXPECT_THROW(PoseEstimator(m, 0.0), std::invalid_argument);
  EXPECT_THROW(PoseEstimator(m, 1.5), std::invalid_argument);
  EXPECT_NO_THROW(PoseEstimator(m, 1.0));
}

TEST(PoseEstimator, APoseOffsetDecaysAsOneMinusTheGainToTheStep) {
  // At rest the odometry predicts no motion: the estimate's error after a jump of the
  // measurement is the jump times (1 - b)^k.
  const Model m(default_description());
  const double b = PoseEstimator::gain_for(2.0, 1e-3);
  PoseEstimator est(m, b);
  VecQ q = VecQ::Zero(m.nq());
  const VecV eta = VecV::Zero(m.nv());
  est.update(q, eta, 1e-3);
  const Eigen::Vector3d jump(0.01, -0.02, 0.03);
  for (int k = 1; k <= 2000; ++k) {
    q.setZero();
    q.head<3>() = jump;
    est.update(q, eta, 1e-3);
    const Eigen::Vector3d expected = jump * (1.0 - std::pow(1.0 - b, k));
    ASSERT_LT((q.head<3>() - expected).norm(), 1e-15) << "k = " << k;
  }
}

TEST(PoseEstimator, FollowsExactOdometryOnAStraightRunExactly) {
  // Measured pose and wheel rates of a base driving at 1.2 m/s along heading 0.4 rad: the
  // odometry prediction is exact on a straight line, so the estimate is the measured pose.
  const Model m(default_description());
  PoseEstimator est(m, PoseEstimator::gain_for(0.5, 1e-3));
  const double v = 1.2, heading = 0.4, T = 1e-3;
  VecV eta = VecV::Zero(m.nv());
  eta.head<2>() = wheel_rates(m, v, 0.0);
  for (int k = 0; k <= 3000; ++k) {
    VecQ q = VecQ::Zero(m.nq());
    q(0) = 1.0 + v * std::cos(heading) * k * T;
    q(1) = -2.0 + v * std::sin(heading) * k * T;
    q(2) = heading;
    const Eigen::Vector3d truth = q.head<3>();
    est.update(q, eta, T);
    ASSERT_LT((q.head<3>() - truth).norm(), 1e-12) << "k = " << k;
  }
}

TEST(PoseEstimator, AttenuatesWhitePositionNoiseToTheClosedForm) {
  // Stationary first-order filter of white noise: the estimate's variance is b / (2 - b) times
  // the measurement's. With the AR(1) coefficient a = 1 - b the sample variance of N samples
  // has the relative standard error sqrt(2 (1 + a^2) / (N (1 - a^2))) ~ sqrt(2 / (N b)): 0.8 %
  // for N = 10^6 and b = 0.031, i.e. 0.4 % on the standard deviation; 2 % is five of those.
  const Model m(default_description());
  const double b = PoseEstimator::gain_for(5.0, 1e-3), sigma = 0.005;
  PoseEstimator est(m, b);
  const VecV eta = VecV::Zero(m.nv());
  common::Rng rng(7);
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int k = 0; k < 1002000; ++k) {
    VecQ q = VecQ::Zero(m.nq());
    q(0) = sigma * rng.normal();
    est.update(q, eta, 1e-3);
    if (k >= 2000) {  // after the start (60 time constants)
      sum += q(0);
      sum2 += q(0) * q(0);
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(sd / (sigma * std::sqrt(b / (2.0 - b))), 1.0, 0.02);
}

}  // namespace
}  // namespace plant
