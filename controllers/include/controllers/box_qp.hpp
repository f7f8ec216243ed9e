// Small dense box-constrained convex QP by a primal active-set method, and the condensed linear
// MPC built on it (used by "mpc_smc" and by the arm part of "aukf_nmpc", predictive.hpp).
//
//   minimise  1/2 x'Hx + f'x   subject to  lb <= x <= ub        (H symmetric positive definite)
//
// Why a solver of our own: the problems are tiny (n <= kMaxQpVars = 50 unknowns, bounds only),
// solved at every control step, must not allocate and must have a bounded cost. A primal
// active-set method on bounds (Nocedal & Wright, "Numerical Optimization", 2nd ed., alg. 16.3
// specialised to bound constraints) terminates finitely at the exact solution (up to rounding),
// needs one Cholesky factorisation of the free block per iteration, and warm-starts from the
// previous step's working set, so that the usual step costs 1-2 factorisations. NLopt would
// allocate per call and return an approximate point; a first-order (projected-gradient) method
// would need a condition-number-dependent number of iterations to reach KKT accuracy.
//
// Method: start from the warm-start point clamped into the box, with the warm-start working
// set (variables held at a bound). Each iteration solves the equality-constrained problem on the
// free variables (H_FF x_F = -(f_F + H_FW x_W)); if that point is feasible it is taken and the
// multipliers of the working set are checked (lambda_i = g_i at a lower bound, -g_i at an upper
// bound, g = Hx + f); the most negative one is released, or the point is optimal when none is
// negative. If the point is infeasible, the longest feasible step is taken towards it and the
// blocking bound joins the working set. Every iterate is feasible and the cost never increases.
//
// Bounded cost: at most `max_iterations` iterations (one Cholesky of at most n x n each);
// status kMaxIterations returns the last (feasible, improved) iterate.
// Failure is data: non-finite data, lb > ub or a non-positive-definite H return a status and
// leave x feasible when the bounds are finite (the caller falls back).
//
// Units: whatever the caller's. Sizes: H n x n, f, lb, ub, x n; n <= kMaxQpVars (checked,
// std::invalid_argument "expected ..."). No allocation. Thread safety: pure functions; a
// workspace belongs to one caller at a time.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>

namespace controllers {

inline constexpr int kMaxMpcHorizon = 25;  ///< prediction steps N
inline constexpr int kMaxMpcStates = 3;    ///< nx of a linear MPC model
inline constexpr int kMaxMpcInputs = 2;    ///< nu of a linear MPC model
inline constexpr int kMaxQpVars = kMaxMpcHorizon * kMaxMpcInputs;

using VecQp = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxQpVars, 1>;
using MatQp = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxQpVars, kMaxQpVars>;

enum class BoxQpStatus {
  kSolved,               ///< KKT conditions hold (tolerances below)
  kMaxIterations,        ///< iteration limit; x is feasible and no worse than the start
  kNotPositiveDefinite,  ///< a Cholesky factorisation failed
  kInvalidInput          ///< non-finite H, f or bounds, or lb > ub
};
std::string to_string(BoxQpStatus status);

/// Working set entry per variable: -1 held at lb, +1 held at ub, 0 free.
using WorkingSet = std::array<std::int8_t, kMaxQpVars>;

struct BoxQpResult {
  BoxQpStatus status = BoxQpStatus::kInvalidInput;
  int iterations = 0;      ///< active-set iterations used
  int factorisations = 0;  ///< Cholesky factorisations done
  bool ok() const {
    return status == BoxQpStatus::kSolved || status == BoxQpStatus::kMaxIterations;
  }
};

/// Scratch of solve_box_qp (fixed capacity, no allocation).
struct BoxQpWorkspace {
  MatQp h_free;
  VecQp rhs, step, gradient;
  std::array<int, kMaxQpVars> free_index{};
  Eigen::LLT<MatQp> llt;
};

/// Solves the QP above. `x` (n) is the warm start on entry (clamped into the box) and the
/// solution on exit; `set` is the warm-start working set on entry (entries not at a valid bound
/// are ignored) and the final one on exit. Stationarity tolerance: |H_FF x_F + ...| solved
/// directly; multipliers accepted when >= -1e-9 (1 + |f|_inf + |H|_inf |x|_inf).
BoxQpResult solve_box_qp(const MatQp& H, const VecQp& f, const VecQp& lb, const VecQp& ub,
                         int max_iterations, VecQp& x, WorkingSet& set, BoxQpWorkspace& ws);

// -------------------------------------------------------------------- condensed linear MPC ---

using VecMpcX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxMpcStates, 1>;
using VecMpcU = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxMpcInputs, 1>;
using MatMpcA =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxMpcStates, kMaxMpcStates>;
using MatMpcB =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxMpcStates, kMaxMpcInputs>;

/// Warm-start memory of one MPC instance (one channel, one rollout).
struct MpcWarmStart {
  VecQp inputs;        ///< U = [u_0; ...; u_{N-1}] of the last solve (nu N)
  WorkingSet set{};    ///< its working set
  bool valid = false;  ///< false: start from U = 0, empty working set
};

/// Linear MPC with box-constrained inputs, condensed to a QP in U:
///   x_{k+1} = A x_k + B u_k,
///   J = sum_{k=1..N} x_k' Q x_k + sum_{k=0..N-1} u_k' R u_k,   Q = diag(q), R = diag(r),
///   lb <= u_k <= ub for every k (the same nu-vector bounds at every step).
/// With X = Phi x0 + Gamma U: J = U'(Gamma'Q Gamma + R)U + 2 x0'Phi'Q Gamma U + const, so the
/// QP has H = Gamma' Qbar Gamma + Rbar (nu N square) and f = F x0, F = Gamma' Qbar Phi.
/// The terminal weight equals the stage weight (no terminal set: stability is not guaranteed by
/// construction; docs/controllers.md). build() costs O(N^2 nu^2 nx) and does not allocate.
class LinearMpc {
 public:
  /// Sizes: A nx x nx, B nx x nu, q nx, r nu (r > 0), 1 <= N <= kMaxMpcHorizon.
  void build(const MatMpcA& A, const MatMpcB& B, const VecMpcX& q, const VecMpcU& r, int N);
  bool built() const { return n_ > 0; }
  int horizon() const { return N_; }
  int num_inputs() const { return nu_; }
  const MatQp& hessian() const { return H_; }
  /// f = F x0 (nu N).
  void linear_term(const VecMpcX& x0, VecQp& f) const;
  /// Solves for x0 with input bounds lb, ub (nu each), warm-started from `warm` (shifted by
  /// one step: u_k <- u_{k+1}, the last input repeated) and updated with the new solution.
  /// On a failed solve `warm` keeps the shifted previous inputs (clamped) as the answer.
  /// The unconstrained minimiser -H^-1 f (factorised once in build()) is tried first: when it
  /// lies inside the bounds it is the solution (KKT with no active bound) and no active-set
  /// iteration is run (result: kSolved, 0 iterations, 0 factorisations).
  BoxQpResult solve(const VecMpcX& x0, const VecMpcU& lb, const VecMpcU& ub, int max_iterations,
                    MpcWarmStart& warm, BoxQpWorkspace& ws) const;

 private:
  int nx_ = 0, nu_ = 0, N_ = 0, n_ = 0;
  MatQp H_;
  Eigen::LLT<MatQp> llt_;  // of H_, for the unconstrained minimiser
  Eigen::Matrix<double, kMaxQpVars, kMaxMpcStates> F_;
};

}  // namespace controllers
