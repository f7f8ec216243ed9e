#include "controllers/fractional.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace controllers {
namespace {

// Upper limits that only guard against absurd allocations (about 80 MB of weights + history).
constexpr int kMaxCapacity = 5'000'000;
constexpr int kMaxOustaloupOrder = 50;

template <typename T>
bool fail(std::string* why, const char* field, const T& value, const std::string& rule) {
  if (why != nullptr) {
    std::ostringstream os;
    os << field << " = " << value << ": " << rule;
    *why = os.str();
  }
  return false;
}

std::string nyquist_rule(double h) {
  std::ostringstream os;
  os << "must be < pi/h = " << std::numbers::pi / h << " rad/s (Nyquist for h = " << h << " s)";
  return os.str();
}

void throw_if_invalid(const FractionalSettings& settings) {
  std::string why;
  if (!settings.IsValid(&why)) throw std::invalid_argument("FractionalSettings: " + why);
}

using Impl = std::variant<GrunwaldLetnikovOperator, OustaloupFilter, SumOfExponentialsOperator>;

Impl make_impl(const FractionalSettings& s) {
  throw_if_invalid(s);
  if (s.method == FractionalSettings::SumOfExponentials) {
    return SumOfExponentialsOperator(s.alpha, s.h, s.max_samples, s.soe_tolerance);
  }
  if (s.method == FractionalSettings::Oustaloup) {
    return OustaloupFilter(s.alpha, s.h, s.omega_low, s.omega_high, s.oustaloup_order,
                           s.prewarp_frequency);
  }
  const int capacity = s.memory_length > 0 ? s.memory_length + 1 : s.max_samples;
  return GrunwaldLetnikovOperator(s.alpha, s.h, capacity);
}

}  // namespace

bool FractionalSettings::IsValid(std::string* why) const {
  if (method != GrunwaldLetnikov && method != Oustaloup && method != SumOfExponentials) {
    return fail(why, "method", static_cast<int>(method),
                "must be GrunwaldLetnikov, Oustaloup or SumOfExponentials");
  }
  if (!std::isfinite(alpha)) return fail(why, "alpha", alpha, "must be finite");
  if (!(h > 0) || !std::isfinite(h)) return fail(why, "h", h, "must be finite and > 0 (s)");
  if (caputo && alpha > 1) {
    return fail(why, "alpha", alpha,
                "caputo = true requires alpha <= 1 (only the f(0) Taylor term is subtracted); "
                "set caputo = false for the Riemann-Liouville derivative");
  }
  if (method == GrunwaldLetnikov) {
    if (memory_length < 0 || memory_length >= kMaxCapacity) {
      return fail(why, "memory_length", memory_length,
                  "must be 0 (full memory) or in [1, " + std::to_string(kMaxCapacity - 1) + "]");
    }
    if (memory_length == 0 && (max_samples < 1 || max_samples > kMaxCapacity)) {
      return fail(why, "max_samples", max_samples,
                  "must be in [1, " + std::to_string(kMaxCapacity) +
                      "] when memory_length = 0 (full memory)");
    }
    return true;
  }
  if (method == SumOfExponentials) {
    if (!(std::abs(alpha) < 1)) {
      return fail(why, "alpha", alpha, "must satisfy |alpha| < 1 for the SumOfExponentials method");
    }
    if (max_samples < 1 || max_samples > kMaxCapacity) {
      return fail(why, "max_samples", max_samples,
                  "must be in [1, " + std::to_string(kMaxCapacity) +
                      "] (SumOfExponentials accuracy horizon)");
    }
    if (!(soe_tolerance >= 1e-12 && soe_tolerance <= 1e-2)) {
      return fail(why, "soe_tolerance", soe_tolerance, "must be in [1e-12, 1e-2]");
    }
    return true;
  }
  // Oustaloup.
  if (!(std::abs(alpha) < 1)) {
    return fail(why, "alpha", alpha, "must satisfy |alpha| < 1 for the Oustaloup method");
  }
  if (!(omega_low > 0) || !std::isfinite(omega_low)) {
    return fail(why, "omega_low", omega_low, "must be finite and > 0 (rad/s)");
  }
  if (!(omega_high > omega_low) || !std::isfinite(omega_high)) {
    std::ostringstream rule;
    rule << "must be finite and > omega_low = " << omega_low << " (rad/s)";
    return fail(why, "omega_high", omega_high, rule.str());
  }
  if (!(omega_high < std::numbers::pi / h)) {
    return fail(why, "omega_high", omega_high, nyquist_rule(h));
  }
  if (oustaloup_order < 1 || oustaloup_order > kMaxOustaloupOrder) {
    return fail(why, "oustaloup_order", oustaloup_order,
                "must be in [1, " + std::to_string(kMaxOustaloupOrder) + "]");
  }
  if (!(prewarp_frequency >= 0) || !(prewarp_frequency < std::numbers::pi / h)) {
    return fail(why, "prewarp_frequency", prewarp_frequency,
                "must be 0 (no prewarp) or " + nyquist_rule(h));
  }
  return true;
}

void grunwald_letnikov_weights(double alpha, std::span<double> weights) {
  if (weights.empty()) return;
  weights[0] = 1.0;
  for (std::size_t j = 1; j < weights.size(); ++j) {
    weights[j] = weights[j - 1] * (1.0 - (alpha + 1.0) / static_cast<double>(j));
  }
}

// ---------------------------------------------------------------------------------------------
// GrunwaldLetnikovOperator

GrunwaldLetnikovOperator::GrunwaldLetnikovOperator(double alpha, double h, int capacity)
    : alpha_(alpha), h_(h), scale_(std::pow(h, -alpha)), capacity_(capacity) {
  if (!std::isfinite(alpha))
    throw std::invalid_argument("GrunwaldLetnikovOperator: alpha not finite");
  if (!(h > 0) || !std::isfinite(h)) {
    throw std::invalid_argument("GrunwaldLetnikovOperator: h = " + std::to_string(h) +
                                ": must be finite and > 0");
  }
  if (capacity < 1 || capacity > kMaxCapacity) {
    throw std::invalid_argument("GrunwaldLetnikovOperator: capacity = " + std::to_string(capacity) +
                                ": must be in [1, " + std::to_string(kMaxCapacity) + "]");
  }
  weights_.resize(static_cast<std::size_t>(capacity_));
  grunwald_letnikov_weights(alpha_, weights_);
  buffer_.assign(2 * static_cast<std::size_t>(capacity_), 0.0);
}

void GrunwaldLetnikovOperator::reset() {
  std::fill(buffer_.begin(), buffer_.end(), 0.0);
  head_ = 0;
  count_ = 0;
}

double GrunwaldLetnikovOperator::step(double g_k) {
  // Newest sample goes one slot "left"; it is written twice so that the window
  // g_k, g_{k-1}, ..., g_{k-L} is the contiguous range buffer_[head_ .. head_ + L].
  head_ = (head_ == 0) ? capacity_ - 1 : head_ - 1;
  buffer_[head_] = g_k;
  buffer_[head_ + capacity_] = g_k;
  ++count_;
  const Eigen::Index terms = static_cast<Eigen::Index>(std::min<long>(count_, capacity_));
  const Eigen::Map<const Eigen::VectorXd> w(weights_.data(), terms);
  const Eigen::Map<const Eigen::VectorXd> g(buffer_.data() + head_, terms);
  return scale_ * w.dot(g);
}

// ---------------------------------------------------------------------------------------------
// OustaloupFilter

OustaloupFilter::OustaloupFilter(double alpha, double h, double omega_low, double omega_high,
                                 int order, double prewarp_frequency)
    : alpha_(alpha), h_(h), order_(order), gain_(std::pow(omega_high, alpha)) {
  FractionalSettings check;
  check.method = FractionalSettings::Oustaloup;
  check.caputo = false;
  check.alpha = alpha;
  check.h = h;
  check.omega_low = omega_low;
  check.omega_high = omega_high;
  check.oustaloup_order = order;
  check.prewarp_frequency = prewarp_frequency;
  std::string why;
  if (!check.IsValid(&why)) throw std::invalid_argument("OustaloupFilter: " + why);

  const int sections = 2 * order + 1;
  zeros_.resize(sections);
  poles_.resize(sections);
  sections_.resize(sections);
  states_.assign(sections, 0.0);

  const double ratio = omega_high / omega_low;
  // Tustin: s = c (1 - z^-1) / (1 + z^-1); prewarped so that the response is exact at w_p.
  const double c =
      prewarp_frequency > 0 ? prewarp_frequency / std::tan(0.5 * prewarp_frequency * h) : 2.0 / h;
  for (int i = 0; i < sections; ++i) {
    const int k = i - order;  // k = -N .. N
    const double zero = omega_low * std::pow(ratio, (k + order + 0.5 * (1 - alpha)) /
                                                        static_cast<double>(sections));
    const double pole = omega_low * std::pow(ratio, (k + order + 0.5 * (1 + alpha)) /
                                                        static_cast<double>(sections));
    zeros_[i] = zero;
    poles_[i] = pole;
    // (s + zero)/(s + pole) -> ((c + zero) + (zero - c) z^-1) / ((c + pole) + (pole - c) z^-1).
    const double den = c + pole;
    sections_[i] = FirstOrderSection{(c + zero) / den, (zero - c) / den, (pole - c) / den};
  }
}

void OustaloupFilter::reset() {
  std::fill(states_.begin(), states_.end(), 0.0);
}

double OustaloupFilter::step(double x_k) {
  double x = x_k;
  for (std::size_t i = 0; i < sections_.size(); ++i) {
    const FirstOrderSection& sec = sections_[i];
    const double y = sec.b0 * x + states_[i];  // transposed direct form II
    states_[i] = sec.b1 * x - sec.a1 * y;
    x = y;
  }
  return gain_ * x;
}

std::complex<double> OustaloupFilter::frequency_response(double omega) const {
  const std::complex<double> zinv = std::polar(1.0, -omega * h_);
  std::complex<double> H = gain_;
  for (const FirstOrderSection& sec : sections_) {
    H *= (sec.b0 + sec.b1 * zinv) / (1.0 + sec.a1 * zinv);
  }
  return H;
}

// ---------------------------------------------------------------------------------------------
// SumOfExponentialsOperator

SumOfExponentialsOperator::SumOfExponentialsOperator(double alpha, double h, int horizon,
                                                     double tolerance)
    : alpha_(alpha), h_(h), scale_(std::pow(h, -alpha)), horizon_(horizon) {
  FractionalSettings check;
  check.method = FractionalSettings::SumOfExponentials;
  check.caputo = false;
  check.alpha = alpha;
  check.h = h;
  check.max_samples = horizon;
  check.soe_tolerance = tolerance;
  std::string why;
  if (!check.IsValid(&why)) throw std::invalid_argument("SumOfExponentialsOperator: " + why);
  grunwald_letnikov_weights(alpha_, weights_);
  if (alpha_ == 0.0) return;  // identity: w_j = 0 for j >= 1, exactly

  // w_j = C int e^(-j s) phi(s) ds = C int exp(x - j e^x) phi(e^x) dx, trapezoid in x = ln s.
  // For j >> 1 the integrand is ~ exp(b x - j e^x), b = 1 + alpha, whose Fourier transform is
  // Gamma(b - i w): by Poisson summation the relative error of step dx is about
  // 2 |Gamma(b + i y)| / Gamma(b) ~ 2 sqrt(2 pi) y^(b - 1/2) e^(-pi y / 2) / Gamma(b), y = 2 pi/dx.
  const double pi = std::numbers::pi;
  const double C = -std::sin(pi * alpha_) / pi;
  const double b = 1.0 + alpha_;
  const double target = 0.5 * tolerance * std::tgamma(b) / (2.0 * std::sqrt(2.0 * pi));
  double y = 2.0 / pi * std::log(1.0 / target);
  for (int it = 0; it < 4; ++it) {
    y = 2.0 / pi * (std::log(1.0 / target) + std::max(b - 0.5, 0.0) * std::log(y));
  }
  const double dx = 2.0 * pi / y;
  const double L0 = kSoeDirectTerms;
  const double J = horizon_;
  // Upper end: e^(-(L0 - alpha) s) below tolerance * 1e-2 relative to w_L0 ~ L0^(-1-alpha).
  const double s_max =
      (std::log(100.0 / tolerance) + b * std::log(L0)) / (L0 - std::max(alpha_, 0.0));
  // Lower end: the part of the integral below s_min, ~ C s_min^b / b, is added to the lumped
  // node; s_min makes it negligible even relative to w_J itself.
  const double s_min = std::pow(1e-3 * tolerance * b, 1.0 / b) / J * 1e-3;
  // Nodes with j s < theta for every j <= J are merged into one node matching mass and first
  // moment; the second-order remainder is <= ~0.02 theta^2 relative (density ~ s^alpha).
  const double s_lump = std::min(0.05, 3.0 * std::sqrt(tolerance)) / J;
  double lump_mass = C * std::pow(s_min, b) / b;
  double lump_moment = 0.0;
  for (double x = std::log(s_max); x > std::log(s_min); x -= dx) {
    const double s = std::exp(x);
    const double phi = std::exp(alpha_ * s) * std::pow(-std::expm1(-s), alpha_);
    const double c = C * dx * s * phi;
    if (s < s_lump) {
      lump_mass += c;
      lump_moment += c * s;
    } else {
      rates_.push_back(std::exp(-s));
      coeffs_.push_back(c * std::exp(-L0 * s));  // referred to j - L0
    }
  }
  if (lump_mass != 0.0) {
    const double s_bar = lump_moment / lump_mass;
    rates_.push_back(std::exp(-s_bar));
    coeffs_.push_back(lump_mass * std::exp(-L0 * s_bar));
  }
  num_nodes_ = static_cast<int>(rates_.size());
  while (rates_.size() % 4 != 0) {  // padding for step(): inert nodes
    rates_.push_back(0.0);
    coeffs_.push_back(0.0);
  }
  states_.assign(rates_.size(), 0.0);
}

void SumOfExponentialsOperator::reset() {
  history_.fill(0.0);
  head_ = 0;
  std::fill(states_.begin(), states_.end(), 0.0);
}

double SumOfExponentialsOperator::step(double g_k) {
  // The last L0 + 1 samples live in a ring (no shifting: a shifted array read back as packets
  // stalls on store forwarding, which was a third of this function's time).
  head_ = (head_ + 1) & kSoeRingMask;
  history_[head_] = g_k;
  double direct = 0.0;
  for (int j = 0; j < kSoeDirectTerms; ++j) {
    direct += weights_[j] * history_[(head_ - j) & kSoeRingMask];
  }
  // S_i <- r_i S_i + g_{k-L0}; tail = sum_i c_i S_i. The node arrays are padded to a multiple
  // of 4 with r = c = 0; four partial sums let the compiler use packed arithmetic.
  const double g_old = history_[(head_ - kSoeDirectTerms) & kSoeRingMask];
  const std::size_t n = rates_.size();
  double* st = states_.data();
  const double* r = rates_.data();
  const double* c = coeffs_.data();
  double acc[4] = {0.0, 0.0, 0.0, 0.0};
  for (std::size_t i = 0; i < n; i += 4) {
    for (std::size_t u = 0; u < 4; ++u) {
      st[i + u] = r[i + u] * st[i + u] + g_old;
      acc[u] += c[i + u] * st[i + u];
    }
  }
  const double tail = (acc[0] + acc[1]) + (acc[2] + acc[3]);
  return scale_ * (direct + tail);
}

double SumOfExponentialsOperator::weight(long j) const {
  if (j < 0) return 0.0;
  if (j < kSoeDirectTerms) return weights_[static_cast<std::size_t>(j)];
  double w = 0.0;
  for (std::size_t i = 0; i < rates_.size(); ++i) {
    w += coeffs_[i] * std::pow(rates_[i], static_cast<double>(j - kSoeDirectTerms));
  }
  return w;
}

// ---------------------------------------------------------------------------------------------
// FractionalOperator

FractionalOperator::FractionalOperator(const FractionalSettings& settings)
    : settings_(settings),
      impl_(make_impl(settings)),
      subtract_initial_(settings.caputo && settings.alpha > 0) {}

void FractionalOperator::reset() {
  std::visit([](auto& op) { op.reset(); }, impl_);
  initial_value_ = 0;
  count_ = 0;
}

// Seed eq. 1 (Caputo derivative, 0 < alpha <= 1): C D^alpha f = RL D^alpha (f - f(0)), the
// Riemann-Liouville operator applied by the chosen method to the signal minus its first sample.
double FractionalOperator::step(double f_k) {
  if (count_ == 0 && subtract_initial_) initial_value_ = f_k;
  ++count_;
  const double g_k = f_k - initial_value_;
  if (auto* gl = std::get_if<GrunwaldLetnikovOperator>(&impl_)) return gl->step(g_k);
  if (auto* soe = std::get_if<SumOfExponentialsOperator>(&impl_)) return soe->step(g_k);
  auto* filter = std::get_if<OustaloupFilter>(&impl_);
  assert(filter != nullptr);
  return filter->step(g_k);
}

bool FractionalOperator::memory_truncated() const {
  const auto* gl = grunwald_letnikov();
  return gl != nullptr && gl->memory_truncated();
}

const GrunwaldLetnikovOperator* FractionalOperator::grunwald_letnikov() const {
  return std::get_if<GrunwaldLetnikovOperator>(&impl_);
}

const OustaloupFilter* FractionalOperator::oustaloup() const {
  return std::get_if<OustaloupFilter>(&impl_);
}

const SumOfExponentialsOperator* FractionalOperator::sum_of_exponentials() const {
  return std::get_if<SumOfExponentialsOperator>(&impl_);
}

FractionalOperator make_fractional_operator(const FractionalSettings& settings) {
  return FractionalOperator(settings);
}

}  // namespace controllers
