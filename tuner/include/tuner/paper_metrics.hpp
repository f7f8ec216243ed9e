// Metrics of the seed paper's experiments (section 4) that the objective registry does not
// need: when an error signal reaches its steady state (Figures 8-9, "reached a steady state
// after 0.3 s"), and the mean rate of a coordinate (Figure 12, "average X-axis tracking speed").
// The steady-state band, rise time and overshoot are tuner/metrics.hpp's (steady_state_band,
// step_response).
//
// Conventions as in tuner/metrics.hpp: `t` in s, finite, strictly increasing, >= 2 samples;
// every signal has t.size() samples, else std::invalid_argument("<function>: <argument>:
// expected N samples, got M"). Formulas: docs/paper.md "Metrics".
//
// Thread safety: pure functions.
#pragma once

#include <span>

namespace tuner {

/// Time for an error signal to settle: with a = max_k |e_k|, the last time |e| exceeds
/// fraction * a, measured from t.front() (the exit from the band is linearly interpolated
/// between the two samples around it). 0 when a == 0 or |e| never exceeds the band after the
/// first sample; NaN when the last sample is still outside the band (not settled) or a signal
/// value is not finite. `fraction` in (0, 1); 0.02 is the 2 % criterion applied to the error's
/// peak. For e = exp(-t / tau) the result is tau ln(1 / fraction).
double error_settling_time(std::span<const double> t, std::span<const double> e,
                           double fraction = 0.02);

/// The stable state of an error that settles into a band rather than to zero (a limit cycle,
/// quantisation, sensor noise): the seed's "oscillation range [-a, a] in the stable state".
struct SettledBand {
  double band = 0.0;           ///< a = max |e| over the final window, [e]
  double settling_time = 0.0;  ///< s from t.front(); NaN when a signal value is not finite
  /// The error has stayed within its settling threshold for at least one whole window before
  /// the final window: settling_time <= t_N - t_0 - 2 window. Otherwise the final window may
  /// still hold the transient's tail, or the error is still growing, and `band` is not a
  /// stable state's.
  bool settled = false;
};

/// With m the mean of e over the final `window` (final_window_mean), d = e - m its deviation
/// from that level, p = max_k |d_k| and a_d = max |d| over the final window: the error has
/// settled at the last time |d| exceeds max(fraction * p, 2 a_d) (the exit interpolated as in
/// error_settling_time; 0 if never after the first sample). `band` is a = max |e| over the final
/// window (steady_state_band), the level included. For e = exp(-t / tau) on a run long enough
/// that m and a_d are negligible this is error_settling_time, tau ln(1 / fraction); for a
/// constant-amplitude oscillation about 0 it is 0; an error that grows, or ramps to a constant
/// offset late in the run, is not settled. A decay slow against the window (the two final
/// windows differ little) is not told from a band and counts as settled at its level.
/// `fraction` in (0, 1), `window` > 0 and finite, s.
SettledBand settled_band(std::span<const double> t, std::span<const double> e, double fraction,
                         double window);

/// Mean rate of a coordinate over the trace, (x_N - x_0) / (t_N - t_0): the exact time average
/// of dx/dt for a continuous x (e.g. the mean X-axis speed from the X position, m/s).
double mean_rate(std::span<const double> t, std::span<const double> x);

/// Time average of y over the final window [t_N - window, t_N] (trapezoid; the window start is
/// interpolated; a window longer than the trace uses all of it). `window` > 0 and finite.
double final_window_mean(std::span<const double> t, std::span<const double> y, double window);

}  // namespace tuner
