#include "plant/ik.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "plant/kinematics.hpp"

namespace plant {

bool IkOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (max_iterations < 1)
    return fail("max_iterations: must be >= 1, got " + std::to_string(max_iterations));
  if (!(tolerance > 0)) return fail("tolerance: must be > 0, got " + std::to_string(tolerance));
  if (!(damping >= 0)) return fail("damping: must be >= 0, got " + std::to_string(damping));
  if (!(singular_threshold > 0))
    return fail("singular_threshold: must be > 0, got " + std::to_string(singular_threshold));
  if (!(max_step > 0)) return fail("max_step: must be > 0, got " + std::to_string(max_step));
  if (restarts < 0) return fail("restarts: must be >= 0, got " + std::to_string(restarts));
  if (axes && !(*axes)[0] && !(*axes)[1] && !(*axes)[2])
    return fail("axes: at least one task axis must be selected");
  return true;
}

std::string to_string(IkStatus s) {
  switch (s) {
    case IkStatus::kConverged:
      return "converged";
    case IkStatus::kUnreachable:
      return "unreachable";
    case IkStatus::kMaxIterations:
      return "max_iterations";
  }
  return "unknown";
}

double arm_reach(const Model& model) {
  double r = 0.0;
  for (int i = 0; i < model.num_links(); ++i) {
    const Link& l = model.link(i);
    if (l.type == JointType::prismatic) return std::numeric_limits<double>::infinity();
    r += l.origin.translation().norm() + std::hypot(l.a, l.d) + l.after.translation().norm();
  }
  return r;
}

std::array<bool, 3> arm_task_axes(const Model& model) {
  // The joint axes in {0} at q = 0 (the Jacobian's angular rows, or its linear rows for a
  // prismatic joint). Revolute axes that stay parallel to one direction n and sliding axes
  // normal to it move the end effector in a plane normal to n, whatever q.
  const int n = model.num_links();
  const Eigen::MatrixXd J = arm_jacobian(model, Eigen::VectorXd::Zero(n));
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (int i = 0; i < n && normal.isZero(); ++i)
    if (model.link(i).type == JointType::revolute) normal = J.block<3, 1>(3, i);
  if (normal.isZero()) return {true, true, true};
  constexpr double kTol = 1e-12;
  for (int i = 0; i < n; ++i) {
    const bool prismatic = model.link(i).type == JointType::prismatic;
    const Eigen::Vector3d a = prismatic ? J.block<3, 1>(0, i) : J.block<3, 1>(3, i);
    const bool in_plane =
        prismatic ? std::abs(a.dot(normal)) < kTol : a.cross(normal).norm() < kTol;
    if (!in_plane) return {true, true, true};
  }
  // A plane of {0}'s axes drops the normal axis; any other plane keeps all three.
  for (int k = 0; k < 3; ++k) {
    if (std::abs(std::abs(normal(k)) - 1.0) < kTol) {
      std::array<bool, 3> axes{true, true, true};
      axes[static_cast<size_t>(k)] = false;
      return axes;
    }
  }
  return {true, true, true};
}

namespace {

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

// One Levenberg-Marquardt descent from `q` (see the header comment). Returns the status of
// this start: converged, a local minimum above the tolerance (unreachable), or out of
// iterations.
IkStatus descend(const Model& model, const Eigen::Vector3d& target, const std::array<int, 3>& rows,
                 int m, const IkOptions& opt, Eigen::VectorXd* q, double* residual,
                 int* iterations) {
  const int n = model.num_links();
  auto error = [&](const Eigen::VectorXd& x, Eigen::VectorXd& e) {
    const Eigen::Vector3d p = end_effector_pose_arm(model, x).translation();
    e.resize(m);
    for (int k = 0; k < m; ++k)
      e(k) = target(rows[static_cast<size_t>(k)]) - p(rows[static_cast<size_t>(k)]);
  };
  Eigen::VectorXd e, e_trial;
  error(*q, e);
  *residual = e.norm();
  double lambda = -1.0;  // set from the first Jacobian
  Eigen::MatrixXd J(m, n);
  for (int it = 0; it < opt.max_iterations; ++it) {
    if (*residual <= opt.tolerance) return IkStatus::kConverged;
    const Eigen::MatrixXd J6 = arm_jacobian(model, *q);
    for (int k = 0; k < m; ++k) J.row(k) = J6.row(rows[static_cast<size_t>(k)]);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::VectorXd sv = svd.singularValues();
    const double smax = sv.size() > 0 ? sv(0) : 0.0;
    const double smin = sv.size() > 0 ? sv(sv.size() - 1) : 0.0;
    if (lambda < 0) lambda = smin < opt.singular_threshold ? opt.damping * opt.damping : 0.0;
    const Eigen::VectorXd Ue = svd.matrixU().transpose() * e;
    // Steps with growing damping until one lowers the residual, or none can.
    for (;;) {
      Eigen::VectorXd s_inv(sv.size());
      for (Eigen::Index k = 0; k < sv.size(); ++k)  // directions J cannot move along: none
        s_inv(k) = sv(k) > 1e-14 * smax ? sv(k) / (sv(k) * sv(k) + lambda) : 0.0;
      Eigen::VectorXd dq = svd.matrixV() * (s_inv.asDiagonal() * Ue);
      const double step = dq.cwiseAbs().maxCoeff();
      if (step > opt.max_step) dq *= opt.max_step / step;
      const Eigen::VectorXd trial = *q + dq;
      error(trial, e_trial);
      const double r = e_trial.norm();
      if (r < *residual) {
        *q = trial;
        e = e_trial;
        *residual = r;
        lambda = lambda < 1e-30 ? 0.0 : lambda / 10.0;
        break;
      }
      // Not lower: damp harder. Once the step is below rounding of q, or the damping dwarfs
      // the Jacobian, no step lowers it: a local minimum of the distance.
      if (step <= 1e-15 * (1.0 + q->cwiseAbs().maxCoeff()) ||
          lambda > 1e12 * (smax * smax + 1e-300))
        return *residual <= opt.tolerance ? IkStatus::kConverged : IkStatus::kUnreachable;
      lambda = lambda == 0.0 ? 1e-12 * (smax * smax + 1e-300) : lambda * 10.0;
    }
    *iterations += 1;
  }
  return *residual <= opt.tolerance ? IkStatus::kConverged : IkStatus::kMaxIterations;
}

}  // namespace

IkResult solve_ik(const Model& model, const Eigen::Vector3d& target,
                  const Eigen::VectorXd& q_initial, const IkOptions& opt) {
  const int n = model.num_links();
  check_size("solve_ik: q_initial", q_initial.size(), n);
  if (!target.allFinite() || !q_initial.allFinite())
    throw std::invalid_argument("solve_ik: the target and the start must be finite");
  std::string why;
  if (!opt.IsValid(&why)) throw std::invalid_argument("solve_ik: " + why);
  const std::array<bool, 3> axes = opt.axes ? *opt.axes : arm_task_axes(model);
  std::array<int, 3> rows{};
  int m = 0;
  for (int k = 0; k < 3; ++k)
    if (axes[static_cast<size_t>(k)]) rows[static_cast<size_t>(m++)] = k;

  IkResult res;
  res.q = q_initial;
  {
    const Eigen::Vector3d p = end_effector_pose_arm(model, q_initial).translation();
    double r2 = 0.0;
    for (int k = 0; k < m; ++k)
      r2 += std::pow(target(rows[static_cast<size_t>(k)]) - p(rows[static_cast<size_t>(k)]), 2);
    res.residual = std::sqrt(r2);
  }
  if (target.norm() > arm_reach(model) + 1e-12) {
    res.status = IkStatus::kUnreachable;
    res.message = "target is " + sci(target.norm()) + " m from the arm base, beyond its reach of " +
                  sci(arm_reach(model)) + " m";
    return res;
  }
  // The given start, then fixed starts spread over the joint circle (a Weyl sequence per
  // joint), keeping the closest result.
  static constexpr double kIrrational[8] = {0.41421356237, 0.73205080757, 0.23606797750,
                                            0.64575131106, 0.31662479036, 0.60555127546,
                                            0.12310562562, 0.35889894354};  // frac(sqrt(prime))
  IkStatus best_status = IkStatus::kMaxIterations;
  double best = std::numeric_limits<double>::infinity();
  for (int start = 0; start <= opt.restarts; ++start) {
    Eigen::VectorXd q = q_initial;
    if (start > 0)
      for (int j = 0; j < n; ++j) {
        const double u = std::fmod(0.5 + start * kIrrational[j % 8] + 0.1 * (j / 8), 1.0);
        q(j) = -M_PI + 2.0 * M_PI * u;
      }
    double residual = 0.0;
    const IkStatus st = descend(model, target, rows, m, opt, &q, &residual, &res.iterations);
    res.starts = start + 1;
    if (residual < best) {
      best = residual;
      best_status = st;
      res.q = q;
      res.residual = residual;
    }
    if (st == IkStatus::kConverged) break;
  }
  res.status = best_status;
  if (res.status == IkStatus::kUnreachable)
    res.message = "the closest point found is " + sci(res.residual) +
                  " m from the target (a local minimum of the distance, from " +
                  std::to_string(res.starts) + " starting points): the target is not reachable";
  else if (res.status == IkStatus::kMaxIterations)
    res.message = "no convergence after " + std::to_string(opt.max_iterations) +
                  " iterations from each of " + std::to_string(res.starts) +
                  " starting points (residual " + sci(res.residual) + " m)";
  return res;
}

}  // namespace plant
