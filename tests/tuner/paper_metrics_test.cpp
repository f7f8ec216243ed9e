// Tests of tuner/paper_metrics.hpp against closed forms on synthetic signals.
#include "tuner/paper_metrics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace tuner {
namespace {

/// Round-off level for sums over ~1e4 samples of O(1) values.
constexpr double kRoundOff = 1e-12;

std::vector<double> grid(double t0, double t1, int intervals) {
  std::vector<double> t(static_cast<size_t>(intervals) + 1);
  for (int k = 0; k <= intervals; ++k) t[static_cast<size_t>(k)] = t0 + (t1 - t0) * k / intervals;
  return t;
}

std::vector<double> map(const std::vector<double>& t, double (*f)(double)) {
  std::vector<double> y;
  for (double v : t) y.push_back(f(v));
  return y;
}

TEST(ErrorSettlingTime, FirstOrderDecayIsTauLnOneOverFraction) {
  // e = exp(-t / tau): |e| = f * peak (peak 1 at t = 0) at t = tau ln(1/f). The linear
  // interpolation of the exit errs by about h^2 |e''| / (8 |e'|) = h^2 / (8 tau).
  constexpr double kTau = 0.1, kH = 1e-3;
  const auto t = grid(0.0, 2.0, 2000);
  std::vector<double> e;
  for (double v : t) e.push_back(std::exp(-v / kTau));
  for (double f : {0.02, 0.05, 0.1}) {
    const double want = kTau * std::log(1.0 / f);
    EXPECT_NEAR(error_settling_time(t, e, f), want, kH * kH / (8 * kTau) + kRoundOff) << f;
  }
}

TEST(ErrorSettlingTime, SignAwareAndMeasuredFromTheFirstSample) {
  // e = -(1 - (t - 1)) on [1, 2]: |e| falls linearly from 1 to 0, so it leaves the 2 % band at
  // t = 1.98 exactly (linear interpolation is exact on a linear signal); reported as 0.98.
  const auto t = grid(1.0, 2.0, 1000);
  std::vector<double> e;
  for (double v : t) e.push_back(-(2.0 - v));
  EXPECT_NEAR(error_settling_time(t, e), 0.98, kRoundOff);
}

TEST(ErrorSettlingTime, UndefinedAndTrivialCases) {
  const auto t = grid(0.0, 1.0, 100);
  EXPECT_TRUE(std::isnan(error_settling_time(t, t)));  // still growing at the end: not settled
  EXPECT_EQ(error_settling_time(t, std::vector<double>(t.size(), 0.0)), 0.0);
  std::vector<double> spike(t.size(), 0.0);
  spike[0] = 1.0;  // only the first sample is outside; the exit is between samples 0 and 1
  EXPECT_NEAR(error_settling_time(t, spike), 0.98 * 0.01, kRoundOff);
  std::vector<double> with_nan = spike;
  with_nan[5] = std::nan("");
  EXPECT_TRUE(std::isnan(error_settling_time(t, with_nan)));
  EXPECT_THROW(error_settling_time(t, spike, 0.0), std::invalid_argument);
  EXPECT_THROW(error_settling_time(t, spike, 1.0), std::invalid_argument);
  EXPECT_THROW(error_settling_time(t, std::vector<double>(3, 0.0)), std::invalid_argument);
}

TEST(MeanRate, IsTheTimeAverageOfTheDerivative) {
  // x = t^2 / 2 on [0, 2]: mean of dx/dt = t is 1 (exact for any sampling, even non-uniform).
  const std::vector<double> t = {0.0, 0.1, 0.7, 1.3, 2.0};
  const auto x = map(t, [](double v) { return 0.5 * v * v; });
  EXPECT_NEAR(mean_rate(t, x), 1.0, kRoundOff);
  EXPECT_THROW(mean_rate(t, std::vector<double>(2, 0.0)), std::invalid_argument);
  EXPECT_THROW(mean_rate(std::vector<double>{0.0, 0.0}, std::vector<double>{0.0, 1.0}),
               std::invalid_argument);
}

TEST(FinalWindowMean, LinearSignalWithAnInterpolatedWindowStart) {
  // y = t on [0, 2], window 0.55 (starts between samples): mean over [1.45, 2] is 1.725.
  const auto t = grid(0.0, 2.0, 20);
  EXPECT_NEAR(final_window_mean(t, t, 0.55), 1.725, kRoundOff);
  // A window longer than the trace uses all of it: mean of t over [0, 2] is 1.
  EXPECT_NEAR(final_window_mean(t, t, 10.0), 1.0, kRoundOff);
  // y = sin(2 pi t) over whole periods averages to 0 (trapezoid is exact for it on a grid).
  const auto s = map(t, [](double v) { return std::sin(2.0 * M_PI * v); });
  EXPECT_NEAR(final_window_mean(t, s, 1.0), 0.0, kRoundOff);
  EXPECT_THROW(final_window_mean(t, t, 0.0), std::invalid_argument);
  EXPECT_THROW(final_window_mean(t, t, std::nan("")), std::invalid_argument);
}

std::vector<double> decay(const std::vector<double>& t, double tau) {
  std::vector<double> e;
  for (double v : t) e.push_back(std::exp(-v / tau));
  return e;
}

TEST(SettledBand, FastDecayIsTheFractionCriterionAndSettled) {
  constexpr double kTau = 0.1, kH = 1e-3;
  const auto t = grid(0.0, 10.0, 10000);
  const SettledBand b = settled_band(t, decay(t, kTau), 0.02, 1.0);
  EXPECT_NEAR(b.settling_time, kTau * std::log(50.0), kH * kH / (8 * kTau) + kRoundOff);
  EXPECT_TRUE(b.settled);
  EXPECT_NEAR(b.band / std::exp(-9.0 / kTau), 1.0, 1e-12);
}

TEST(SettledBand, AConstantOscillationIsSettledFromTheStartWithItsAmplitude) {
  const auto t = grid(0.0, 4.0, 4000);  // samples at every peak of the 5 Hz sine
  std::vector<double> e;
  for (double v : t) e.push_back(1e-3 * std::sin(2 * M_PI * 5.0 * v));
  const SettledBand b = settled_band(t, e, 0.02, 1.0);
  EXPECT_EQ(b.settling_time, 0.0);
  EXPECT_TRUE(b.settled);
  EXPECT_NEAR(b.band, 1e-3, 1e-15);
}

TEST(SettledBand, ADecayIntoABandSettlesAtTwiceTheBand) {
  // e = exp(-t / 0.2) + 0.05 sin(10 pi t): a = 0.05, the threshold 2 a = 0.1 (above 2 % of the
  // peak); the last exit lies where the decay is between 0.05 and 0.15, i.e. t in
  // [0.2 ln(1 / 0.15), 0.2 ln(1 / 0.05)].
  const auto t = grid(0.0, 6.0, 6000);
  std::vector<double> e;
  for (double v : t) e.push_back(std::exp(-v / 0.2) + 0.05 * std::sin(2 * M_PI * 5.0 * v));
  const SettledBand b = settled_band(t, e, 0.02, 1.0);
  EXPECT_NEAR(b.band, 0.05, 2e-11);  // plus the decay at t = 5, e^-25 = 1.4e-11
  EXPECT_GE(b.settling_time, 0.2 * std::log(1.0 / 0.15));
  EXPECT_LE(b.settling_time, 0.2 * std::log(1.0 / 0.05));
  EXPECT_TRUE(b.settled);
}

TEST(SettledBand, ADecayStillFastAtTheEndIsNotSettled) {
  // e = exp(-t / 0.5) on [0, 3], window 1: the final window's level m = tau (e^-4 - e^-6) / 1
  // and largest deviation a_d = max(e^-4 - m, m - e^-6); the threshold 2 a_d is above 2 % of
  // the peak deviation 1 - m, so the error settles where exp(-t / tau) = m + 2 a_d, after
  // t_N - 2 window = 1: not settled.
  constexpr double kTau = 0.5;
  const auto t = grid(0.0, 3.0, 3000);
  const SettledBand b = settled_band(t, decay(t, kTau), 0.02, 1.0);
  const double m = kTau * (std::exp(-2.0 / kTau) - std::exp(-3.0 / kTau));
  const double a_d = std::max(std::exp(-2.0 / kTau) - m, m - std::exp(-3.0 / kTau));
  ASSERT_GT(2 * a_d, 0.02 * (1 - m));
  EXPECT_NEAR(b.band, std::exp(-2.0 / kTau), 1e-15);
  // The trapezoidal window mean errs by O(h^2): 5e-6 s on the crossing time.
  EXPECT_NEAR(b.settling_time, -kTau * std::log(m + 2 * a_d), 5e-6);
  EXPECT_GT(b.settling_time, 1.0);
  EXPECT_FALSE(b.settled);
}

TEST(SettledBand, AGrowingErrorIsNotSettled) {
  // e = t on [0, 8], window 1: level 7.5, deviations up to 7.5 and 0.5 in the final window, so
  // the threshold is 1 and |t - 7.5| last exceeds it at t = 6.5 (exact on a linear signal),
  // after t_N - 2 window = 6.
  const auto t = grid(0.0, 8.0, 8000);
  const SettledBand b = settled_band(t, t, 0.02, 1.0);
  EXPECT_NEAR(b.settling_time, 6.5, 1e-9);
  EXPECT_FALSE(b.settled);
  EXPECT_NEAR(b.band, 8.0, 1e-15);
}

TEST(SettledBand, ARampToAConstantOffsetSettlesWhenItArrives) {
  // e = 1e-3 min(t, 1): the level is the offset, the deviation falls linearly to 0 at t = 1 and
  // leaves 2 % of its peak at t = 0.98; the band is the offset itself.
  const auto t = grid(0.0, 8.0, 8000);
  std::vector<double> e;
  for (double v : t) e.push_back(1e-3 * std::min(v, 1.0));
  const SettledBand b = settled_band(t, e, 0.02, 1.0);
  EXPECT_NEAR(b.settling_time, 0.98, 1e-9);
  EXPECT_TRUE(b.settled);
  EXPECT_NEAR(b.band, 1e-3, 1e-18);
}

TEST(SettledBand, ShortRunsNonFiniteValuesAndBadArguments) {
  const auto t = grid(0.0, 1.5, 1500);
  std::vector<double> e(t.size(), 0.0);
  EXPECT_FALSE(settled_band(t, e, 0.02, 1.0).settled);  // two windows do not fit
  EXPECT_TRUE(settled_band(t, e, 0.02, 0.5).settled);
  e[7] = std::nan("");
  const SettledBand b = settled_band(t, e, 0.02, 0.5);
  EXPECT_TRUE(std::isnan(b.settling_time));
  EXPECT_FALSE(b.settled);
  EXPECT_THROW(settled_band(t, e, 0.0, 0.5), std::invalid_argument);
  EXPECT_THROW(settled_band(t, e, 0.02, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace tuner
