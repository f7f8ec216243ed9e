// Adaptive unscented Kalman filter (AUKF) with Sage-Husa estimation of the measurement noise
// covariance; the estimator of "aukf_nmpc" (predictive.hpp).
//
// Unscented transform (Julier & Uhlmann 1997; scaled form of Wan & van der Merwe 2000):
//   lambda = alpha^2 (n + kappa) - n,  sigma points chi_0 = x, chi_{i, i+n} = x +- sqrt(n+lambda)
//   L_i (L L' = P, Cholesky, column i), weights Wm_0 = lambda/(n+lambda),
//   Wc_0 = Wm_0 + 1 - alpha^2 + beta, Wm_i = Wc_i = 1/(2(n+lambda)).
// Predict (x_{k+1} = f(x_k) + w, w ~ N(0, Q)): x- = sum Wm f(chi), P- = sum Wc (.)(.)' + Q.
// Update (z = h(x) + v, v ~ N(0, R)): sigma points redrawn from (x-, P-), Z_i = h(chi_i),
//   z^ = sum Wm Z, Pzz0 = sum Wc (Z - z^)(Z - z^)', Pxz = sum Wc (chi - x-)(Z - z^)',
//   innovation eps = z - z^ (the caller's residual, e.g. with angle wrapping),
//   Sage-Husa (Sage & Husa 1969; the usual UKF form, e.g. Hu, Zhang et al.):
//     d_k = (1 - b) / (1 - b^(k+1)),  R_k = (1 - d_k) R_{k-1} + d_k (eps eps' - Pzz0),
//   kept DIAGONAL (sensors independent) and floored, R_ii >= r_floor_i (the raw estimate can go
//   negative), then S = Pzz0 + R_k, K = Pxz S^-1, x = x- + K eps, P = P- - K S K'.
// Q is not adapted: estimating Q and R together from the same innovations is not identifiable in
// general, and Sage-Husa Q estimates lose positive definiteness; Q is the tuned process noise.
// Redrawing the sigma points before the update makes the filter equal the (adaptive) Kalman
// filter exactly, up to rounding, when f and h are linear (tested).
//
// Failure is data: predict()/update() return false when a Cholesky factorisation fails or a
// result is not finite; the state is then left as before the call (the caller resets/counts).
// Sizes are compile-time (NX states, NZ measurements): no allocation. Thread safety: one
// filter per rollout.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

namespace controllers {

struct UkfOptions {
  double alpha = 1.0;        ///< spread of the sigma points (> 0)
  double beta = 2.0;         ///< prior-distribution term (2: Gaussian)
  double kappa = 0.0;        ///< secondary scaling (n + kappa > 0)
  bool adaptive = true;      ///< Sage-Husa measurement-noise estimation
  double forgetting = 0.98;  ///< b in (0, 1): memory of ~1/(1 - b) steps
};

template <int NX, int NZ>
class AdaptiveUkf {
 public:
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecZ = Eigen::Matrix<double, NZ, 1>;
  using MatX = Eigen::Matrix<double, NX, NX>;
  using MatZ = Eigen::Matrix<double, NZ, NZ>;
  using MatXZ = Eigen::Matrix<double, NX, NZ>;
  static constexpr int kSigma = 2 * NX + 1;

  /// x0, P0 (> 0), Q (process noise per step, >= 0), R0 (diagonal, > 0), r_floor (NZ, >= 0).
  void init(const VecX& x0, const MatX& P0, const MatX& Q, const MatZ& R0, const VecZ& r_floor,
            const UkfOptions& options) {
    x_ = x0;
    P_ = P0;
    Q_ = Q;
    R_ = R0;
    r_floor_ = r_floor;
    opt_ = options;
    const double n = NX;
    const double lambda = options.alpha * options.alpha * (n + options.kappa) - n;
    gamma_ = std::sqrt(n + lambda);
    wm0_ = lambda / (n + lambda);
    wc0_ = wm0_ + 1.0 - options.alpha * options.alpha + options.beta;
    wi_ = 0.5 / (n + lambda);
    b_power_ = 1.0;
    updates_ = 0;
  }

  /// x_{k+1} = f(x_k) per sigma point: f(const VecX&, VecX&).
  template <typename F>
  bool predict(F&& f) {
    if (!draw(x_, P_)) return false;
    for (int i = 0; i < kSigma; ++i) {
      VecX y;
      f(chi_[i], y);
      chi_[i] = y;
    }
    VecX x = wm0_ * chi_[0];
    for (int i = 1; i < kSigma; ++i) x += wi_ * chi_[i];
    MatX P = Q_;
    for (int i = 0; i < kSigma; ++i) {
      const VecX d = chi_[i] - x;
      P.noalias() += (i == 0 ? wc0_ : wi_) * d * d.transpose();
    }
    if (!x.allFinite() || !P.allFinite()) return false;
    x_ = x;
    P_ = 0.5 * (P + P.transpose());
    return true;
  }

  /// Measurement update with z, h(const VecX&, VecZ&) and residual(const VecZ& z,
  /// const VecZ& z_hat, VecZ& eps) (e.g. eps = z - z_hat with angle wrapping).
  template <typename H, typename Res>
  bool update(const VecZ& z, H&& h, Res&& residual) {
    if (!z.allFinite() || !draw(x_, P_)) return false;
    std::array<VecZ, kSigma> Z;
    for (int i = 0; i < kSigma; ++i) h(chi_[i], Z[i]);
    VecZ z_hat = wm0_ * Z[0];
    for (int i = 1; i < kSigma; ++i) z_hat += wi_ * Z[i];
    MatZ Pzz = MatZ::Zero();
    MatXZ Pxz = MatXZ::Zero();
    for (int i = 0; i < kSigma; ++i) {
      const double w = i == 0 ? wc0_ : wi_;
      VecZ dz;
      residual(Z[i], z_hat, dz);
      Pzz.noalias() += w * dz * dz.transpose();
      Pxz.noalias() += w * (chi_[i] - x_) * dz.transpose();
    }
    VecZ eps;
    residual(z, z_hat, eps);
    MatZ R = R_;
    if (opt_.adaptive) {
      b_power_ *= opt_.forgetting;
      const double d = (1.0 - opt_.forgetting) / (1.0 - b_power_);
      for (int j = 0; j < NZ; ++j) {
        const double raw = (1.0 - d) * R_(j, j) + d * (eps(j) * eps(j) - Pzz(j, j));
        R(j, j) = std::max(raw, r_floor_(j));
      }
    }
    const MatZ S = Pzz + R;
    Eigen::LLT<MatZ> llt(S);
    if (llt.info() != Eigen::Success) return false;
    const MatXZ K = llt.solve(Pxz.transpose()).transpose();
    const VecX x = x_ + K * eps;
    const MatX P = P_ - K * S * K.transpose();
    if (!x.allFinite() || !P.allFinite() || !R.allFinite()) return false;
    x_ = x;
    P_ = 0.5 * (P + P.transpose());
    R_ = R;
    ++updates_;
    return true;
  }

  const VecX& state() const { return x_; }
  const MatX& covariance() const { return P_; }
  const MatZ& measurement_noise() const { return R_; }  ///< current R estimate
  long updates() const { return updates_; }

 private:
  bool draw(const VecX& x, const MatX& P) {
    Eigen::LLT<MatX> llt(P);
    if (llt.info() != Eigen::Success) return false;
    const MatX L = llt.matrixL();
    chi_[0] = x;
    for (int i = 0; i < NX; ++i) {
      chi_[1 + i] = x + gamma_ * L.col(i);
      chi_[1 + NX + i] = x - gamma_ * L.col(i);
    }
    return L.allFinite();
  }

  VecX x_ = VecX::Zero();
  MatX P_ = MatX::Identity(), Q_ = MatX::Zero();
  MatZ R_ = MatZ::Identity();
  VecZ r_floor_ = VecZ::Zero();
  UkfOptions opt_{};
  double gamma_ = 1.0, wm0_ = 0.0, wc0_ = 0.0, wi_ = 0.0, b_power_ = 1.0;
  long updates_ = 0;
  std::array<VecX, kSigma> chi_;
};

}  // namespace controllers
