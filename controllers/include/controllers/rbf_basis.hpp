// Gaussian radial basis function used by the RBF compensator (seed section 3.1, Figure 3)
// and by the least-squares fit of its weights (tuner/rbf_fit). One definition for both.
//
//   h_j(x) = exp( -||x - c_j||^2 / (2 b_j^2) )
//
// x: network input (dimension m), c_j: centre of hidden node j (dimension m), b_j > 0: width
// of node j (same unit as x). Templated on the scalar so that Ceres Jets can differentiate it.
// Thread safety: pure function.
#pragma once

#include <cmath>
#include <cstddef>
#include <type_traits>

namespace controllers {

/// Activation of one Gaussian hidden node. `x` and `centre` point to `dim` values.
template <typename T, typename U = T>
T rbf_gaussian(const U* x, const T* centre, const T& width, std::size_t dim) {
  using std::exp;
  T r2 = T(0);
  for (std::size_t i = 0; i < dim; ++i) {
    const T d = T(x[i]) - centre[i];
    r2 += d * d;
  }
  const T arg = -r2 / (T(2) * width * width);
  if constexpr (std::is_same_v<T, double>) {
    // exp is exactly 0 there; libm reaches that through its slow underflow path (a node far
    // from the input is common: a tenth of a rollout's exp time went there).
    if (arg < -746.0) return 0.0;
  }
  return exp(arg);
}

}  // namespace controllers
