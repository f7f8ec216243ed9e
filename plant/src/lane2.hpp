// Private: two doubles in one SSE2 register, for evaluating the recursive dynamics of two
// states at once (dynamics.cpp, forward_dynamics_pair()).
//
// Every operation is the IEEE double operation of each lane (SSE2 add, sub, mul, div, sign
// flip, compare-and-select; no fused multiply-add, which x86-64's baseline lacks and the
// project disables with -ffp-contract=off), so code written once over a scalar type S gives,
// instantiated with S = Lane2, exactly the results of S = double in each lane. SSE2 is part of
// every x86-64 processor. Elsewhere a portable two-element fallback does the same arithmetic.
#pragma once

#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace plant::detail {

#if defined(__SSE2__)
struct Lane2 {
  __m128d v;
  Lane2() = default;
  Lane2(double x) : v(_mm_set1_pd(x)) {}  // NOLINT: broadcast, as a double literal reads
  explicit Lane2(__m128d x) : v(x) {}
  static Lane2 of(double lane0, double lane1) { return Lane2(_mm_set_pd(lane1, lane0)); }
  double lane0() const { return _mm_cvtsd_f64(v); }
  double lane1() const { return _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); }
};
inline Lane2 operator+(Lane2 a, Lane2 b) {
  return Lane2(_mm_add_pd(a.v, b.v));
}
inline Lane2 operator-(Lane2 a, Lane2 b) {
  return Lane2(_mm_sub_pd(a.v, b.v));
}
inline Lane2 operator*(Lane2 a, Lane2 b) {
  return Lane2(_mm_mul_pd(a.v, b.v));
}
inline Lane2 operator/(Lane2 a, Lane2 b) {
  return Lane2(_mm_div_pd(a.v, b.v));
}
inline Lane2 operator-(Lane2 a) {  // sign flip, as the scalar -x
  return Lane2(_mm_xor_pd(a.v, _mm_set1_pd(-0.0)));
}
/// x where x > 0, NaN elsewhere (NaN included), per lane.
inline Lane2 positive_or_nan(Lane2 x) {
  const __m128d ok = _mm_cmpgt_pd(x.v, _mm_setzero_pd());
  const __m128d nan = _mm_set1_pd(std::numeric_limits<double>::quiet_NaN());
  return Lane2(_mm_or_pd(_mm_and_pd(ok, x.v), _mm_andnot_pd(ok, nan)));
}
/// t > lim ? lim : (t < -lim ? -lim : t), per lane (a NaN t stays NaN).
inline Lane2 clamp_symmetric(Lane2 t, Lane2 lim) {
  const Lane2 neg = -lim;
  const __m128d hi = _mm_cmpgt_pd(t.v, lim.v), lo = _mm_cmplt_pd(t.v, neg.v);
  const __m128d below = _mm_or_pd(_mm_and_pd(lo, neg.v), _mm_andnot_pd(lo, t.v));
  return Lane2(_mm_or_pd(_mm_and_pd(hi, lim.v), _mm_andnot_pd(hi, below)));
}
#else
struct Lane2 {
  double a, b;
  Lane2() = default;
  Lane2(double x) : a(x), b(x) {}  // NOLINT
  static Lane2 of(double lane0, double lane1) {
    Lane2 r;
    r.a = lane0;
    r.b = lane1;
    return r;
  }
  double lane0() const { return a; }
  double lane1() const { return b; }
};
inline Lane2 operator+(Lane2 x, Lane2 y) {
  return Lane2::of(x.a + y.a, x.b + y.b);
}
inline Lane2 operator-(Lane2 x, Lane2 y) {
  return Lane2::of(x.a - y.a, x.b - y.b);
}
inline Lane2 operator*(Lane2 x, Lane2 y) {
  return Lane2::of(x.a * y.a, x.b * y.b);
}
inline Lane2 operator/(Lane2 x, Lane2 y) {
  return Lane2::of(x.a / y.a, x.b / y.b);
}
inline Lane2 operator-(Lane2 x) {
  return Lane2::of(-x.a, -x.b);
}
inline double positive_or_nan(double x);
inline double clamp_symmetric(double t, double lim);
inline Lane2 positive_or_nan(Lane2 x) {
  return Lane2::of(positive_or_nan(x.a), positive_or_nan(x.b));
}
inline Lane2 clamp_symmetric(Lane2 t, Lane2 lim) {
  return Lane2::of(clamp_symmetric(t.a, lim.a), clamp_symmetric(t.b, lim.b));
}
#endif

inline Lane2& operator+=(Lane2& a, Lane2 b) {
  return a = a + b;
}
inline Lane2& operator-=(Lane2& a, Lane2 b) {
  return a = a - b;
}
inline Lane2& operator*=(Lane2& a, Lane2 b) {
  return a = a * b;
}

inline double positive_or_nan(double x) {
  return x > 0.0 ? x : std::numeric_limits<double>::quiet_NaN();
}
inline double clamp_symmetric(double t, double lim) {
  return t > lim ? lim : (t < -lim ? -lim : t);
}

/// f applied to each lane (scalar code: sin, cos, tanh).
template <typename F>
inline Lane2 per_lane(Lane2 x, F&& f) {
  return Lane2::of(f(x.lane0()), f(x.lane1()));
}
template <typename F>
inline double per_lane(double x, F&& f) {
  return f(x);
}

/// Number of states a scalar type carries.
template <typename S>
inline constexpr int kLanes = 1;
template <>
inline constexpr int kLanes<Lane2> = 2;

}  // namespace plant::detail
