// Fractional-order operators for a sampled scalar signal at a fixed step (seed section 3.1).
//
// A controller running at period h receives one sample f_k = f(t_k), t_k = k h, per step and
// needs D^alpha f(t_k). Two numerical methods are offered behind one value type:
//
//   Grunwald-Letnikov (GL) convolution, full or short memory:
//     D^alpha f(t_k) ~= h^-alpha sum_{j=0}^{min(k, L)} w_j f(t_{k-j}),
//     w_0 = 1,  w_j = w_{j-1} (1 - (alpha + 1) / j)           (w_j = (-1)^j binom(alpha, j)).
//     First-order accurate, O(h), for smooth f (the Caputo correction below removes the
//     f(0) t^-alpha singularity that would otherwise spoil it; if f - f(0) itself behaves like
//     t^alpha the first steps are only O(h^alpha)). Cost O(min(k, L)) per step; memory
//     24 bytes per sample of capacity.
//
//   Oustaloup recursive approximation over a band [omega_low, omega_high] (rad/s):
//     s^alpha ~= K prod_{k=-N}^{N} (s + w'_k) / (s + w_k),  K = omega_high^alpha,
//     w'_k = omega_low (omega_high/omega_low)^((k + N + (1 - alpha)/2) / (2N + 1))  (zeros),
//     w_k  = omega_low (omega_high/omega_low)^((k + N + (1 + alpha)/2) / (2N + 1))  (poles),
//     realised as 2N+1 first-order sections, each discretised by Tustin (optionally
//     prewarped). Constant cost per step. Supported for |alpha| < 1 only. In-band phase
//     error is about |alpha| (w/omega_high + omega_low/w) rad: make the band ~20x wider than
//     the frequencies of interest on each side (docs/fractional.md).
//
//   Sum of exponentials (SOE), the full-memory GL operator at constant cost (|alpha| < 1):
//     the first L0 = kSoeDirectTerms weights are applied exactly; the tail j >= L0 uses the
//     exact Laplace representation of the GL weights (Beta integral, t = e^-s)
//       w_j = C int_0^inf e^(-j s) phi(s) ds,  phi(s) = e^(alpha s) (1 - e^-s)^alpha,
//       C = -sin(pi alpha) / pi                          (valid for j >= 1, -1 < alpha < 1),
//     discretised by the trapezoidal rule in x = ln s (exponentially convergent), nodes with
//     s J < 0.01 (J = max_samples, the horizon) merged into one by matching mass and first
//     moment. So w_j ~= sum_i c_i r_i^(j - L0), r_i = e^-s_i, and the tail is carried by one
//     recursive state per node, S_i,k = r_i S_i,k-1 + f_{k-L0}. Every tail weight up to the
//     horizon has relative error <= soe_tolerance (tested); no history is ever dropped, so a
//     fractional INTEGRAL keeps its accumulated action (unlike a GL short memory). About 20
//     nodes for the defaults (tolerance 1e-6, horizon 1e5). alpha = 0 is the exact identity.
//
// Order and sign: alpha is any real for GL. alpha > 0 is a derivative, alpha < 0 the
// fractional (Riemann-Liouville) integral of order -alpha, alpha = 0 the identity.
//
// Caputo (seed eq. 1): with `caputo` true and alpha > 0 the operator returns
//   C D^alpha f = RL D^alpha (f - f(0))      (exact for 0 < alpha <= 1),
// where f(0) is the first sample after construction or reset(). So the derivative of a
// constant is zero, as the seed's sliding surface (eq. 2) and reaching law (eq. 3) assume.
// For alpha > 1 the Taylor terms f'(0) t, ... would also be needed; they are not implemented
// and IsValid() rejects caputo with alpha > 1. For alpha <= 0 the flag has no effect: the
// Riemann-Liouville integral is also the Caputo integral.
//
// WARNING - short memory with alpha < 0: a fractional integral's weights behave like
// w_j ~ j^(-alpha-1) / Gamma(-alpha): for -1 < alpha < 0 they decay slower than 1/j, for
// alpha <= -1 they do not decay at all, and their sum grows without bound. The integral is
// the accumulated action of the whole past; a window of L samples forgets everything older
// than L h, so a constant error e is integrated only over the last L h seconds and the
// integral saturates at about e (L h)^(-alpha) / Gamma(1 - alpha) instead of growing like
// e t^(-alpha) / Gamma(1 - alpha): the integral action that removes steady-state error is
// lost, and the dropped part is not small (it is most of the integral once t >> L h). The
// "short memory principle" (Podlubny) is only justified for derivatives (alpha > 0), whose
// weights sum to ~ (L)^-alpha / Gamma(1 - alpha) -> 0 and whose tail error is bounded by
//   |error| <= M (L h)^-alpha / |Gamma(1 - alpha)|,   M = sup |f - f(0)|.
// The same happens, silently, with full memory once more than max_samples samples have been
// seen: memory_truncated() then reports true.
//
// Units: h in seconds; omega_* in rad/s. If f has unit U, D^alpha f has unit U s^-alpha.
// Thread safety: every operator instance is per-rollout state (a history of samples or filter
// states). It must not be shared between threads; copy it instead (copies are independent).
// Allocation: all buffers are sized at construction; reset() and step() never allocate.
#pragma once

#include <array>
#include <complex>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace controllers {

/// Everything needed to build a FractionalOperator. Plain struct with documented defaults;
/// check with IsValid() before use (the factory throws std::invalid_argument otherwise).
struct FractionalSettings {
  enum Method { GrunwaldLetnikov, Oustaloup, SumOfExponentials };

  Method method = GrunwaldLetnikov;
  double alpha = 0.5;        ///< Order; > 0 derivative, < 0 integral. Oustaloup: |alpha| < 1.
  double h = 1e-3;           ///< Sampling step (controller period), s. > 0.
  int memory_length = 0;     ///< GL: past samples kept (window L, L h seconds); 0 = full memory.
  int max_samples = 100000;  ///< GL full memory: capacity in samples (current one included);
                             ///< SumOfExponentials: accuracy horizon J in samples.
  bool caputo = true;        ///< Subtract f(0) for alpha > 0 (seed eq. 1). Requires alpha <= 1.
  double omega_low = 1e-2;   ///< Oustaloup lower band edge omega_b, rad/s. > 0.
  double omega_high = 1e2;   ///< Oustaloup upper band edge omega_h, rad/s. < pi/h (Nyquist).
  int oustaloup_order = 5;   ///< Oustaloup N: 2N+1 first-order sections. 1..50.
  double prewarp_frequency = 0;  ///< Tustin prewarp, rad/s; 0 = plain Tustin (s = 2/h ...).
  /// SumOfExponentials: bound on the relative error of every tail weight w_j, j <= horizon.
  /// In [1e-12, 1e-2].
  double soe_tolerance = 1e-6;

  /// True if the settings can build an operator. Otherwise writes to *why (if non-null) a
  /// message naming the field, its value and the rule, e.g. "h = -0.001: must be > 0".
  bool IsValid(std::string* why) const;
};

/// Fills weights[j] = w_j, j = 0 .. weights.size()-1, of the GL operator of order `alpha`
/// by the recursion w_0 = 1, w_j = w_{j-1} (1 - (alpha + 1)/j). Pure function.
void grunwald_letnikov_weights(double alpha, std::span<double> weights);

/// Riemann-Liouville operator by the Grunwald-Letnikov sum over a ring buffer of `capacity`
/// samples (the current one included, so the memory window is L = capacity - 1 past samples):
///   step(g_k) = h^-alpha sum_{j=0}^{min(k, L)} w_j g_{k-j}.
/// No Caputo correction here: FractionalOperator applies it. Cost O(min(k, L)) per step.
class GrunwaldLetnikovOperator {
 public:
  /// alpha: any finite real; h > 0 (s); capacity >= 1 (samples). Throws std::invalid_argument.
  GrunwaldLetnikovOperator(double alpha, double h, int capacity);

  void reset();             ///< Forget the history (no allocation).
  double step(double g_k);  ///< Push g_k = g(t_k), return the GL sum at t_k.

  double alpha() const { return alpha_; }
  double step_size() const { return h_; }
  int capacity() const { return capacity_; }
  long samples_seen() const { return count_; }
  /// True once a sample has been dropped from the window (history longer than capacity).
  bool memory_truncated() const { return count_ > capacity_; }
  std::span<const double> weights() const { return weights_; }  ///< w_0 .. w_L.

 private:
  double alpha_;
  double h_;
  double scale_;  // h^-alpha
  int capacity_;
  int head_ = 0;  // index of the newest sample in buffer_ (also stored at head_ + capacity_)
  long count_ = 0;
  std::vector<double> weights_;  // capacity_
  std::vector<double> buffer_;   // 2 * capacity_, newest-first window is contiguous
};

/// One first-order discrete section H(z) = (b0 + b1 z^-1) / (1 + a1 z^-1); pole at z = -a1.
struct FirstOrderSection {
  double b0 = 1;
  double b1 = 0;
  double a1 = 0;
};

/// Oustaloup approximation of s^alpha (|alpha| < 1) on [omega_low, omega_high] rad/s with
/// 2N+1 Tustin-discretised first-order sections in cascade, times K = omega_high^alpha.
/// Tustin maps s = c (1 - z^-1)/(1 + z^-1), with c = 2/h, or, if prewarp_frequency = w_p > 0,
/// c = w_p / tan(w_p h / 2) so the discrete response equals the analogue one exactly at w_p.
/// Every analogue pole is real negative, so every discrete pole (c - w_k)/(c + w_k) lies in
/// (-1, 1): the filter is stable for any band. Zero initial state (LTI from rest).
class OustaloupFilter {
 public:
  /// Throws std::invalid_argument on out-of-range arguments (see FractionalSettings rules).
  OustaloupFilter(double alpha, double h, double omega_low, double omega_high, int order,
                  double prewarp_frequency = 0);

  void reset();             ///< Zero every section state (no allocation).
  double step(double x_k);  ///< Push x_k, return the filter output at t_k.

  double alpha() const { return alpha_; }
  double step_size() const { return h_; }
  int order() const { return order_; }                      ///< N.
  double gain() const { return gain_; }                     ///< K = omega_high^alpha.
  std::span<const double> zeros() const { return zeros_; }  ///< w'_k, rad/s, k = -N..N.
  std::span<const double> poles() const { return poles_; }  ///< w_k, rad/s, k = -N..N.
  std::span<const FirstOrderSection> sections() const { return sections_; }
  /// Discrete frequency response K prod H_k(z) at z = exp(j omega h); omega in rad/s.
  std::complex<double> frequency_response(double omega) const;

 private:
  double alpha_;
  double h_;
  int order_;
  double gain_;
  std::vector<double> zeros_;
  std::vector<double> poles_;
  std::vector<FirstOrderSection> sections_;
  std::vector<double> states_;  // one transposed-direct-form state per section
};

/// Number of GL weights the SumOfExponentials operator applies exactly (L0).
inline constexpr int kSoeDirectTerms = 8;

/// Full-memory Riemann-Liouville operator by the Grunwald-Letnikov sum with its tail
/// (j >= kSoeDirectTerms) realised as a sum of exponentials (see the file comment):
///   step(g_k) = h^-alpha (sum_{j<L0} w_j g_{k-j} + sum_i c_i S_i,k),
///   S_i,k = r_i S_i,k-1 + g_{k-L0}.
/// No Caputo correction here: FractionalOperator applies it. Cost O(L0 + nodes) per step.
class SumOfExponentialsOperator {
 public:
  /// |alpha| < 1; h > 0 (s); horizon >= 1 (samples); tolerance in [1e-12, 1e-2].
  /// Throws std::invalid_argument.
  SumOfExponentialsOperator(double alpha, double h, int horizon, double tolerance);

  void reset();             ///< Zero the history and the tail states (no allocation).
  double step(double g_k);  ///< Push g_k = g(t_k), return the approximate full GL sum at t_k.

  double alpha() const { return alpha_; }
  double step_size() const { return h_; }
  int horizon() const { return horizon_; }
  int num_nodes() const { return num_nodes_; }  ///< exponentials of the tail
  /// Approximated weight w_j (exact for j < L0); for tests and diagnostics.
  double weight(long j) const;

 private:
  double alpha_;
  double h_;
  double scale_;  // h^-alpha
  int horizon_;
  int num_nodes_ = 0;
  std::array<double, kSoeDirectTerms> weights_{};  // w_0 .. w_{L0-1}
  static constexpr int kSoeRingMask = 15;          // ring of 16 >= L0 + 1 samples
  static_assert(kSoeDirectTerms + 1 <= kSoeRingMask + 1);
  std::array<double, kSoeRingMask + 1> history_{};  // g_k at head_, g_{k-j} at head_ - j
  int head_ = 0;
  std::vector<double> rates_;   // r_i (padded to a multiple of 4)
  std::vector<double> coeffs_;  // c_i
  std::vector<double> states_;  // S_i
};

/// The value type a controller holds: D^alpha f of a sampled signal, by either method, with the
/// Caputo correction of seed eq. 1. See the file comment for units, accuracy and warnings.
class FractionalOperator {
 public:
  /// Throws std::invalid_argument with the IsValid() message if the settings are invalid.
  explicit FractionalOperator(const FractionalSettings& settings);

  void reset();  ///< Forget history and f(0); the next sample becomes f(0). No allocation.
  /// Push f_k = f(t_k) and return D^alpha f(t_k) (Caputo if enabled). No allocation.
  double step(double f_k);

  double alpha() const { return settings_.alpha; }
  double step_size() const { return settings_.h; }
  FractionalSettings::Method method() const { return settings_.method; }
  const FractionalSettings& settings() const { return settings_; }
  long samples_seen() const { return count_; }
  /// True if history has been discarded (short memory window full, or full memory beyond
  /// max_samples). Always false for Oustaloup and SumOfExponentials (their memory is in
  /// recursive states; SOE accuracy is guaranteed up to max_samples).
  bool memory_truncated() const;
  /// f(0) subtracted by the Caputo correction (0 if not applied or no sample seen yet).
  double initial_value() const { return initial_value_; }

  /// The underlying method, or nullptr if the other one is in use.
  const GrunwaldLetnikovOperator* grunwald_letnikov() const;
  const OustaloupFilter* oustaloup() const;
  const SumOfExponentialsOperator* sum_of_exponentials() const;

 private:
  FractionalSettings settings_;
  std::variant<GrunwaldLetnikovOperator, OustaloupFilter, SumOfExponentialsOperator> impl_;
  bool subtract_initial_;  // caputo && alpha > 0
  double initial_value_ = 0;
  long count_ = 0;
};

/// Factory: validates and builds. Throws std::invalid_argument naming the offending field.
FractionalOperator make_fractional_operator(const FractionalSettings& settings);

}  // namespace controllers
