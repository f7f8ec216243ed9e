#include "controllers/box_qp.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "plant/kinematics.hpp"

namespace controllers {

std::string to_string(BoxQpStatus status) {
  switch (status) {
    case BoxQpStatus::kSolved:
      return "solved";
    case BoxQpStatus::kMaxIterations:
      return "max_iterations";
    case BoxQpStatus::kNotPositiveDefinite:
      return "not_positive_definite";
    case BoxQpStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

BoxQpResult solve_box_qp(const MatQp& H, const VecQp& f, const VecQp& lb, const VecQp& ub,
                         int max_iterations, VecQp& x, WorkingSet& set, BoxQpWorkspace& ws) {
  const int n = static_cast<int>(f.size());
  plant::check_size("solve_box_qp: H rows", H.rows(), n);
  plant::check_size("solve_box_qp: H cols", H.cols(), n);
  plant::check_size("solve_box_qp: lb", lb.size(), n);
  plant::check_size("solve_box_qp: ub", ub.size(), n);
  plant::check_size("solve_box_qp: x", x.size(), n);
  BoxQpResult result;
  for (int i = 0; i < n; ++i) {
    if (!(lb(i) <= ub(i)) || std::isnan(lb(i)) || std::isnan(ub(i))) return result;
  }
  if (!H.allFinite() || !f.allFinite()) return result;
  // Feasible start: the warm start clamped, with the working set's variables on their bounds.
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x(i))) x(i) = 0.0;
    x(i) = std::clamp(x(i), lb(i), ub(i));
    if (lb(i) == ub(i)) set[i] = -1;
    if (set[i] < 0 && std::isfinite(lb(i))) {
      x(i) = lb(i);
    } else if (set[i] > 0 && std::isfinite(ub(i))) {
      x(i) = ub(i);
    } else {
      set[i] = 0;
    }
  }
  const double h_norm = H.cwiseAbs().rowwise().sum().maxCoeff();
  const double f_norm = f.cwiseAbs().maxCoeff();
  bool at_subproblem_minimum = false;
  for (int it = 0; it < max_iterations; ++it) {
    result.iterations = it + 1;
    if (!at_subproblem_minimum) {
      // Minimise over the free variables with the working set held.
      int m = 0;
      for (int i = 0; i < n; ++i) {
        if (set[i] == 0) ws.free_index[m++] = i;
      }
      ws.step = VecQp::Zero(n);
      if (m > 0) {
        ws.h_free.resize(m, m);
        ws.rhs.resize(m);
        for (int a = 0; a < m; ++a) {
          const int i = ws.free_index[a];
          double r = -f(i);
          for (int j = 0; j < n; ++j) {
            if (set[j] != 0) r -= H(i, j) * x(j);
          }
          ws.rhs(a) = r;
          for (int b = 0; b < m; ++b) ws.h_free(a, b) = H(i, ws.free_index[b]);
        }
        ws.llt.compute(ws.h_free);
        ++result.factorisations;
        if (ws.llt.info() != Eigen::Success) {
          result.status = BoxQpStatus::kNotPositiveDefinite;
          return result;
        }
        ws.llt.solveInPlace(ws.rhs);  // rhs now holds the subproblem minimiser x_F*
        if (!ws.rhs.allFinite()) {
          result.status = BoxQpStatus::kNotPositiveDefinite;
          return result;
        }
        for (int a = 0; a < m; ++a) ws.step(ws.free_index[a]) = ws.rhs(a) - x(ws.free_index[a]);
      }
      // Longest feasible step towards the subproblem minimiser.
      double alpha = 1.0;
      int blocking = -1;
      std::int8_t side = 0;
      for (int a = 0; a < m; ++a) {
        const int i = ws.free_index[a];
        const double p = ws.step(i);
        if (p < 0.0 && std::isfinite(lb(i))) {
          const double t = (lb(i) - x(i)) / p;
          if (t < alpha) alpha = t, blocking = i, side = -1;
        } else if (p > 0.0 && std::isfinite(ub(i))) {
          const double t = (ub(i) - x(i)) / p;
          if (t < alpha) alpha = t, blocking = i, side = 1;
        }
      }
      alpha = std::max(alpha, 0.0);
      for (int a = 0; a < m; ++a) x(ws.free_index[a]) += alpha * ws.step(ws.free_index[a]);
      if (blocking >= 0) {
        set[blocking] = side;
        x(blocking) = side < 0 ? lb(blocking) : ub(blocking);
        continue;
      }
      at_subproblem_minimum = true;
    }
    // x minimises the subproblem: check the multipliers of the working set.
    ws.gradient.noalias() = H * x;
    ws.gradient += f;
    const double tol = 1e-9 * (1.0 + f_norm + h_norm * x.cwiseAbs().maxCoeff());
    int release = -1;
    double most_negative = -tol;
    for (int i = 0; i < n; ++i) {
      if (set[i] == 0 || lb(i) == ub(i)) continue;
      const double lambda = set[i] < 0 ? ws.gradient(i) : -ws.gradient(i);
      if (lambda < most_negative) most_negative = lambda, release = i;
    }
    if (release < 0) {
      result.status = BoxQpStatus::kSolved;
      return result;
    }
    set[release] = 0;
    at_subproblem_minimum = false;
  }
  result.status = BoxQpStatus::kMaxIterations;
  return result;
}

// ------------------------------------------------------------------ condensed linear MPC ---

void LinearMpc::build(const MatMpcA& A, const MatMpcB& B, const VecMpcX& q, const VecMpcU& r,
                      int N) {
  const int nx = static_cast<int>(A.rows()), nu = static_cast<int>(B.cols());
  if (N < 1 || N > kMaxMpcHorizon) {
    throw std::invalid_argument("LinearMpc: horizon = " + std::to_string(N) + ": must be in [1, " +
                                std::to_string(kMaxMpcHorizon) + "]");
  }
  plant::check_size("LinearMpc: A cols", A.cols(), nx);
  plant::check_size("LinearMpc: B rows", B.rows(), nx);
  plant::check_size("LinearMpc: q", q.size(), nx);
  plant::check_size("LinearMpc: r", r.size(), nu);
  nx_ = nx, nu_ = nu, N_ = N, n_ = nu * N;
  // G_m = A^m B (m = 0 .. N-1) and A^k (k = 1 .. N).
  std::array<MatMpcB, kMaxMpcHorizon> G;
  std::array<MatMpcA, kMaxMpcHorizon + 1> Ak;
  Ak[0] = MatMpcA::Identity(nx, nx);
  for (int k = 1; k <= N; ++k) Ak[k] = A * Ak[k - 1];
  for (int m = 0; m < N; ++m) G[m] = Ak[m] * B;
  const auto Q = q.asDiagonal();
  // H_ij = R delta_ij + sum_{k = max(i,j)+1}^{N} G_{k-1-i}' Q G_{k-1-j}.
  H_.setZero(n_, n_);
  F_.setZero();
  for (int i = 0; i < N; ++i) {
    for (int j = i; j < N; ++j) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxMpcInputs, kMaxMpcInputs> blk =
          Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxMpcInputs,
                        kMaxMpcInputs>::Zero(nu, nu);
      for (int k = j + 1; k <= N; ++k) blk.noalias() += G[k - 1 - i].transpose() * Q * G[k - 1 - j];
      H_.block(i * nu, j * nu, nu, nu) = blk;
      if (j != i) H_.block(j * nu, i * nu, nu, nu) = blk.transpose();
    }
    H_.block(i * nu, i * nu, nu, nu) += r.asDiagonal().toDenseMatrix();
    // F_i = sum_{k = i+1}^{N} G_{k-1-i}' Q A^k.
    for (int k = i + 1; k <= N; ++k) {
      F_.block(i * nu, 0, nu, nx).noalias() += G[k - 1 - i].transpose() * Q * Ak[k];
    }
  }
  llt_.compute(H_);
}

void LinearMpc::linear_term(const VecMpcX& x0, VecQp& f) const {
  plant::check_size("LinearMpc: x0", x0.size(), nx_);
  f.noalias() = F_.topLeftCorner(n_, nx_) * x0;
}

BoxQpResult LinearMpc::solve(const VecMpcX& x0, const VecMpcU& lb, const VecMpcU& ub,
                             int max_iterations, MpcWarmStart& warm, BoxQpWorkspace& ws) const {
  plant::check_size("LinearMpc: lb", lb.size(), nu_);
  plant::check_size("LinearMpc: ub", ub.size(), nu_);
  VecQp f, lo(n_), hi(n_);
  linear_term(x0, f);
  for (int k = 0; k < N_; ++k) {
    lo.segment(k * nu_, nu_) = lb;
    hi.segment(k * nu_, nu_) = ub;
  }
  // Shift the previous solution by one step (receding horizon warm start).
  if (!warm.valid || warm.inputs.size() != n_) {
    warm.inputs = VecQp::Zero(n_);
    warm.set.fill(0);
  } else {
    for (int i = 0; i + nu_ < n_; ++i) {
      warm.inputs(i) = warm.inputs(i + nu_);
      warm.set[i] = warm.set[i + nu_];
    }
  }
  warm.valid = true;
  if (llt_.info() == Eigen::Success && f.allFinite()) {
    VecQp u = -f;
    llt_.solveInPlace(u);
    bool inside = u.allFinite();
    for (int i = 0; i < n_ && inside; ++i) inside = u(i) >= lo(i) && u(i) <= hi(i);
    if (inside) {
      warm.inputs = u;
      warm.set.fill(0);
      BoxQpResult r;
      r.status = BoxQpStatus::kSolved;
      return r;
    }
  }
  VecQp x = warm.inputs;
  WorkingSet set = warm.set;
  const BoxQpResult r = solve_box_qp(H_, f, lo, hi, max_iterations, x, set, ws);
  if (r.ok()) {
    warm.inputs = x;
    warm.set = set;
  } else {
    for (int i = 0; i < n_; ++i) {
      const double u = std::isfinite(warm.inputs(i)) ? warm.inputs(i) : 0.0;
      warm.inputs(i) = std::clamp(u, lo(i), hi(i));
    }
    warm.set.fill(0);
  }
  return r;
}

}  // namespace controllers
