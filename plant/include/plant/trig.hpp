// sin and cos of one angle, for the kinematics inner loops (every forward-dynamics evaluation
// takes one pair per joint and one for the heading), and tanh for the friction model.
//
// Why our own: libm's sincos was the largest single cost of an RK4 step after the dynamics
// themselves (15 % of it), and libm's results may change between C library versions, while the
// product promises the same numbers for the same job. This one is a few dozen floating-point
// operations without branches on the data path, and its results depend only on IEEE double
// arithmetic (the project builds with -ffp-contract=off).
//
// Method: Cody-Waite reduction x = k pi/2 + r with pi/2 split in three 33-bit parts (exact
// products for |k| < 2^20) and a fourth for the remainder, then the fdlibm minimax polynomials
// on |r| <= pi/4 (their published coefficients; errors below 2^-58 on the interval). Accuracy,
// checked by tests/plant/trig_test.cpp against libm: within 1 ulp of sin and cos for
// |x| <= 4 pi (every joint and heading angle in practice), within 2 ulp for |x| <= 1e5 rad
// (there one ulp of x is already 1e-11 rad); beyond that, and for NaN and infinities, it calls
// libm.
//
// Thread safety: pure functions.
#pragma once

#include <cmath>

namespace plant {

/// s = sin(x), c = cos(x), x in rad.
inline void sin_cos(double x, double* s, double* c) {
  if (!(std::fabs(x) <= 1e5)) {  // also NaN and infinities
    *s = std::sin(x);
    *c = std::cos(x);
    return;
  }
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;   // first 33 bits of pi/2
  constexpr double kPio2_2 = 6.07710050630396597660e-11;   // next 33 bits
  constexpr double kPio2_3 = 2.02226624871116645580e-21;   // next 33 bits
  constexpr double kPio2_3t = 8.47842766036889956997e-32;  // pi/2 - the three above
  constexpr double kRound = 6755399441055744.0;            // 1.5 * 2^52: rounds to an integer
  const double k = (x * kTwoOverPi + kRound) - kRound;     // nearest integer to x / (pi/2)
  const int q = static_cast<int>(k);
  double r = x - k * kPio2_1;
  r -= k * kPio2_2;
  r -= k * kPio2_3;
  r -= k * kPio2_3t;  // matters within ~1e-15 of a multiple of pi/2, where r itself is tiny
  const double z = r * r;
  // fdlibm __kernel_sin / __kernel_cos coefficients.
  const double sp = 8.33333333332248946124e-03 +
                    z * (-1.98412698298579493134e-04 +
                         z * (2.75573137070700676789e-06 +
                              z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)));
  const double sr = r + r * z * (-1.66666666666666324348e-01 + z * sp);
  const double cp =
      4.16666666666666019037e-02 +
      z * (-1.38888888888741095749e-03 +
           z * (2.48015872894767294178e-05 +
                z * (-2.75573143513906633035e-07 +
                     z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11))));
  const double cr = 1.0 - (0.5 * z - z * z * cp);
  // Quadrant q mod 4: (sin, cos) = (sr, cr), (cr, -sr), (-sr, -cr), (-cr, sr).
  const double a = (q & 1) ? cr : sr;
  const double b = (q & 1) ? sr : cr;
  *s = (q & 2) ? -a : a;
  *c = ((q + 1) & 2) ? -b : b;
}

/// tanh(x), for the smoothed Coulomb friction of every wheel and joint (five calls per
/// forward-dynamics evaluation), where libm's tanh (through expm1) cost as much as the mass
/// matrix. |x| < 0.625: x + x z P(z) / Q(z), z = x^2, with the Cephes library's published
/// rational coefficients; 0.625 <= |x| < 22: (1 - e) / (1 + e) with e = exp(-2 |x|) <= 0.29
/// (no cancellation; libm's exp is several times cheaper than expm1); from 22 on +-1, as in
/// libm. Within 2 ulp of libm's tanh (tests/plant/trig_test.cpp).
inline double tanh_fast(double x) {
  const double a = std::fabs(x);
  if (a < 0.625) {
    const double z = x * x;
    const double p =
        (-9.64399179425052238628e-1 * z - 9.92877231001918586564e1) * z - 1.61468768441708447952e3;
    const double q = ((z + 1.12811678491632931402e2) * z + 2.23548839060100448583e3) * z +
                     4.84406305325125486048e3;
    return x + x * z * (p / q);
  }
  if (!(a < 22.0)) return a >= 22.0 ? std::copysign(1.0, x) : x;  // x NaN: NaN
  const double e = std::exp(-2.0 * a);
  return std::copysign((1.0 - e) / (1.0 + e), x);
}

}  // namespace plant
