// Metrics on sampled signals. Definitions, formulas and units: tuner/metrics.hpp and
// docs/metrics.md.
#include "tuner/metrics.hpp"
#include "tuner/paper_metrics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "plant/trig.hpp"

namespace tuner {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

[[noreturn]] void fail(std::string_view function, std::string_view what) {
  std::ostringstream os;
  os << function << ": " << what;
  throw std::invalid_argument(os.str());
}

void check_size(std::string_view function, std::string_view argument, std::size_t expected,
                std::size_t got) {
  if (expected == got) return;
  std::ostringstream os;
  os << argument << ": expected " << expected << " samples, got " << got;
  fail(function, os.str());
}

void check_not_empty(std::string_view function, std::string_view argument, std::size_t got) {
  if (got > 0) return;
  std::ostringstream os;
  os << argument << ": expected at least 1 sample, got 0";
  fail(function, os.str());
}

/// t: at least two finite, strictly increasing samples.
void check_time(std::string_view function, std::span<const double> t) {
  if (t.size() < 2) {
    std::ostringstream os;
    os << "t: expected at least 2 samples, got " << t.size();
    fail(function, os.str());
  }
  if (!std::isfinite(t[0])) fail(function, "t[0] is not finite");
  // Every metric checks its time axis: one pass without early exits first (the compiler
  // vectorises it), the search for the first bad sample only when it fails.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  bool ok = true;
  for (std::size_t k = 1; k < t.size(); ++k) ok &= (t[k] > t[k - 1]) & (t[k] < kInf);
  if (ok) return;
  for (std::size_t k = 1; k < t.size(); ++k) {
    // Written so that NaN fails too.
    if (!(t[k] > t[k - 1]) || !std::isfinite(t[k])) {
      std::ostringstream os;
      os << "t must be finite and strictly increasing, but t[" << k << "] = " << t[k] << " after t["
         << k - 1 << "] = " << t[k - 1];
      fail(function, os.str());
    }
  }
}

void check_signal(std::string_view function, std::span<const double> t, std::string_view argument,
                  std::span<const double> x) {
  check_time(function, t);
  check_size(function, argument, t.size(), x.size());
}

/// Trapezoidal integral over [t_start, t.back()] of f(t, e(t)), with e linearly interpolated
/// at t_start when t_start falls between samples.
template <typename Integrand>
double integrate(std::string_view function, std::string_view argument, std::span<const double> t,
                 std::span<const double> e, std::optional<double> t_start, Integrand f) {
  check_signal(function, t, argument, e);
  const double ts = t_start.value_or(t.front());
  if (!(ts >= t.front() && ts <= t.back())) {
    std::ostringstream os;
    os << "t_start = " << ts << " is outside the trace [" << t.front() << ", " << t.back() << "]";
    fail(function, os.str());
  }
  const std::size_t n = t.size();
  const std::size_t k = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), ts) -
                                                 t.begin());  // first t[k] >= ts
  double sum = 0.0;
  if (t[k] > ts) {  // partial first segment [ts, t[k]], k >= 1
    const double a = (ts - t[k - 1]) / (t[k] - t[k - 1]);
    const double e_ts = e[k - 1] + a * (e[k] - e[k - 1]);
    sum += 0.5 * (f(ts, e_ts) + f(t[k], e[k])) * (t[k] - ts);
  }
  for (std::size_t i = k + 1; i < n; ++i) {
    sum += 0.5 * (f(t[i - 1], e[i - 1]) + f(t[i], e[i])) * (t[i] - t[i - 1]);
  }
  return sum;
}

/// Time at which the piecewise-linear interpolant of v crosses `level` between samples
/// k-1 and k (v[k-1] on one side, v[k] on the other or equal).
double crossing_time(std::span<const double> t, std::span<const double> v, std::size_t k,
                     double level) {
  const double dv = v[k] - v[k - 1];
  if (dv == 0.0) return t[k];
  const double a = (level - v[k - 1]) / dv;
  return t[k - 1] + a * (t[k] - t[k - 1]);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

double rmse(std::span<const double> e) {
  check_not_empty("rmse", "e", e.size());
  double sum = 0.0;
  for (double v : e) sum += v * v;
  return std::sqrt(sum / static_cast<double>(e.size()));
}

double rms_time_weighted(std::span<const double> t, std::span<const double> e) {
  const double integral = integrate("rms_time_weighted", "e", t, e, std::nullopt,
                                    [](double, double v) { return v * v; });
  return std::sqrt(integral / (t.back() - t.front()));
}

double iae(std::span<const double> t, std::span<const double> e, std::optional<double> t_start) {
  return integrate("iae", "e", t, e, t_start, [](double, double v) { return std::abs(v); });
}

double ise(std::span<const double> t, std::span<const double> e, std::optional<double> t_start) {
  return integrate("ise", "e", t, e, t_start, [](double, double v) { return v * v; });
}

double itae(std::span<const double> t, std::span<const double> e, std::optional<double> t_start) {
  const double t0 = t.empty() ? 0.0 : t.front();
  return integrate("itae", "e", t, e, t_start,
                   [t0](double ti, double v) { return (ti - t0) * std::abs(v); });
}

double max_abs(std::span<const double> x) {
  check_not_empty("max_abs", "x", x.size());
  double m = 0.0;
  for (double v : x) {
    const double a = std::abs(v);
    if (!(a <= m)) m = a;  // propagates NaN
  }
  return m;
}

double peak_error_after(std::span<const double> t, std::span<const double> e, double t_transient) {
  check_signal("peak_error_after", t, "e", e);
  const std::size_t k =
      static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t_transient) - t.begin());
  if (k == t.size() || !std::isfinite(t_transient)) {
    std::ostringstream os;
    os << "t_transient = " << t_transient << " leaves no sample (last sample at " << t.back()
       << ")";
    fail("peak_error_after", os.str());
  }
  return max_abs(e.subspan(k));
}

SteadyStateBand steady_state_band(std::span<const double> t, std::span<const double> e,
                                  double window) {
  check_signal("steady_state_band", t, "e", e);
  if (!(window > 0.0) || !std::isfinite(window)) {
    std::ostringstream os;
    os << "window = " << window << ": must be finite and > 0";
    fail("steady_state_band", os.str());
  }
  SteadyStateBand out;
  out.window_start = std::max(t.front(), t.back() - window);
  const std::size_t k =
      static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), out.window_start) - t.begin());
  out.min = e[k];
  out.max = e[k];
  for (std::size_t i = k; i < e.size(); ++i) {
    out.min = std::min(out.min, e[i]);
    out.max = std::max(out.max, e[i]);
  }
  out.band = max_abs(e.subspan(k));
  out.samples = static_cast<int>(e.size() - k);
  return out;
}

// ---------------------------------------------------------------------------------------------

StepResponse step_response(std::span<const double> t, std::span<const double> y,
                           const StepResponseOptions& options) {
  constexpr std::string_view fn = "step_response";
  check_signal(fn, t, "y", y);
  const auto& o = options;
  if (!(o.rise_low > 0.0 && o.rise_low < o.rise_high && o.rise_high < 1.0)) {
    std::ostringstream os;
    os << "rise_low = " << o.rise_low << ", rise_high = " << o.rise_high
       << ": must satisfy 0 < rise_low < rise_high < 1";
    fail(fn, os.str());
  }
  if (!(o.settling_band > 0.0) || !std::isfinite(o.settling_band)) {
    std::ostringstream os;
    os << "settling_band = " << o.settling_band << ": must be finite and > 0";
    fail(fn, os.str());
  }
  if (o.final_window && (!(*o.final_window > 0.0) || !std::isfinite(*o.final_window))) {
    std::ostringstream os;
    os << "final_window = " << *o.final_window << ": must be finite and > 0";
    fail(fn, os.str());
  }
  if (o.y_initial && !std::isfinite(*o.y_initial)) fail(fn, "y_initial is not finite");
  if (o.y_final && !std::isfinite(*o.y_final)) fail(fn, "y_final is not finite");

  const std::size_t n = t.size();
  const double t0 = t.front();
  StepResponse r;
  r.y_initial = o.y_initial.value_or(y.front());
  if (o.y_final) {
    r.y_final = *o.y_final;
  } else {
    const double window = o.final_window.value_or(0.1 * (t.back() - t0));
    const double start = t.back() - window;
    const std::size_t k =
        static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), start) - t.begin());
    double sum = 0.0;
    for (std::size_t i = k; i < n; ++i) sum += y[i];
    r.y_final = sum / static_cast<double>(n - k);
  }
  r.step = r.y_final - r.y_initial;
  r.step_defined = std::isfinite(r.step) && r.step != 0.0;
  if (!r.step_defined) {
    r.t_rise_low = r.t_rise_high = r.rise_time = kNaN;
    r.overshoot_percent = r.peak_value = r.peak_time = kNaN;
    r.settling_time = kNaN;
    return r;
  }

  // Normalised progress p_k = (y_k - y_initial) / step: 0 before, 1 at the final value,
  // whatever the sign of the step.
  std::vector<double> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = (y[i] - r.y_initial) / r.step;

  // Rise: first crossings of rise_low and rise_high, linear interpolation between samples.
  auto first_crossing = [&](double level) {
    for (std::size_t i = 0; i < n; ++i) {
      if (p[i] >= level) return i == 0 ? t[0] : crossing_time(t, p, i, level);
    }
    return kNaN;
  };
  r.t_rise_low = first_crossing(o.rise_low) - t0;
  r.t_rise_high = first_crossing(o.rise_high) - t0;
  r.rise_defined = std::isfinite(r.t_rise_low) && std::isfinite(r.t_rise_high);
  r.rise_time = r.rise_defined ? r.t_rise_high - r.t_rise_low : kNaN;

  // Overshoot: largest excursion beyond the final value in the direction of the step.
  std::size_t peak = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (p[i] > p[peak]) peak = i;
  }
  r.peak_value = y[peak];
  r.peak_time = t[peak] - t0;
  r.overshoot_percent = std::max(0.0, 100.0 * (p[peak] - 1.0));

  // Settling: last exit from the band |p - 1| <= settling_band (i.e. |y - y_final| <=
  // settling_band * |step|), interpolated between the last outside sample and the next one.
  std::vector<double>& d = p;  // reuse: distance from the final value in units of |step|
  for (std::size_t i = 0; i < n; ++i) d[i] = std::abs(d[i] - 1.0);
  std::size_t last_out = n;
  for (std::size_t i = n; i-- > 0;) {
    if (d[i] > o.settling_band) {
      last_out = i;
      break;
    }
  }
  if (last_out == n) {
    r.settling_time = 0.0;
    r.settled = true;
  } else if (last_out == n - 1) {
    r.settling_time = kNaN;
    r.settled = false;
  } else {
    r.settling_time = crossing_time(t, d, last_out + 1, o.settling_band) - t0;
    r.settled = true;
  }
  return r;
}

// ---------------------------------------------------------------------------------------------

double control_effort(std::span<const double> t, std::span<const double> tau) {
  return integrate("control_effort", "tau", t, tau, std::nullopt,
                   [](double, double v) { return v * v; });
}

double saturation_fraction(std::span<const double> t, std::span<const double> tau, double limit,
                           double tolerance) {
  constexpr std::string_view fn = "saturation_fraction";
  check_signal(fn, t, "tau", tau);
  if (!(limit > 0.0) || !std::isfinite(limit)) {
    std::ostringstream os;
    os << "limit = " << limit << ": must be finite and > 0";
    fail(fn, os.str());
  }
  if (!(tolerance >= 0.0 && tolerance < 1.0)) {
    std::ostringstream os;
    os << "tolerance = " << tolerance << ": must be in [0, 1)";
    fail(fn, os.str());
  }
  const double threshold = limit * (1.0 - tolerance);
  double saturated = 0.0;
  for (std::size_t k = 0; k + 1 < t.size(); ++k) {
    if (std::abs(tau[k]) >= threshold) saturated += t[k + 1] - t[k];
  }
  return saturated / (t.back() - t.front());
}

double chattering(std::span<const double> t, std::span<const double> tau) {
  check_signal("chattering", t, "tau", tau);
  double total_variation = 0.0;
  for (std::size_t k = 1; k < tau.size(); ++k) total_variation += std::abs(tau[k] - tau[k - 1]);
  return total_variation / (t.back() - t.front());
}

std::size_t reversal_count(std::span<const double> tau, double deadband) {
  if (!(deadband >= 0.0)) fail("reversal_fraction", "deadband: must be >= 0");
  std::size_t reversals = 0;
  for (std::size_t k = 1; k + 1 < tau.size(); ++k) {
    const double d0 = tau[k] - tau[k - 1], d1 = tau[k + 1] - tau[k];
    if (std::abs(d0) > deadband && std::abs(d1) > deadband && (d0 < 0.0) != (d1 < 0.0)) ++reversals;
  }
  return reversals;
}

double reversal_fraction(std::span<const double> tau, double deadband) {
  const std::size_t reversals = reversal_count(tau, deadband);
  return tau.size() < 3 ? 0.0
                        : static_cast<double>(reversals) / static_cast<double>(tau.size() - 2);
}

// ---------------------------------------------------------------------------------------------

PathErrors path_errors(std::span<const double> x, std::span<const double> y,
                       std::span<const double> x_ref, std::span<const double> y_ref,
                       std::span<const double> heading_ref) {
  constexpr std::string_view fn = "path_errors";
  check_not_empty(fn, "x", x.size());
  check_size(fn, "y", x.size(), y.size());
  check_size(fn, "x_ref", x.size(), x_ref.size());
  check_size(fn, "y_ref", x.size(), y_ref.size());
  check_size(fn, "heading_ref", x.size(), heading_ref.size());
  PathErrors out;
  out.along_track.resize(x.size());
  out.lateral.resize(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double dx = x[k] - x_ref[k];
    const double dy = y[k] - y_ref[k];
    double s, c;
    plant::sin_cos(heading_ref[k], &s, &c);
    out.along_track[k] = c * dx + s * dy;
    out.lateral[k] = -s * dx + c * dy;
  }
  return out;
}

PathErrorRmse path_error_rmse(std::span<const double> x, std::span<const double> y,
                              std::span<const double> x_ref, std::span<const double> y_ref,
                              std::span<const double> heading_ref) {
  const PathErrors e = path_errors(x, y, x_ref, y_ref, heading_ref);
  return PathErrorRmse{rmse(e.along_track), rmse(e.lateral)};
}

std::vector<double> position_error_norm(const Eigen::Ref<const Eigen::MatrixXd>& p,
                                        const Eigen::Ref<const Eigen::MatrixXd>& p_ref) {
  constexpr std::string_view fn = "position_error_norm";
  if (p.rows() != p_ref.rows()) {
    std::ostringstream os;
    os << "p_ref: expected " << p.rows() << " rows (dimension of p), got " << p_ref.rows();
    fail(fn, os.str());
  }
  check_size(fn, "p_ref", static_cast<std::size_t>(p.cols()),
             static_cast<std::size_t>(p_ref.cols()));
  std::vector<double> out(static_cast<std::size_t>(p.cols()));
  for (Eigen::Index k = 0; k < p.cols(); ++k) {
    out[static_cast<std::size_t>(k)] = (p.col(k) - p_ref.col(k)).norm();
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

namespace {

constexpr std::array<MetricInfo, 21> kRegistry{{
    {"rmse", "[e]", "sqrt( (1/N) sum_k e_k^2 )",
     "Sample root-mean-square of the tracking error. rmse(e)."},
    {"rms_time_weighted", "[e]", "sqrt( int_{t0}^{tN} e^2 dt / (tN - t0) )",
     "Time-weighted RMS (trapezoid), for non-uniform sampling. rms_time_weighted(t, e)."},
    {"iae", "[e] s", "int_{ts}^{tN} |e| dt",
     "Integral of absolute error (trapezoid); ts = optional start time, default t0. "
     "iae(t, e, t_start)."},
    {"ise", "[e]^2 s", "int_{ts}^{tN} e^2 dt",
     "Integral of squared error (trapezoid). ise(t, e, t_start)."},
    {"itae", "[e] s^2", "int_{ts}^{tN} (t - t0) |e| dt",
     "Integral of time-weighted absolute error; time measured from the trace start t0. "
     "itae(t, e, t_start)."},
    {"max_abs", "[e]", "max_k |e_k|", "Largest absolute error over the whole trace. max_abs(e)."},
    {"peak_error", "[e]", "max_{k: t_k >= t_transient} |e_k|",
     "Peak error after the transient; parameter t_transient (s). "
     "peak_error_after(t, e, t_transient)."},
    {"ss_band", "[e]", "a = max_{k: t_k >= tN - W} |e_k|",
     "Steady-state error band: the seed's oscillation range [-a, a] (Figures 7-8) over the "
     "final window W (s); the signed min/max are reported too. steady_state_band(t, e, W)."},
    {"rise_time", "s", "t(p = 0.9) - t(p = 0.1),  p = (y - y0)/(yf - y0)",
     "10-90 % rise time of a step response, first crossings linearly interpolated between "
     "samples; NaN if a level is never reached. step_response(t, y).rise_time."},
    {"overshoot", "%", "100 max(0, max_k (y_k - yf)/(yf - y0))",
     "Overshoot relative to the step size, sign-aware for negative steps. "
     "step_response(t, y).overshoot_percent."},
    {"settling_time", "s", "last t with |y - yf| > band |yf - y0|, minus t0",
     "Settling time with band (default 2 %), interpolated exit from the band; NaN if the last "
     "sample is outside the band. step_response(t, y).settling_time."},
    {"effort", "[tau]^2 s (N^2 m^2 s)", "int_{t0}^{tN} tau^2 dt",
     "Control effort of a torque/force channel (trapezoid). control_effort(t, tau)."},
    {"peak_torque", "[tau] (N m)", "max_k |tau_k|",
     "Peak absolute actuator torque/force. max_abs(tau)."},
    {"saturation_fraction", "1", "sum_{k<N} [|tau_k| >= L (1 - tol)] (t_{k+1} - t_k) / (tN - t0)",
     "Fraction of time at the actuator limit L (zero-order hold), tolerance tol (default "
     "1e-3). saturation_fraction(t, tau, L, tol)."},
    {"chattering", "[tau]/s (N m/s)", "sum_{k>=1} |tau_k - tau_{k-1}| / (tN - t0)",
     "Total variation of the control per second, on samples at the control period. "
     "chattering(t, tau)."},
    {"reversal_fraction", "1",
     "sum_{1<=k<=N-2} [d_{k-1} d_k < 0, |d_{k-1}|, |d_k| > db] / (N - 2), d_k = tau_{k+1} - tau_k",
     "Share of control steps whose torque increment reverses sign (a period-2 limit cycle "
     "scores 1), increments within the deadband db not counted. reversal_fraction(tau, db)."},
    {"peak_traction_ratio", "1", "max_{k, wheel} |F_k| / (mu N)",
     "Largest ratio of the longitudinal tyre force a drive wheel must transmit to its traction "
     "limit mu N (docs/plant.md, Traction); above 1 the wheel would slip. "
     "traction_ratios(trace, model)."},
    {"traction_loss_fraction", "1", "sum_{1<=k<=N-2} [max_wheel |F_k| / (mu N) > 1] / (N - 2)",
     "Share of control steps at which a drive wheel needs more force than friction gives "
     "(it would slip). traction_ratios(trace, model)."},
    {"lateral_rmse", "m", "rmse(e_x), e_x = -sin(th_r)(x - x_r) + cos(th_r)(y - y_r)",
     "RMSE of the lateral (cross-track) error, positive to the left of the reference heading; "
     "the seed's e_x (Table 2). path_error_rmse(...).lateral."},
    {"along_track_rmse", "m", "rmse(e_s), e_s = cos(th_r)(x - x_r) + sin(th_r)(y - y_r)",
     "RMSE of the along-track error, positive ahead of the reference. "
     "path_error_rmse(...).along_track."},
    {"ee_position_rmse", "m", "rmse(||p_k - p_ref_k||)",
     "RMSE of the end-effector position error norm. rmse(position_error_norm(p, p_ref))."},
}};

}  // namespace

std::span<const MetricInfo> metric_registry() {
  return kRegistry;
}

const MetricInfo* find_metric(std::string_view name) {
  for (const MetricInfo& m : kRegistry) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// Figures of the seed paper's experiments (tuner/paper_metrics.hpp).

namespace {

// Time from t.front() of the last exit of |e| from [0, threshold], interpolated between the two
// samples around it; 0 if |e| never exceeds it after the first sample; NaN if the last sample is
// outside.
double last_exit(std::span<const double> t, std::span<const double> e, double threshold) {
  const size_t n = e.size();
  if (std::abs(e[n - 1]) > threshold) return kNaN;
  size_t last_out = n;
  for (size_t k = n; k-- > 0;)
    if (std::abs(e[k]) > threshold) {
      last_out = k;
      break;
    }
  if (last_out == n) return 0.0;
  const double a0 = std::abs(e[last_out]), a1 = std::abs(e[last_out + 1]);
  const double s = (a0 - threshold) / (a0 - a1);  // a0 > threshold >= a1, so s in (0, 1]
  const double t_exit = t[last_out] + s * (t[last_out + 1] - t[last_out]);
  return t_exit - t.front();
}

void check_fraction(std::string_view fn, double fraction) {
  if (!(fraction > 0.0 && fraction < 1.0)) {
    std::ostringstream os;
    os << "fraction: must be in (0, 1), got " << fraction;
    fail(fn, os.str());
  }
}

void check_window(std::string_view fn, double window) {
  if (!(std::isfinite(window) && window > 0.0)) {
    std::ostringstream os;
    os << "window: must be finite and > 0, got " << window;
    fail(fn, os.str());
  }
}

// max |e|, or NaN if a value is not finite.
double peak_of(std::span<const double> e) {
  double peak = 0.0;
  for (double v : e) {
    if (!std::isfinite(v)) return kNaN;
    peak = std::max(peak, std::abs(v));
  }
  return peak;
}

}  // namespace

double error_settling_time(std::span<const double> t, std::span<const double> e, double fraction) {
  constexpr std::string_view fn = "error_settling_time";
  check_signal(fn, t, "e", e);
  check_fraction(fn, fraction);
  const double peak = peak_of(e);
  if (!std::isfinite(peak)) return kNaN;
  if (peak == 0.0) return 0.0;
  return last_exit(t, e, fraction * peak);
}

SettledBand settled_band(std::span<const double> t, std::span<const double> e, double fraction,
                         double window) {
  constexpr std::string_view fn = "settled_band";
  check_signal(fn, t, "e", e);
  check_fraction(fn, fraction);
  check_window(fn, window);
  SettledBand out;
  if (!std::isfinite(peak_of(e))) {
    out.band = out.settling_time = kNaN;
    return out;
  }
  out.band = steady_state_band(t, e, window).band;
  // Settling is judged on the deviation from the final window's mean level, so that an error
  // that grows, drifts or ramps to a constant offset is not taken as settled from the start.
  const double level = final_window_mean(t, e, window);
  std::vector<double> d(e.size());
  for (size_t k = 0; k < e.size(); ++k) d[k] = e[k] - level;
  const double peak = peak_of(d);
  const double threshold = std::max(fraction * peak, 2.0 * steady_state_band(t, d, window).band);
  out.settling_time = threshold > 0.0 ? last_exit(t, d, threshold) : 0.0;
  out.settled = out.settling_time <= t.back() - t.front() - 2.0 * window;
  return out;
}

double mean_rate(std::span<const double> t, std::span<const double> x) {
  check_signal("mean_rate", t, "x", x);
  return (x.back() - x.front()) / (t.back() - t.front());
}

double final_window_mean(std::span<const double> t, std::span<const double> y, double window) {
  constexpr std::string_view fn = "final_window_mean";
  check_signal(fn, t, "y", y);
  check_window(fn, window);
  const double start = std::max(t.front(), t.back() - window);
  return integrate(fn, "y", t, y, start, [](double, double v) { return v; }) / (t.back() - start);
}

}  // namespace tuner
