// plant::sin_cos against libm (an independent implementation): error in units in the last
// place over the documented range, exact special values, and the libm fallback outside it.
#include "plant/trig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

namespace {

// Distance in representable doubles between a and b (same sign assumed near equality; a sign
// change across zero counts both sides).
double ulps(double a, double b) {
  if (a == b) return 0.0;
  auto ordered = [](double v) {
    std::int64_t i;
    std::memcpy(&i, &v, sizeof i);
    return i < 0 ? std::numeric_limits<std::int64_t>::min() - i : i;
  };
  return std::fabs(static_cast<double>(ordered(a) - ordered(b)));
}

struct MaxError {
  double sin = 0.0, cos = 0.0;
  void add(double x) {
    double s, c;
    plant::sin_cos(x, &s, &c);
    sin = std::max(sin, ulps(s, std::sin(x)));
    cos = std::max(cos, ulps(c, std::cos(x)));
  }
};

TEST(SinCos, WithinOneUlpOfLibmOnJointAngles) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-4.0 * M_PI, 4.0 * M_PI);
  MaxError e;
  for (int i = 0; i < 2'000'000; ++i) e.add(u(rng));
  EXPECT_LE(e.sin, 1.0);
  EXPECT_LE(e.cos, 1.0);
}

TEST(SinCos, WithinTwoUlpUpToTheFallbackBoundAndOneNearMultiplesOfHalfPi) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1e5, 1e5);
  MaxError wide;
  for (int i = 0; i < 1'000'000; ++i) wide.add(u(rng));
  EXPECT_LE(wide.sin, 2.0);
  EXPECT_LE(wide.cos, 2.0);
  // Near the multiples of pi/2 (where the reduction cancels) and at small angles.
  MaxError e;
  for (int k = -1000; k <= 1000; ++k) {
    const double x = k * M_PI_2;
    e.add(x);
    e.add(std::nextafter(x, 1e6));
    e.add(std::nextafter(x, -1e6));
  }
  for (double x = 1e-300; x < 1.0; x *= 1.37) {
    e.add(x);
    e.add(-x);
  }
  EXPECT_LE(e.sin, 1.0);
  EXPECT_LE(e.cos, 1.0);
}

TEST(SinCos, SpecialValues) {
  double s, c;
  plant::sin_cos(0.0, &s, &c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  plant::sin_cos(-0.0, &s, &c);
  EXPECT_EQ(c, 1.0);
  for (double x :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    plant::sin_cos(x, &s, &c);
    EXPECT_TRUE(std::isnan(s));
    EXPECT_TRUE(std::isnan(c));
  }
  // Beyond the reduction's range: libm's values exactly.
  for (double x : {1e5 + 0.5, -3e7, 1e300}) {
    plant::sin_cos(x, &s, &c);
    EXPECT_EQ(s, std::sin(x));
    EXPECT_EQ(c, std::cos(x));
  }
}

TEST(SinCos, PythagoreanIdentity) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  for (int i = 0; i < 100000; ++i) {
    double s, c;
    plant::sin_cos(u(rng), &s, &c);
    EXPECT_NEAR(s * s + c * c, 1.0, 4e-16);
  }
}

TEST(TanhFast, WithinTwoUlpOfLibm) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  double worst = 0.0;
  auto check = [&](double x) { worst = std::max(worst, ulps(plant::tanh_fast(x), std::tanh(x))); };
  for (int i = 0; i < 1'000'000; ++i) check(u(rng));
  for (double x = 0.55; x < 0.7; x += 1e-5) check(x), check(-x);  // across the switch at 0.625
  for (double x = 1e-300; x < 0.7; x *= 1.1) check(x), check(-x);
  for (double x = 21.9; x < 22.1; x += 1e-4) check(x);
  EXPECT_LE(worst, 2.0);
  EXPECT_EQ(plant::tanh_fast(0.0), 0.0);
  EXPECT_EQ(plant::tanh_fast(40.0), 1.0);
  EXPECT_EQ(plant::tanh_fast(-40.0), -1.0);
  EXPECT_TRUE(std::isnan(plant::tanh_fast(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_EQ(plant::tanh_fast(std::numeric_limits<double>::infinity()), 1.0);
}

}  // namespace
