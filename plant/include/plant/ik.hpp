// Inverse kinematics of the end-effector position (seed eq. 13-14): Newton-Raphson steps with
// the Jacobian pseudo-inverse, damped Levenberg-Marquardt style.
//
// Solves p(q) = target for the end-effector origin in the arm base frame {0}, on the task axes
// (arm_task_axes(): x and y of {0} for a planar arm such as the seed's, whose end effector
// cannot leave its plane; x, y and z for a spatial arm). Each iteration: e = target - p(q),
// dq = J+ e (eq. 14) with J+ = V diag(s / (s^2 + lambda)) U' from the SVD of the task rows of
// J. The damping lambda adapts to the progress (Levenberg-Marquardt): a step that lowers the
// residual is taken and lambda shrinks tenfold, down to 0 (plain Gauss-Newton, quadratic
// convergence near a regular solution); a step that does not is refused and lambda grows
// tenfold. It starts at `damping`^2 when the smallest singular value is below
// `singular_threshold`, else at 0. When lambda can grow no further without the step vanishing,
// the iterate is a local minimum of the distance: converged if within `tolerance`, else the
// solver restarts from `restarts` fixed starting points spread over the joint circle
// (deterministic) and keeps the closest result, reported as unreachable with its residual.
//
// Thread safety: pure function. Allocates (small Eigen temporaries): not for inner loops.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>

#include "plant/model.hpp"

namespace plant {

struct IkOptions {
  int max_iterations = 200;          ///< per start
  double tolerance = 1e-12;          ///< m, on the task-space residual norm
  double damping = 0.05;             ///< m: initial damping sqrt(lambda) at a singular start
  double singular_threshold = 0.02;  ///< m: smallest singular value below which damping starts
  double max_step = 0.5;             ///< rad: largest joint change per iteration
  int restarts = 8;  ///< further fixed starting points tried when the first start stalls
  /// Task axes of {0}; unset: arm_task_axes() of the model.
  std::optional<std::array<bool, 3>> axes;
  /// Returns false and names the field in *why when an option is out of range.
  bool IsValid(std::string* why) const;
};

enum class IkStatus {
  kConverged,      ///< residual <= tolerance
  kUnreachable,    ///< beyond the reach bound, or every start ended at a local minimum above it
  kMaxIterations,  ///< still improving when the iteration limit was hit
};
std::string to_string(IkStatus status);

struct IkResult {
  IkStatus status = IkStatus::kMaxIterations;
  Eigen::VectorXd q;      ///< the closest iterate found (n)
  int iterations = 0;     ///< over every start
  int starts = 0;         ///< starting points used (1 + restarts taken)
  double residual = 0.0;  ///< m, task-space error norm at q
  std::string message;    ///< why it did not converge (residuals in scientific notation)
};

/// target: position in {0} (m); q_initial: starting joint angles (n). Throws
/// std::invalid_argument for wrong sizes or invalid options.
IkResult solve_ik(const Model& model, const Eigen::Vector3d& target,
                  const Eigen::VectorXd& q_initial, const IkOptions& options = {});

/// Upper bound of the distance from the origin of {0} that the end effector can reach (m):
/// the sum of the chain's fixed offsets; +inf with a prismatic joint.
double arm_reach(const Model& model);

/// The position axes of {0} the arm can move its end effector along: the two normal to n when
/// every revolute joint axis is parallel to one axis n of {0} and every prismatic axis normal
/// to it (a planar arm, such as the seed's: every DH alpha_i a multiple of pi gives n = z0 and
/// x, y); x, y and z otherwise.
std::array<bool, 3> arm_task_axes(const Model& model);

}  // namespace plant
