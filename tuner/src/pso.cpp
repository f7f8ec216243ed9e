#include "tuner/pso.hpp"
#include "common/validation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/random.hpp"

namespace tuner {
namespace {

// Stream tags (arbitrary constants, part of the determinism contract).
constexpr std::uint64_t kTagPso = 0x50534fULL;  // "PSO"
constexpr std::uint64_t kTagInit = 1;
constexpr std::uint64_t kTagMove = 2;

using common::fail;

// The options that shape the trajectory; a state only restores into identical ones.
nlohmann::json fingerprint(const PsoOptions& o) {
  return {{"population", o.population},
          {"max_iterations", o.max_iterations},
          {"max_evaluations", o.max_evaluations},
          {"c1", detail::bits(o.c1)},
          {"c2", detail::bits(o.c2)},
          {"w_max", detail::bits(o.w_max)},
          {"w_min", detail::bits(o.w_min)},
          {"form", static_cast<int>(o.form)},
          {"vmax", detail::bits(o.vmax)},
          {"boundary", static_cast<int>(o.boundary)}};
}

// One coordinate of the velocity update (unit box); pso_velocity() and the swarm update share
// it, so the equations live here only.
inline double velocity_coeff(InertiaForm form, double w, double c1, double c2, double r1, double r2,
                             double v, double x, double pb, double gb) {
  const double attraction = c1 * r1 * (pb - x) + c2 * r2 * (gb - x);
  // Seed eq. 6: v(m+1) = v(m) + c1 rand1 (pb - x) + c2 rand2 (gb - x);
  // seed eq. 9: v(m+1)' = w v(m+1).
  if (form == InertiaForm::kSeedEq9) return w * (v + attraction);
  // Shi & Eberhart (1998): v(m+1) = w v(m) + c1 rand1 (pb - x) + c2 rand2 (gb - x).
  return w * v + attraction;
}

}  // namespace

bool PsoOptions::IsValid(std::string* why) const {
  using detail::fmt;
  if (population < 2)
    return fail(why, "population: must be >= 2, got " + std::to_string(population));
  if (max_iterations < 1)
    return fail(why, "max_iterations: must be >= 1, got " + std::to_string(max_iterations));
  if (max_evaluations < 0)
    return fail(why, "max_evaluations: must be >= 0 (0 = population * max_iterations), got " +
                         std::to_string(max_evaluations));
  if (!(c1 >= 0.0 && std::isfinite(c1)))
    return fail(why, "c1: must be finite and >= 0, got " + fmt(c1));
  if (!(c2 >= 0.0 && std::isfinite(c2)))
    return fail(why, "c2: must be finite and >= 0, got " + fmt(c2));
  if (!(w_max >= 0.0 && w_max < 1.5))
    return fail(why, "w_max: must be in [0, 1.5), got " + fmt(w_max));
  if (!(w_min >= 0.0 && w_min <= w_max))
    return fail(why, "w_min: must be in [0, w_max = " + fmt(w_max) + "], got " + fmt(w_min));
  if (!(vmax > 0.0 && vmax <= 1.0))
    return fail(why, "vmax: must be in (0, 1] (unit-box units), got " + fmt(vmax));
  if (std::isnan(target_cost)) return fail(why, "target_cost: must not be NaN, got nan");
  if (stagnation_iterations < 0)
    return fail(why, "stagnation_iterations: must be >= 0 (0 disables), got " +
                         std::to_string(stagnation_iterations));
  if (!(stagnation_tolerance >= 0.0))
    return fail(why, "stagnation_tolerance: must be >= 0, got " + fmt(stagnation_tolerance));
  if (static_cast<int>(initial_points.size()) > population)
    return fail(why,
                "initial_points: must have at most population = " + std::to_string(population) +
                    " points, got " + std::to_string(initial_points.size()));
  return true;
}

// Seed eq. 8: w = w_max - m / m_max * (w_max - w_min).
double inertia_weight(int m, int m_max, double w_max, double w_min) {
  if (m_max <= 0) return w_max;
  const double t = std::clamp(static_cast<double>(m) / static_cast<double>(m_max), 0.0, 1.0);
  return w_max - t * (w_max - w_min);
}

Eigen::VectorXd pso_velocity(InertiaForm form, double w, double c1, double c2,
                             const Eigen::VectorXd& r1, const Eigen::VectorXd& r2,
                             const Eigen::VectorXd& v, const Eigen::VectorXd& x,
                             const Eigen::VectorXd& pb, const Eigen::VectorXd& gb) {
  Eigen::VectorXd out(v.size());
  for (Eigen::Index j = 0; j < v.size(); ++j)
    out[j] = velocity_coeff(form, w, c1, c2, r1[j], r2[j], v[j], x[j], pb[j], gb[j]);
  return out;
}

PsoOptimizer::PsoOptimizer(Bounds bounds, PsoOptions options)
    : Optimizer(std::move(bounds)), options_(std::move(options)) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument(why);
  const int d = dimension();
  const int n = options_.population;
  for (size_t k = 0; k < options_.initial_points.size(); ++k)
    if (options_.initial_points[k].size() != d)
      throw std::invalid_argument("initial_points[" + std::to_string(k) + "]: expected " +
                                  std::to_string(d) + " entries, got " +
                                  std::to_string(options_.initial_points[k].size()));

  const std::int64_t iters_by_budget = (budget() + n - 1) / n;
  effective_iterations_ =
      static_cast<int>(std::min<std::int64_t>(options_.max_iterations, iters_by_budget));

  x_.resize(d, n);
  v_.resize(d, n);
  for (int i = 0; i < n; ++i) {
    common::Rng rng(common::stream_key(
        {options_.seed, options_.run_index, kTagPso, kTagInit, static_cast<std::uint64_t>(i)}));
    for (int j = 0; j < d; ++j) x_(j, i) = rng.uniform();
    for (int j = 0; j < d; ++j) v_(j, i) = rng.uniform(-options_.vmax, options_.vmax);
    if (i < static_cast<int>(options_.initial_points.size()))
      x_.col(i) = to_unit(bounds_, options_.initial_points[static_cast<size_t>(i)]);
  }
  pb_x_ = x_;
  pb_cost_ = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
}

std::int64_t PsoOptimizer::budget() const {
  const std::int64_t full =
      static_cast<std::int64_t>(options_.population) * options_.max_iterations;
  return options_.max_evaluations > 0 ? std::min(options_.max_evaluations, full) : full;
}

double PsoOptimizer::inertia_for_iteration(int iteration) const {
  // Update k = iteration (k >= 1) uses m = k - 1, m_max = K - 1, K = effective_iterations-1.
  return inertia_weight(iteration - 1, effective_iterations_ - 2, options_.w_max, options_.w_min);
}

void PsoOptimizer::compute_pending() {
  const int d = dimension();
  const int n = options_.population;
  pending_count_ = std::min<std::int64_t>(n, budget() - progress_.evaluations);
  pending_x_ = x_;
  pending_v_ = v_;
  const int m = progress_.iterations;  // iteration being produced; 0 = the initial swarm
  if (m > 0) {
    // In place, no temporaries: this loop is the optimizer's whole per-evaluation cost.
    const double w = inertia_for_iteration(m);
    const double vmax = options_.vmax;
    const bool reflect = options_.boundary == BoundaryRule::kReflect;
    const double* gb = pb_x_.col(gbest_).data();
    for (Eigen::Index i = 0; i < pending_count_; ++i) {
      common::Rng rng(
          common::stream_key({options_.seed, options_.run_index, kTagPso, kTagMove,
                              static_cast<std::uint64_t>(m), static_cast<std::uint64_t>(i)}));
      const double* x = x_.col(i).data();
      const double* v = v_.col(i).data();
      const double* pb = pb_x_.col(i).data();
      double* x_new = pending_x_.col(i).data();
      double* v_new = pending_v_.col(i).data();
      for (int j = 0; j < d; ++j) {
        const double r1 = rng.uniform();
        const double r2 = rng.uniform();
        // Velocity clamp, then seed eq. 7: x(m+1) = x(m) + v(m+1) (the velocity after eq. 9).
        double vj = std::clamp(velocity_coeff(options_.form, w, options_.c1, options_.c2, r1, r2,
                                              v[j], x[j], pb[j], gb[j]),
                               -vmax, vmax);
        double xj = x[j] + vj;
        if (xj < 0.0 || xj > 1.0) {
          if (reflect) {
            xj = xj < 0.0 ? -xj : 2.0 - xj;
            vj = -vj;
            xj = std::clamp(xj, 0.0, 1.0);
          } else {
            xj = std::clamp(xj, 0.0, 1.0);
            vj = 0.0;
          }
        }
        x_new[j] = xj;
        v_new[j] = vj;
      }
    }
  }
  from_unit_into(bounds_, pending_x_.leftCols(pending_count_), &pending_real_);
  pending_ = true;
}

void PsoOptimizer::ask(Eigen::MatrixXd* candidates) {
  if (done()) throw std::logic_error("PSO: ask() called after done()");
  start_clock();
  if (!pending_) compute_pending();
  *candidates = pending_real_;
}

void PsoOptimizer::tell(const Eigen::VectorXd& costs_in) {
  if (!pending_) throw std::logic_error("PSO: tell() without a pending ask()");
  const Eigen::VectorXd costs = checked_costs(costs_in, pending_count_);
  for (Eigen::Index i = 0; i < pending_count_; ++i) {
    x_.col(i) = pending_x_.col(i);
    v_.col(i) = pending_v_.col(i);
    if (costs[i] < pb_cost_[i]) {
      pb_cost_[i] = costs[i];
      pb_x_.col(i) = x_.col(i);
    }
  }
  for (int i = 0; i < options_.population; ++i)
    if (pb_cost_[i] < pb_cost_[gbest_]) gbest_ = i;
  pending_ = false;
  progress_.record(pending_real_, costs);
  ++progress_.iterations;
  stop_clock();
  check_termination();
}

bool PsoOptimizer::prune_thresholds(Eigen::VectorXd* thresholds) const {
  if (!options_.prune || !pending_) return false;
  // tell() replaces pb_cost_[i] only when costs[i] < pb_cost_[i]; the global best and the
  // progress record only ever take the least personal best; so a cost >= pb_cost_[i] has
  // exactly the effect of any other cost >= pb_cost_[i].
  *thresholds = pb_cost_.head(pending_count_);
  return true;
}

void PsoOptimizer::check_termination() {
  check_population_termination(budget(), options_.target_cost, options_.max_iterations,
                               options_.stagnation_iterations, options_.stagnation_tolerance,
                               stagnation_reference_, last_improvement_);
}

Summary PsoOptimizer::summary() const {
  Summary s = Optimizer::summary();
  s.seed = options_.seed;
  s.run_index = options_.run_index;
  s.max_batch_size = options_.population;
  s.parallelism = "each ask() returns the whole swarm (" + std::to_string(options_.population) +
                  " independent candidates): evaluate them in parallel";
  return s;
}

nlohmann::json PsoOptimizer::save_state() const {
  nlohmann::json s = state_header(options_.seed, options_.run_index);
  s["options"] = fingerprint(options_);
  s["progress"] = progress_.save();
  s["x"] = detail::bits(x_);
  s["v"] = detail::bits(v_);
  s["pb_x"] = detail::bits(pb_x_);
  s["pb_cost"] = detail::bits(pb_cost_);
  s["gbest"] = gbest_;
  s["stagnation_reference"] = detail::bits(stagnation_reference_);
  s["last_improvement"] = last_improvement_;
  return s;
}

void PsoOptimizer::restore_state(const nlohmann::json& s) {
  check_state_header(s, options_.seed, options_.run_index);
  detail::check_state_field(s, "options", fingerprint(options_));
  const int d = dimension();
  x_ = detail::unbits_matrix(s.at("x"), d);
  v_ = detail::unbits_matrix(s.at("v"), d);
  pb_x_ = detail::unbits_matrix(s.at("pb_x"), d);
  pb_cost_ = detail::unbits_vector(s.at("pb_cost"));
  if (x_.cols() != options_.population || v_.cols() != options_.population ||
      pb_x_.cols() != options_.population || pb_cost_.size() != options_.population)
    throw std::invalid_argument("restore_state: swarm size does not match population");
  gbest_ = s.at("gbest").get<int>();
  stagnation_reference_ = detail::unbits(s.at("stagnation_reference"));
  last_improvement_ = s.at("last_improvement").get<int>();
  restore_progress(s.at("progress"));
  pending_ = false;
}

}  // namespace tuner
