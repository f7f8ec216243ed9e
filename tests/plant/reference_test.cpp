// Base references: the start-up ramp (time warp of the full-speed path) against closed forms and
// finite differences, and the step profile against the plain path.
#include <gtest/gtest.h>

#include <cmath>

#include "plant/reference.hpp"

namespace {

using plant::BaseReference;

BaseReference circle(BaseReference::Start start) {
  BaseReference r;
  r.kind = BaseReference::Kind::kCircle;
  r.speed = 0.5;
  r.radius = 2.0;
  r.heading = 0.3;
  r.start_profile = start;
  return r;
}

TEST(BaseReferenceRamp, DurationIsTheLongerOfTheAccelerationAndJerkLimits) {
  BaseReference r;
  r.speed = 0.5;
  r.max_acceleration = 1.0;
  r.max_jerk = 5.0;
  // 1.5 v / a = 0.75 s; sqrt(6 v / j) = sqrt(0.6) = 0.7746 s.
  EXPECT_DOUBLE_EQ(r.ramp_time(), std::sqrt(0.6));
  r.max_jerk = 100.0;
  EXPECT_DOUBLE_EQ(r.ramp_time(), 0.75);
  r.start_profile = BaseReference::Start::kStep;
  EXPECT_EQ(r.ramp_time(), 0.0);
  r.start_profile = BaseReference::Start::kRamp;
  r.kind = BaseReference::Kind::kHold;
  EXPECT_EQ(r.ramp_time(), 0.0);
}

TEST(BaseReferenceRamp, StartsAtRestAndRespectsTheAccelerationAndJerkBounds) {
  for (auto kind : {BaseReference::Kind::kStraight, BaseReference::Kind::kCircle,
                    BaseReference::Kind::kFigureEight}) {
    BaseReference r = circle(BaseReference::Start::kRamp);
    r.kind = kind;
    r.speed = 1.0;
    r.radius = 3.0;
    const double T = r.ramp_time();
    ASSERT_GT(T, 0.0);
    const auto s0 = r.sample(0.0);
    EXPECT_EQ(s0.speed, 0.0) << plant::to_string(kind);
    EXPECT_EQ(s0.v.norm(), 0.0);
    EXPECT_EQ(s0.a.norm(), 0.0);  // tau'' = 0 at u = 0
    // At rest the heading is the path tangent at its start (where the base is about to go).
    BaseReference step = r;
    step.start_profile = BaseReference::Start::kStep;
    EXPECT_NEAR(std::remainder(s0.heading - step.sample(0.0).heading, 2 * M_PI), 0.0, 1e-12);
    double max_tangential_a = 0.0, max_tangential_j = 0.0;
    for (int k = 0; k <= 2000; ++k) {
      const double t = T * k / 2000.0;
      const auto s = r.sample(t);
      const double u = t / T;
      // Speed scale tau' = 3u^2 - 2u^3 of the straight/circle paths at constant speed.
      if (kind != BaseReference::Kind::kFigureEight) {
        EXPECT_NEAR(s.speed, r.speed * u * u * (3 - 2 * u), 1e-12);
      }
      max_tangential_a = std::max(max_tangential_a, std::abs(s.speed_dot));
      if (kind == BaseReference::Kind::kStraight)
        max_tangential_j = std::max(max_tangential_j, s.j.norm());
    }
    if (kind != BaseReference::Kind::kFigureEight) {
      EXPECT_LE(max_tangential_a, r.max_acceleration * (1 + 1e-9));
      EXPECT_NEAR(max_tangential_a, 1.5 * r.speed / T, 1e-3 * r.max_acceleration);
    }
    if (kind == BaseReference::Kind::kStraight) {
      EXPECT_LE(max_tangential_j, r.max_jerk * (1 + 1e-9));
    }
  }
}

TEST(BaseReferenceRamp, DerivativesMatchFiniteDifferencesOfThePosition) {
  for (auto kind : {BaseReference::Kind::kStraight, BaseReference::Kind::kCircle,
                    BaseReference::Kind::kFigureEight}) {
    BaseReference r = circle(BaseReference::Start::kRamp);
    r.kind = kind;
    const double h = 1e-5;
    for (double t : {0.05, 0.3, 0.6, 0.9, 1.7}) {
      const auto m = r.sample(t - h), c = r.sample(t), p = r.sample(t + h);
      EXPECT_LT((c.v - (p.p - m.p) / (2 * h)).norm(), 1e-8) << plant::to_string(kind) << " t=" << t;
      EXPECT_LT((c.a - (p.v - m.v) / (2 * h)).norm(), 1e-7) << plant::to_string(kind) << " t=" << t;
      EXPECT_LT((c.j - (p.a - m.a) / (2 * h)).norm(), 1e-6) << plant::to_string(kind) << " t=" << t;
    }
  }
}

TEST(BaseReferenceRamp, AfterTheRampThePathIsTheFullSpeedPathDelayedByHalfTheRamp) {
  const BaseReference ramp = circle(BaseReference::Start::kRamp);
  const BaseReference step = circle(BaseReference::Start::kStep);
  const double T = ramp.ramp_time();
  for (double t : {T, T + 0.4, T + 3.0}) {
    const auto a = ramp.sample(t), b = step.sample(t - 0.5 * T);
    EXPECT_LT((a.p - b.p).norm(), 1e-12);
    EXPECT_LT((a.v - b.v).norm(), 1e-12);
    EXPECT_NEAR(a.yaw_rate, b.yaw_rate, 1e-12);
  }
}

TEST(BaseReferenceRamp, StepProfileIsThePlainPathFromTimeZero) {
  BaseReference r;
  r.kind = BaseReference::Kind::kStraight;
  r.speed = 0.7;
  r.start_profile = BaseReference::Start::kStep;
  const auto s = r.sample(0.0);
  EXPECT_EQ(s.speed, 0.7);
  EXPECT_EQ(r.sample(2.0).p.x(), 1.4);
}

TEST(BaseReferenceRamp, InvalidLimitsAreNamed) {
  BaseReference r;
  std::string why;
  EXPECT_TRUE(r.IsValid(&why));
  r.max_acceleration = 0.0;
  EXPECT_FALSE(r.IsValid(&why));
  EXPECT_NE(why.find("max_acceleration"), std::string::npos);
  r.max_acceleration = 1.0;
  r.max_jerk = -1.0;
  EXPECT_FALSE(r.IsValid(&why));
  EXPECT_NE(why.find("max_jerk"), std::string::npos);
  EXPECT_THROW(plant::base_start_from_string("smooth"), std::invalid_argument);
}

}  // namespace
