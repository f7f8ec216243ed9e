// Performance metrics on sampled signals: tracking-error integrals, steady-state error band,
// step-response characteristics, control effort and chattering, planar path errors.
//
// Seed paper section 4: steady-state "oscillation range [-a, a]" of the feedback error
// (Figures 7-8) -> steady_state_band; rise time and overshoot (Figure 11) -> step_response;
// lateral root-mean-square error e_x (Table 2) -> path_errors + rmse.
//
// Conventions shared by every function (formulas and units: docs/metrics.md):
//  - `t` is time in s, strictly increasing, at least 2 samples, not necessarily uniform.
//    A signal passed with `t` must have exactly t.size() samples; otherwise the function
//    throws std::invalid_argument("<function>: <argument>: expected N samples, got M").
//  - Integrals use the trapezoidal rule on the given samples (error O(h^2) for smooth
//    signals). Quantities that describe a sampled control signal (saturation fraction) treat
//    it as zero-order-held over [t_k, t_{k+1}).
//  - Signals are not checked for finiteness: a NaN in a signal propagates to a NaN result,
//    which an objective should treat as a failed rollout. `t` must be finite.
//  - Functions do not depend on any trace layout; pass contiguous spans of one channel.
//
// Thread safety: every function is pure (no shared state) and may be called concurrently.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace tuner {

// ---------------------------------------------------------------------------------------------
// Tracking-error statistics and integrals. e: error samples (unit [e], e.g. rad or m).

/// Sample root-mean-square: sqrt( (1/N) sum_k e_k^2 ). Unit [e]. Requires N >= 1.
double rmse(std::span<const double> e);

/// Time-weighted root-mean-square: sqrt( ise(t, e) / (t_end - t_0) ). Unit [e]. Equals rmse()
/// for uniform sampling up to the endpoint weights; prefer it for non-uniform sampling.
double rms_time_weighted(std::span<const double> t, std::span<const double> e);

/// Integral of the absolute error, IAE = int_{t_start}^{t_end} |e| dt. Unit [e] s.
/// `t_start` defaults to t.front(); when it falls between samples the signal is linearly
/// interpolated there. Throws if t_start is outside [t.front(), t.back()].
double iae(std::span<const double> t, std::span<const double> e,
           std::optional<double> t_start = std::nullopt);

/// Integral of the squared error, ISE = int_{t_start}^{t_end} e^2 dt. Unit [e]^2 s.
double ise(std::span<const double> t, std::span<const double> e,
           std::optional<double> t_start = std::nullopt);

/// Integral of time-weighted absolute error, ITAE = int_{t_start}^{t_end} (t - t_0) |e| dt,
/// where t_0 = t.front() (time is measured from the start of the trace, `t_start` only
/// moves the lower integration limit). Unit [e] s^2.
double itae(std::span<const double> t, std::span<const double> e,
            std::optional<double> t_start = std::nullopt);

/// Largest absolute sample, max_k |x_k|. Unit [x]. Requires N >= 1.
double max_abs(std::span<const double> x);

/// Peak error after the transient: max |e_k| over samples with t_k >= t_transient. Unit [e].
/// Throws if no sample satisfies t_k >= t_transient.
double peak_error_after(std::span<const double> t, std::span<const double> e, double t_transient);

/// Steady-state error band over the final window [t_end - window, t_end] (samples inside it):
/// the seed's "oscillation range [-a, a]" of Figures 7-8, with a = band.
struct SteadyStateBand {
  double band = 0.0;        ///< max |e_k| in the window, [e] (the seed's a)
  double min = 0.0;         ///< min e_k (signed) in the window, [e]
  double max = 0.0;         ///< max e_k (signed) in the window, [e]
  double window_start = 0;  ///< first time included, s (t_end - window, clipped to t_0)
  int samples = 0;          ///< number of samples in the window
};

/// `window` in s, must be finite and > 0; a window longer than the trace uses all samples.
SteadyStateBand steady_state_band(std::span<const double> t, std::span<const double> e,
                                  double window);

// ---------------------------------------------------------------------------------------------
// Step response of an output y (unit [y]) that tracks a step from y_initial to y_final applied
// at t.front(). To analyse a step applied later, pass the sub-spans starting at the step.

struct StepResponseOptions {
  /// Value before the step, [y]. Default: y.front().
  std::optional<double> y_initial;
  /// Value after the step, [y]. Default: the sample mean of y over the final window.
  std::optional<double> y_final;
  /// Length of the final window used to estimate y_final, s. Default: 10 % of the duration.
  std::optional<double> final_window;
  /// Rise time levels as fractions of the step: defaults give the 10-90 % rise time.
  double rise_low = 0.1;
  double rise_high = 0.9;
  /// Settling band as a fraction of |step| (0.02 = the 2 % criterion).
  double settling_band = 0.02;
};

/// Every time is measured from t.front(). Quantities that are undefined are NaN and their
/// flag is false:
///  - step == 0 (or not finite): everything NaN, step_defined = false;
///  - the response never reaches rise_low or rise_high: rise_time NaN, rise_defined = false;
///  - the last sample is still outside the settling band: settling_time NaN, settled = false.
struct StepResponse {
  double y_initial = 0.0;  ///< [y]
  double y_final = 0.0;    ///< [y] (given or estimated)
  double step = 0.0;       ///< y_final - y_initial, [y]
  bool step_defined = false;

  double t_rise_low = 0.0;   ///< first crossing of y_initial + rise_low*step, s (interpolated)
  double t_rise_high = 0.0;  ///< first crossing of y_initial + rise_high*step, s
  double rise_time = 0.0;    ///< t_rise_high - t_rise_low, s
  bool rise_defined = false;

  /// 100 * max_k (y_k - y_final) / step, clipped at 0: the excursion beyond y_final in the
  /// direction of the step (so it is sign-aware for negative steps), % of |step|.
  double overshoot_percent = 0.0;
  double peak_value = 0.0;  ///< sample with the largest (y_k - y_final)/step, [y]
  double peak_time = 0.0;   ///< its time, s

  /// Last time |y - y_final| > settling_band*|step| (interpolated exit from the band), s;
  /// 0 if the response is inside the band from the first sample.
  double settling_time = 0.0;
  bool settled = false;
};

/// Throws std::invalid_argument on bad sizes or options (levels outside (0, 1) or
/// rise_low >= rise_high, settling_band <= 0, final_window <= 0, non-finite y_initial/y_final).
StepResponse step_response(std::span<const double> t, std::span<const double> y,
                           const StepResponseOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Control effort of a torque/force channel tau (N m or N), sampled at the control period.

/// Control effort int_{t_0}^{t_end} tau^2 dt (trapezoid). Unit N^2 m^2 s.
double control_effort(std::span<const double> t, std::span<const double> tau);

/// Fraction of time with |tau| >= limit * (1 - tolerance), tau zero-order-held over
/// [t_k, t_{k+1}) (the last sample carries no time). Dimensionless, in [0, 1].
/// `limit` > 0 (same unit as tau), `tolerance` in [0, 1).
double saturation_fraction(std::span<const double> t, std::span<const double> tau, double limit,
                           double tolerance = 1e-3);

/// Chattering: total variation sum_k |tau_k - tau_{k-1}| divided by the duration
/// t_end - t_0. Unit [tau]/s (N m/s). Meaningful on samples at the control period: a finer
/// resampling of the same signal does not change it, but added interpolation noise would.
double chattering(std::span<const double> t, std::span<const double> tau);

/// Reversal fraction: the share of interior samples k (1 <= k <= N-2) at which the increment
/// d_k = tau_{k+1} - tau_k reverses the sign of d_{k-1}, counting only increments larger than
/// `deadband` (same unit as tau, >= 0) in magnitude:
///   sum_k [d_{k-1} d_k < 0 and |d_{k-1}| > deadband and |d_k| > deadband] / (N - 2).
/// A period-2 limit cycle (+a, -a, +a, ...) scores 1, a smooth or monotone signal 0; white noise
/// above the deadband about 2/3. Dimensionless, in [0, 1]; 0 for N < 3. The deadband keeps
/// round-off-level wiggles of a settled command from counting.
double reversal_fraction(std::span<const double> tau, double deadband);
/// The numerator of reversal_fraction(): reversals at the interior samples of `tau`.
std::size_t reversal_count(std::span<const double> tau, double deadband);

// ---------------------------------------------------------------------------------------------
// Planar path errors of a mobile base against a reference pose, sample-wise.
//
// With d = (x - x_r, y - y_r) and reference heading theta_r (rad, from the x axis, CCW):
//   along-track  e_s =  cos(theta_r) d_x + sin(theta_r) d_y   (positive ahead of the reference)
//   lateral      e_x = -sin(theta_r) d_x + cos(theta_r) d_y   (positive to the LEFT of the
//                                                              reference heading)
// The seed (Table 2) calls the lateral (cross-track) error e_x; it is not the x coordinate.

struct PathErrors {
  std::vector<double> along_track;  ///< e_s per sample, m
  std::vector<double> lateral;      ///< e_x per sample, m
};

/// All five spans must have the same length (>= 1). Positions in m, heading in rad.
PathErrors path_errors(std::span<const double> x, std::span<const double> y,
                       std::span<const double> x_ref, std::span<const double> y_ref,
                       std::span<const double> heading_ref);

struct PathErrorRmse {
  double along_track = 0.0;  ///< rmse(e_s), m  (metric "along_track_rmse")
  double lateral = 0.0;      ///< rmse(e_x), m  (metric "lateral_rmse"; seed Table 2)
};
PathErrorRmse path_error_rmse(std::span<const double> x, std::span<const double> y,
                              std::span<const double> x_ref, std::span<const double> y_ref,
                              std::span<const double> heading_ref);

/// End-effector position error norm per sample: ||p_k - p_ref_k||_2.
/// p, p_ref: dim x samples (dim = 2 or 3 typically, m); sizes must match.
std::vector<double> position_error_norm(const Eigen::Ref<const Eigen::MatrixXd>& p,
                                        const Eigen::Ref<const Eigen::MatrixXd>& p_ref);

// ---------------------------------------------------------------------------------------------
// Registry of every metric by its stable snake_case name (what job files name in objectives).

struct MetricInfo {
  std::string_view name;         ///< stable snake_case identifier, e.g. "lateral_rmse"
  std::string_view unit;         ///< e.g. "[e] s" where [e] is the unit of the error signal
  std::string_view formula;      ///< plain-text definition
  std::string_view description;  ///< meaning, parameters and the function that computes it
};

/// Every metric, in a fixed order. The names are stable across versions.
std::span<const MetricInfo> metric_registry();

/// The entry named `name`, or nullptr if there is none.
const MetricInfo* find_metric(std::string_view name);

}  // namespace tuner
