// Tests of tuner/metrics.hpp against closed forms on synthetic traces.
#include "tuner/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <set>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/random.hpp"

namespace tuner {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// Round-off level for sums over ~1e4 samples of O(1) values.
constexpr double kRoundOff = 1e-12;

std::vector<double> uniform_grid(double t0, double t1, int intervals) {
  std::vector<double> t(static_cast<std::size_t>(intervals) + 1);
  for (int k = 0; k <= intervals; ++k) t[k] = t0 + (t1 - t0) * k / intervals;
  t.back() = t1;
  return t;
}

/// Non-uniform grid: t_k = k h + 0.3 h sin(k) (interior), strictly increasing because the
/// jitter difference is below 0.6 h.
std::vector<double> jittered_grid(double t1, int intervals) {
  const double h = t1 / intervals;
  std::vector<double> t = uniform_grid(0.0, t1, intervals);
  for (int k = 1; k < intervals; ++k) t[k] += 0.3 * h * std::sin(static_cast<double>(k));
  return t;
}

template <typename F>
std::vector<double> sample(const std::vector<double>& t, F f) {
  std::vector<double> y(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) y[k] = f(t[k]);
  return y;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no exception>";
}

// ---------------------------------------------------------------------------------------------

TEST(MetricsIntegrals, ExponentialErrorClosedForms) {
  // e = exp(-t) on [0, T]. Composite trapezoid error <= T h^2 max|f''| / 12.
  constexpr double kT = 5.0;
  constexpr int kIntervals = 2000;
  constexpr double h = kT / kIntervals;
  const auto t = uniform_grid(0.0, kT, kIntervals);
  const auto e = sample(t, [](double s) { return std::exp(-s); });

  const double iae_exact = 1.0 - std::exp(-kT);                // |f''| <= 1
  const double itae_exact = 1.0 - (1.0 + kT) * std::exp(-kT);  // |(t-2)e^-t| <= 2
  const double ise_exact = 0.5 * (1.0 - std::exp(-2.0 * kT));  // |4 e^-2t| <= 4
  const double trapezoid_bound = kT * h * h / 12.0;
  EXPECT_NEAR(iae(t, e), iae_exact, 1.0 * trapezoid_bound);
  EXPECT_NEAR(itae(t, e), itae_exact, 2.0 * trapezoid_bound);
  EXPECT_NEAR(ise(t, e), ise_exact, 4.0 * trapezoid_bound);
  // The bound is not vacuous: the error really is of that order.
  EXPECT_GT(std::abs(iae(t, e) - iae_exact), 0.1 * trapezoid_bound);

  // Negative errors: |e| and e^2 do not depend on the sign.
  const auto minus_e = sample(t, [](double s) { return -std::exp(-s); });
  EXPECT_DOUBLE_EQ(iae(t, minus_e), iae(t, e));
  EXPECT_DOUBLE_EQ(ise(t, minus_e), ise(t, e));
}

TEST(MetricsIntegrals, TrapezoidErrorIsSecondOrder) {
  constexpr double kT = 5.0;
  const double exact = 1.0 - std::exp(-kT);
  auto error = [&](int intervals) {
    const auto t = uniform_grid(0.0, kT, intervals);
    return iae(t, sample(t, [](double s) { return std::exp(-s); })) - exact;
  };
  constexpr double kRatioTolerance = 0.01;  // error(h)/error(h/2) = 4 + O(h^2)
  EXPECT_NEAR(error(200) / error(400), 4.0, kRatioTolerance);
  EXPECT_NEAR(error(400) / error(800), 4.0, kRatioTolerance);
}

TEST(MetricsIntegrals, ExactForPiecewiseLinearOnNonUniformGrid) {
  // The trapezoid rule is exact for a linear integrand on any grid: e = 2 - t on [0, 1]
  // gives IAE = 1.5; ITAE with weight t: int t (2 - t) dt = 1 - 1/3 is NOT linear (quadratic),
  // so only IAE is checked exactly here.
  const auto t = jittered_grid(1.0, 37);
  const auto e = sample(t, [](double s) { return 2.0 - s; });
  EXPECT_NEAR(iae(t, e), 1.5, kRoundOff);
}

TEST(MetricsIntegrals, StartTimeMovesTheLowerLimit) {
  // e = 1 on [0, 2]: IAE from 0.55 is 1.45 (t_start between samples), ITAE from 0.55 is
  // int_{0.55}^{2} t dt = (4 - 0.3025)/2 (weight measured from t.front() = 0, linear in t so
  // the trapezoid is exact).
  const auto t = uniform_grid(0.0, 2.0, 20);
  const std::vector<double> e(t.size(), 1.0);
  EXPECT_NEAR(iae(t, e, 0.55), 1.45, kRoundOff);
  EXPECT_NEAR(ise(t, e, 0.55), 1.45, kRoundOff);
  EXPECT_NEAR(itae(t, e, 0.55), 0.5 * (4.0 - 0.55 * 0.55), kRoundOff);
  EXPECT_NEAR(iae(t, e, 2.0), 0.0, kRoundOff);
  EXPECT_THROW(iae(t, e, 2.5), std::invalid_argument);
  EXPECT_THROW(iae(t, e, -0.1), std::invalid_argument);
}

TEST(MetricsRms, SineOverFullPeriods) {
  // A sin(2 pi f t) over an integer number of periods: RMS = A / sqrt(2), both as a sample
  // mean over [0, T) and as a time-weighted trapezoid over [0, T] (exact for trigonometric
  // polynomials of low degree on a uniform periodic grid).
  constexpr double kA = 0.3;
  constexpr double kF = 2.0;
  constexpr int kPeriods = 3;
  constexpr int kIntervals = 600;
  const auto t = uniform_grid(0.0, kPeriods / kF, kIntervals);
  const auto e = sample(t, [](double s) { return kA * std::sin(2.0 * kPi * kF * s); });
  const std::span<const double> open_interval(e.data(), e.size() - 1);  // drop t = T
  EXPECT_NEAR(rmse(open_interval), kA / std::sqrt(2.0), kRoundOff);
  EXPECT_NEAR(rms_time_weighted(t, e), kA / std::sqrt(2.0), kRoundOff);
}

TEST(MetricsPeaks, MaxAbsPeakAfterTransientAndBand) {
  const std::vector<double> t = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  const std::vector<double> e = {1.0, -0.5, 0.2, -3e-5, 2e-5, -1e-5, 3e-5};
  EXPECT_DOUBLE_EQ(max_abs(e), 1.0);
  EXPECT_DOUBLE_EQ(peak_error_after(t, e, 0.15), 0.2);
  EXPECT_DOUBLE_EQ(peak_error_after(t, e, 0.3), 3e-5);
  EXPECT_THROW(peak_error_after(t, e, 0.7), std::invalid_argument);

  const SteadyStateBand band = steady_state_band(t, e, 0.25);  // samples at 0.4, 0.5, 0.6
  EXPECT_EQ(band.samples, 3);
  EXPECT_DOUBLE_EQ(band.min, -1e-5);
  EXPECT_DOUBLE_EQ(band.max, 3e-5);
  EXPECT_DOUBLE_EQ(band.band, 3e-5);
  const SteadyStateBand all = steady_state_band(t, e, 10.0);  // longer than the trace
  EXPECT_EQ(all.samples, 7);
  EXPECT_DOUBLE_EQ(all.band, 1.0);
  EXPECT_THROW(steady_state_band(t, e, 0.0), std::invalid_argument);
}

TEST(MetricsPeaks, SteadyStateBandOfSinusoid) {
  // Decayed transient followed by a +-a oscillation: band = a (sampled at the crests).
  constexpr double kA = 1.1e-5;
  const auto t = uniform_grid(0.0, 1.0, 1000);
  const auto e =
      sample(t, [](double s) { return std::exp(-50.0 * s) + kA * std::sin(2.0 * kPi * 10.0 * s); });
  const SteadyStateBand band = steady_state_band(t, e, 0.5);
  constexpr double kBandTolerance = 1e-14;  // exp(-25) ~ 1.4e-11 relative is below this
  EXPECT_NEAR(band.band, kA, kBandTolerance + std::exp(-25.0));
  EXPECT_NEAR(band.min, -kA, kBandTolerance);
}

// ---------------------------------------------------------------------------------------------

TEST(MetricsStepResponse, FirstOrderRiseAndSettling) {
  // y = 1 - exp(-t/tau): t(10 %) = tau ln(10/9), t(90 %) = tau ln 10, rise = tau ln 9;
  // |y - 1| = 0.02 at tau ln 50. Linear interpolation of a crossing time errs by at most
  // ~ h^2 |y''| / (8 |y'|) = h^2 / (8 tau); the tolerance keeps a factor 8 margin.
  constexpr double kTau = 0.05;
  for (bool jittered : {false, true}) {
    constexpr int kIntervals = 1000;
    constexpr double kT = 0.5;
    constexpr double h = kT / kIntervals;
    const double interpolation_tolerance = h * h / kTau;
    const auto t = jittered ? jittered_grid(kT, kIntervals) : uniform_grid(0.0, kT, kIntervals);
    const auto y = sample(t, [](double s) { return 1.0 - std::exp(-s / kTau); });
    StepResponseOptions options;
    options.y_final = 1.0;
    const StepResponse r = step_response(t, y, options);
    ASSERT_TRUE(r.step_defined);
    ASSERT_TRUE(r.rise_defined);
    ASSERT_TRUE(r.settled);
    EXPECT_NEAR(r.t_rise_low, kTau * std::log(10.0 / 9.0), interpolation_tolerance);
    EXPECT_NEAR(r.t_rise_high, kTau * std::log(10.0), interpolation_tolerance);
    EXPECT_NEAR(r.rise_time, kTau * std::log(9.0), 2.0 * interpolation_tolerance);
    EXPECT_NEAR(r.settling_time, kTau * std::log(50.0), interpolation_tolerance);
    EXPECT_DOUBLE_EQ(r.overshoot_percent, 0.0);
  }
}

TEST(MetricsStepResponse, FinalValueEstimatedFromLastWindow) {
  constexpr double kTau = 0.05;
  const auto t = uniform_grid(0.0, 2.0, 2000);  // 40 tau: exp(-36) is negligible
  const auto y = sample(t, [](double s) { return 3.0 - 2.0 * std::exp(-s / kTau); });
  const StepResponse r = step_response(t, y);
  constexpr double kFinalValueTolerance = 1e-12;
  EXPECT_NEAR(r.y_initial, 1.0, kRoundOff);
  EXPECT_NEAR(r.y_final, 3.0, kFinalValueTolerance);
  constexpr double h = 1e-3;
  EXPECT_NEAR(r.rise_time, kTau * std::log(9.0), 2.0 * h * h / kTau);
}

TEST(MetricsStepResponse, UnderdampedSecondOrderOvershoot) {
  // y = 1 - exp(-z wn t) (cos(wd t) + z/sqrt(1-z^2) sin(wd t)); peak at pi/wd with overshoot
  // exp(-z pi / sqrt(1 - z^2)). The sampled peak misses the true one by at most |y''| h^2/8,
  // |y''| <= 2 wn^2 / sqrt(1 - z^2).
  constexpr double kZeta = 0.3;
  constexpr double kWn = 10.0;
  const double wd = kWn * std::sqrt(1.0 - kZeta * kZeta);
  constexpr int kIntervals = 3000;
  constexpr double kT = 3.0;
  constexpr double h = kT / kIntervals;
  for (double amplitude : {1.0, -2.0}) {  // positive and negative steps
    const auto t = jittered_grid(kT, kIntervals);
    const auto y = sample(t, [&](double s) {
      const double unit =
          1.0 - std::exp(-kZeta * kWn * s) *
                    (std::cos(wd * s) + kZeta / std::sqrt(1.0 - kZeta * kZeta) * std::sin(wd * s));
      return 0.5 + amplitude * unit;
    });
    StepResponseOptions options;
    options.y_initial = 0.5;
    options.y_final = 0.5 + amplitude;
    const StepResponse r = step_response(t, y, options);
    const double exact = 100.0 * std::exp(-kZeta * kPi / std::sqrt(1.0 - kZeta * kZeta));
    const double peak_tolerance =
        100.0 * 2.0 * kWn * kWn / std::sqrt(1.0 - kZeta * kZeta) * h * h / 8.0;
    EXPECT_NEAR(r.overshoot_percent, exact, peak_tolerance) << "amplitude " << amplitude;
    EXPECT_NEAR(r.peak_time, kPi / wd, h) << "amplitude " << amplitude;
    EXPECT_TRUE(r.rise_defined);
    EXPECT_TRUE(r.settled);
  }
}

TEST(MetricsStepResponse, UndefinedCasesAreNaNWithFlags) {
  const auto t = uniform_grid(0.0, 1.0, 100);
  // Reaches only 50 % of the requested final value: no 90 % crossing, never settles.
  const auto y = sample(t, [](double s) { return 0.5 * (1.0 - std::exp(-10.0 * s)); });
  StepResponseOptions options;
  options.y_final = 1.0;
  const StepResponse r = step_response(t, y, options);
  EXPECT_TRUE(r.step_defined);
  EXPECT_FALSE(r.rise_defined);
  EXPECT_TRUE(std::isnan(r.rise_time));
  EXPECT_TRUE(std::isnan(r.t_rise_high));
  EXPECT_FALSE(r.settled);
  EXPECT_TRUE(std::isnan(r.settling_time));
  EXPECT_DOUBLE_EQ(r.overshoot_percent, 0.0);

  // Zero step.
  const std::vector<double> flat(t.size(), 2.0);
  const StepResponse z = step_response(t, flat);
  EXPECT_FALSE(z.step_defined);
  EXPECT_TRUE(std::isnan(z.rise_time));
  EXPECT_TRUE(std::isnan(z.overshoot_percent));
  EXPECT_TRUE(std::isnan(z.settling_time));

  // Bad options.
  StepResponseOptions bad;
  bad.rise_low = 0.9;
  bad.rise_high = 0.1;
  EXPECT_THROW(step_response(t, y, bad), std::invalid_argument);
  bad = {};
  bad.settling_band = 0.0;
  EXPECT_THROW(step_response(t, y, bad), std::invalid_argument);
  bad = {};
  bad.y_final = kNaN;
  EXPECT_THROW(step_response(t, y, bad), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------

TEST(MetricsEffort, EffortOfSineAndPeakTorque) {
  // int_0^1 (A sin 2 pi t)^2 dt = A^2 / 2 (trapezoid exact on the periodic grid).
  constexpr double kA = 4.0;
  const auto t = uniform_grid(0.0, 1.0, 400);
  const auto tau = sample(t, [](double s) { return kA * std::sin(2.0 * kPi * s); });
  EXPECT_NEAR(control_effort(t, tau), 0.5 * kA * kA, 1e-11);
  EXPECT_NEAR(max_abs(tau), kA, kRoundOff);
}

TEST(MetricsEffort, SaturationFractionOfKnownSignals) {
  // Piecewise-constant signal on a non-uniform grid: held values 10 on [0, 0.3),
  // 9.995 on [0.3, 0.35) (inside tolerance 1e-3 of limit 10), 2 on [0.35, 1).
  const std::vector<double> t = {0.0, 0.1, 0.3, 0.35, 0.6, 1.0};
  const std::vector<double> tau = {10.0, -10.0, 9.995, 2.0, -2.0, 10.0};  // last holds no time
  EXPECT_NEAR(saturation_fraction(t, tau, 10.0, 1e-3), 0.35, kRoundOff);
  EXPECT_NEAR(saturation_fraction(t, tau, 10.0, 0.0), 0.3, kRoundOff);

  // sin over a full period: |sin| >= s for a fraction 1 - (2/pi) asin(s) of the time.
  // Zero-order hold errs by O(h): at most 4 boundary intervals per period.
  constexpr int kIntervals = 10000;
  const auto ts = uniform_grid(0.0, 1.0, kIntervals);
  const auto sine = sample(ts, [](double s) { return std::sin(2.0 * kPi * s); });
  const double zoh_tolerance = 4.0 / kIntervals;
  EXPECT_NEAR(saturation_fraction(ts, sine, 1.0, 0.5), 1.0 - 2.0 / kPi * std::asin(0.5),
              zoh_tolerance);
  EXPECT_THROW(saturation_fraction(t, tau, 0.0), std::invalid_argument);
  EXPECT_THROW(saturation_fraction(t, tau, 10.0, 1.0), std::invalid_argument);
}

TEST(MetricsEffort, ReversalFractionOfKnownSignals) {
  // Period-2 limit cycle +a, -a, ...: every interior increment reverses the previous one.
  std::vector<double> cycle(1001), ramp(1001), sine(1001);
  for (int k = 0; k <= 1000; ++k) {
    cycle[k] = k % 2 == 0 ? 2.0 : -2.0;
    ramp[k] = 0.01 * k;
    sine[k] = std::sin(2 * std::numbers::pi * k / 200.0);  // 5 periods of 200 samples
  }
  EXPECT_DOUBLE_EQ(reversal_fraction(cycle, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(reversal_fraction(ramp, 0.0), 0.0);
  // A sine's increment changes sign twice per period, at its peaks: 10 of 999 interior samples.
  EXPECT_NEAR(reversal_fraction(sine, 0.0), 10.0 / 999.0, 1.0 / 999.0);
  // Increments inside the deadband do not count: a 2 mN m wiggle under a 5 mN m deadband.
  std::vector<double> wiggle(cycle.size());
  for (size_t k = 0; k < wiggle.size(); ++k) wiggle[k] = 3.0 + 1e-3 * cycle[k];
  EXPECT_DOUBLE_EQ(reversal_fraction(wiggle, 5e-3), 0.0);
  EXPECT_DOUBLE_EQ(reversal_fraction(wiggle, 1e-3), 1.0);
  // White noise: successive increments n_k+1 - n_k and n_k - n_k-1 have correlation -1/2, so
  // they differ in sign with probability 1/2 + asin(1/2) / pi = 2/3.
  common::Rng rng(42);
  std::vector<double> noise(200001);
  for (double& v : noise) v = rng.normal();
  EXPECT_NEAR(reversal_fraction(noise, 0.0), 2.0 / 3.0, 0.005);
  EXPECT_DOUBLE_EQ(reversal_fraction(std::vector<double>{1.0, -1.0}, 0.0), 0.0);  // N < 3
  EXPECT_THROW(reversal_fraction(cycle, -1.0), std::invalid_argument);
}

TEST(MetricsEffort, ChatteringOfSquareWave) {
  // +-A square wave at f Hz sampled at the control period Ts over T s: 2 f T transitions of
  // 2A each, so TV / T = 4 A f.
  constexpr double kA = 1.5;
  constexpr double kTs = 1e-3;
  constexpr int kHalfPeriodSamples = 100;  // f = 1 / (2 * 100 * Ts) = 5 Hz
  constexpr int kIntervals = 1000;         // T = 1 s: 10 transitions (k = 100, ..., 1000)
  std::vector<double> t(kIntervals + 1), tau(kIntervals + 1);
  for (int k = 0; k <= kIntervals; ++k) {
    t[k] = k * kTs;
    tau[k] = (k / kHalfPeriodSamples) % 2 == 0 ? kA : -kA;
  }
  const double f = 1.0 / (2.0 * kHalfPeriodSamples * kTs);
  EXPECT_NEAR(chattering(t, tau), 4.0 * kA * f, 1e-9);
  const std::vector<double> constant(t.size(), kA);
  EXPECT_DOUBLE_EQ(chattering(t, constant), 0.0);
}

// ---------------------------------------------------------------------------------------------

TEST(MetricsPath, LateralErrorOnStraightReference) {
  // Reference along heading th through the origin; point = s ahead + d to the left.
  constexpr double kHeading = 0.7;
  constexpr double kAhead = 0.2;
  constexpr double kLeft = -0.03;  // i.e. 3 cm to the right
  std::vector<double> x, y, xr, yr, th;
  for (int k = 0; k < 50; ++k) {
    const double s = 0.1 * k;
    xr.push_back(s * std::cos(kHeading));
    yr.push_back(s * std::sin(kHeading));
    th.push_back(kHeading);
    x.push_back(xr.back() + kAhead * std::cos(kHeading) - kLeft * std::sin(kHeading));
    y.push_back(yr.back() + kAhead * std::sin(kHeading) + kLeft * std::cos(kHeading));
  }
  const PathErrors e = path_errors(x, y, xr, yr, th);
  for (std::size_t k = 0; k < x.size(); ++k) {
    EXPECT_NEAR(e.along_track[k], kAhead, kRoundOff);
    EXPECT_NEAR(e.lateral[k], kLeft, kRoundOff);
  }
  const PathErrorRmse r = path_error_rmse(x, y, xr, yr, th);
  EXPECT_NEAR(r.along_track, kAhead, kRoundOff);
  EXPECT_NEAR(r.lateral, std::abs(kLeft), kRoundOff);

  // Heading 0: the lateral error is the y offset, positive to the left.
  const std::vector<double> one = {1.0}, zero = {0.0}, up = {0.5};
  EXPECT_NEAR(path_errors(one, up, one, zero, zero).lateral[0], 0.5, kRoundOff);
}

TEST(MetricsPath, LateralErrorOnCircularReference) {
  // Counter-clockwise circle of radius R: heading = phi + pi/2, the centre is to the left.
  // A point at radius R - d (inside) is d to the left (e_x = +d), at R + d it is -d.
  constexpr double kR = 2.0;
  constexpr double kD = 0.05;
  for (double sign : {1.0, -1.0}) {
    std::vector<double> x, y, xr, yr, th;
    for (int k = 0; k < 64; ++k) {
      const double phi = 2.0 * kPi * k / 64.0;
      xr.push_back(kR * std::cos(phi));
      yr.push_back(kR * std::sin(phi));
      th.push_back(phi + kPi / 2.0);
      x.push_back((kR - sign * kD) * std::cos(phi));
      y.push_back((kR - sign * kD) * std::sin(phi));
    }
    const PathErrors e = path_errors(x, y, xr, yr, th);
    for (std::size_t k = 0; k < x.size(); ++k) {
      EXPECT_NEAR(e.lateral[k], sign * kD, kRoundOff);
      EXPECT_NEAR(e.along_track[k], 0.0, kRoundOff);
    }
    EXPECT_NEAR(path_error_rmse(x, y, xr, yr, th).lateral, kD, kRoundOff);
  }
}

TEST(MetricsPath, EndEffectorErrorNorm) {
  Eigen::MatrixXd p(3, 2), p_ref(3, 2);
  p << 3, 0, 4, 1, 0, 2;
  p_ref.setZero();
  p_ref(2, 1) = 2.0;
  const std::vector<double> n = position_error_norm(p, p_ref);
  ASSERT_EQ(n.size(), 2u);
  EXPECT_NEAR(n[0], 5.0, kRoundOff);
  EXPECT_NEAR(n[1], 1.0, kRoundOff);
  EXPECT_THROW(position_error_norm(p, Eigen::MatrixXd::Zero(3, 3)), std::invalid_argument);
  EXPECT_THROW(position_error_norm(p, Eigen::MatrixXd::Zero(2, 2)), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------

TEST(MetricsValidation, SizeAndTimeErrorsNameTheArgument) {
  const std::vector<double> t = {0.0, 0.1, 0.2};
  const std::vector<double> e = {1.0, 2.0};
  EXPECT_EQ(message_of([&] { iae(t, e); }), "iae: e: expected 3 samples, got 2");
  EXPECT_EQ(message_of([&] { chattering(t, e); }), "chattering: tau: expected 3 samples, got 2");
  const std::vector<double> not_increasing = {0.0, 0.2, 0.2};
  const std::vector<double> e3 = {1.0, 2.0, 3.0};
  EXPECT_NE(message_of([&] { ise(not_increasing, e3); }).find("strictly increasing"),
            std::string::npos);
  const std::vector<double> with_nan = {0.0, kNaN, 0.2};
  EXPECT_THROW(ise(with_nan, e3), std::invalid_argument);
  EXPECT_THROW(rmse(std::span<const double>()), std::invalid_argument);
  const std::vector<double> one = {0.0};
  EXPECT_THROW(iae(one, one), std::invalid_argument);
  EXPECT_EQ(message_of([&] { path_errors(e3, e3, e3, e3, e); }),
            "path_errors: heading_ref: expected 3 samples, got 2");
}

TEST(MetricsRegistry, NamesAreUniqueSnakeCaseAndDocumented) {
  const auto registry = metric_registry();
  std::set<std::string_view> names;
  for (const MetricInfo& m : registry) {
    EXPECT_TRUE(names.insert(m.name).second) << "duplicate " << m.name;
    for (char c : m.name) EXPECT_TRUE((c >= 'a' && c <= 'z') || c == '_') << m.name;
    EXPECT_FALSE(m.unit.empty()) << m.name;
    EXPECT_FALSE(m.formula.empty()) << m.name;
    EXPECT_FALSE(m.description.empty()) << m.name;
    EXPECT_EQ(find_metric(m.name), &m);
  }
  for (const char* required : {"rmse", "iae", "ise", "itae", "ss_band", "rise_time", "overshoot",
                               "settling_time", "effort", "peak_torque", "saturation_fraction",
                               "chattering", "lateral_rmse", "along_track_rmse"}) {
    EXPECT_NE(find_metric(required), nullptr) << required;
  }
  EXPECT_EQ(find_metric("no_such_metric"), nullptr);
}

TEST(MetricsRegistry, EveryMetricIsInTheDocs) {
  std::ifstream in(std::string(TUNER_SOURCE_DIR) + "/docs/metrics.md");
  ASSERT_TRUE(in.good()) << "docs/metrics.md not found";
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string docs = buffer.str();
  for (const MetricInfo& m : metric_registry()) {
    EXPECT_NE(docs.find("`" + std::string(m.name) + "`"), std::string::npos) << m.name;
  }
}

}  // namespace
}  // namespace tuner
