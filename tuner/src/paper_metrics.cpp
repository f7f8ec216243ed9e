#include "tuner/paper_metrics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace tuner {
namespace {

void check_time(const char* fn, std::span<const double> t) {
  if (t.size() < 2)
    throw std::invalid_argument(std::string(fn) + ": t: expected at least 2 samples, got " +
                                std::to_string(t.size()));
  for (size_t k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k]))
      throw std::invalid_argument(std::string(fn) + ": t: sample " + std::to_string(k) +
                                  " is not finite");
    if (k > 0 && !(t[k] > t[k - 1]))
      throw std::invalid_argument(std::string(fn) + ": t: not strictly increasing at sample " +
                                  std::to_string(k));
  }
}

void check_size(const char* fn, const char* arg, std::span<const double> t,
                std::span<const double> x) {
  if (x.size() != t.size())
    throw std::invalid_argument(std::string(fn) + ": " + arg + ": expected " +
                                std::to_string(t.size()) + " samples, got " +
                                std::to_string(x.size()));
}

}  // namespace

double error_settling_time(std::span<const double> t, std::span<const double> e, double fraction) {
  check_time("error_settling_time", t);
  check_size("error_settling_time", "e", t, e);
  if (!(fraction > 0.0 && fraction < 1.0))
    throw std::invalid_argument("error_settling_time: fraction: must be in (0, 1), got " +
                                std::to_string(fraction));
  double peak = 0.0;
  for (double v : e) {
    if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
    peak = std::max(peak, std::abs(v));
  }
  if (peak == 0.0) return 0.0;
  const double band = fraction * peak;
  const size_t n = e.size();
  if (std::abs(e[n - 1]) > band) return std::numeric_limits<double>::quiet_NaN();
  // Last sample outside the band; the exit lies between it and the next one.
  size_t last_out = n;
  for (size_t k = n; k-- > 0;)
    if (std::abs(e[k]) > band) {
      last_out = k;
      break;
    }
  if (last_out == n) return 0.0;
  const double a0 = std::abs(e[last_out]), a1 = std::abs(e[last_out + 1]);
  const double s = (a0 - band) / (a0 - a1);  // a0 > band >= a1, so s in (0, 1]
  const double t_exit = t[last_out] + s * (t[last_out + 1] - t[last_out]);
  return t_exit - t.front();
}

double mean_rate(std::span<const double> t, std::span<const double> x) {
  check_time("mean_rate", t);
  check_size("mean_rate", "x", t, x);
  return (x.back() - x.front()) / (t.back() - t.front());
}

double final_window_mean(std::span<const double> t, std::span<const double> y, double window) {
  check_time("final_window_mean", t);
  check_size("final_window_mean", "y", t, y);
  if (!(std::isfinite(window) && window > 0.0))
    throw std::invalid_argument("final_window_mean: window: must be finite and > 0, got " +
                                std::to_string(window));
  const double start = std::max(t.front(), t.back() - window);
  double area = 0.0;
  for (size_t k = 1; k < t.size(); ++k) {
    if (t[k] <= start) continue;
    double ta = t[k - 1], ya = y[k - 1];
    if (ta < start) {  // partial interval: interpolate y at the window start
      ya = y[k - 1] + (y[k] - y[k - 1]) * (start - ta) / (t[k] - ta);
      ta = start;
    }
    area += 0.5 * (ya + y[k]) * (t[k] - ta);
  }
  return area / (t.back() - start);
}

}  // namespace tuner
