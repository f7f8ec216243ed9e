// Particle swarm optimisation exactly as the seed paper, eq. 6-10 and Table 1.
//
// One iteration = one batch: ask() returns the whole swarm (population columns). Iteration 0
// is the initial swarm; every later batch is produced by one synchronous velocity/position
// update of all particles from the personal bests pb_i and the global best gb known after the
// previous batch (generational PSO, which is what makes the swarm one parallel batch).
//
// Velocity forms (InertiaForm), in the unit box, per dimension, r1, r2 ~ U[0,1):
//   kSeedEq9 (default; seed eq. 6, 9, 7 read literally):
//     v'  = v + c1 r1 (pb - x) + c2 r2 (gb - x)          (eq. 6)
//     v'' = w v'                                        (eq. 9)
//     x  <- x + v''                                     (eq. 7, with the eq. 9 velocity)
//   and v'' is the velocity carried to the next iteration. Eq. 7 must use v'': Fig. 2 and the
//   text say position is "corrected according to the inertia weight"; using the unweighted v'
//   would leave w without any effect on the trajectory, i.e. a PSO with no inertia term and
//   c1 + c2 = 4, which diverges.
//   kStandard (Shi & Eberhart 1998 inertia weight):
//     v' = w v + c1 r1 (pb - x) + c2 r2 (gb - x),  x <- x + v'.
//   Relation: eq. 9 gives v' = w v + (w c1) r1 (pb - x) + (w c2) r2 (gb - x), i.e. the
//   standard form with effective acceleration coefficients w c1, w c2 that shrink together
//   with w (0.9 -> 0.4 gives w (c1 + c2) = 3.6 -> 1.6). That is Clerc & Kennedy's constriction
//   form v' = chi (v + phi ...) with chi = w; it damps the attraction as well as the momentum
//   and converges faster and more greedily than the standard form.
//
// Inertia weight (seed eq. 8): w = w_max - m / m_max (w_max - w_min). The k-th velocity update
// (k = 1..K, K = effective iterations - 1) uses m = k - 1 and m_max = K - 1, so the schedule
// runs exactly from w_max to w_min (Table 1: 0.9 -> 0.4). Effective iterations =
// min(max_iterations, ceil(max_evaluations / population)).
//
// Velocity clamp: |v_j| <= vmax (unit-box units, i.e. a fraction of the range), applied to the
// velocity that moves the particle. Boundary rule (BoundaryRule): clamp x to [0,1] and zero
// that velocity component (default), or reflect x and negate that component.
//
// Fitness: seed eq. 10 (1/(1+f)) is reported beside the raw cost (Summary::best_fitness,
// Summary::to_json history); the search itself minimises the raw cost, which is equivalent
// for f >= 0 and still well defined for any f.
//
// Randomness: initial particle i uses stream (seed, run_index, "init", i); the update that
// produces iteration m for particle i uses stream (seed, run_index, "move", m, i). No RNG
// state is carried, so a restored swarm continues bit-identically.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "tuner/optimizer.hpp"

namespace tuner {

enum class InertiaForm { kSeedEq9, kStandard };
enum class BoundaryRule { kClampZeroVelocity, kReflect };

struct PsoOptions {
  int population = 100;      ///< Table 1. Must be >= 2.
  int max_iterations = 200;  ///< Table 1; batches including the initial swarm. Must be >= 1.
  /// Evaluation budget; 0 = population * max_iterations. The last batch is truncated to fit.
  std::int64_t max_evaluations = 0;
  double c1 = 2.0;     ///< Table 1, cognitive acceleration (seed: usually in (0, 4)).
  double c2 = 2.0;     ///< Table 1, social acceleration.
  double w_max = 0.9;  ///< Table 1 / eq. 8, first inertia weight.
  double w_min = 0.4;  ///< Table 1 / eq. 8, last inertia weight.
  InertiaForm form = InertiaForm::kSeedEq9;
  /// Velocity clamp in unit-box units (fraction of each range per iteration), in (0, 1].
  double vmax = 0.2;
  BoundaryRule boundary = BoundaryRule::kClampZeroVelocity;
  /// Stop once best cost <= target_cost (-inf disables).
  double target_cost = -std::numeric_limits<double>::infinity();
  /// Stop after this many iterations without the best improving by more than
  /// stagnation_tolerance (absolute); 0 disables.
  int stagnation_iterations = 0;
  double stagnation_tolerance = 0.0;
  /// Real-space points injected as particles 0..k-1 of the initial swarm (e.g. the
  /// controller's default gains); clamped into the box. k <= population.
  std::vector<Eigen::VectorXd> initial_points;
  std::uint64_t seed = 0;
  std::uint64_t run_index = 0;  ///< independent repetitions with the same seed
  /// Offer the particles' personal bests as pruning thresholds (prune_thresholds()): a
  /// candidate is only compared with its own personal best, so the run is identical either
  /// way; pruning just skips work that cannot change it.
  bool prune = true;

  bool IsValid(std::string* why) const;
};

/// Seed eq. 8 with m in [0, m_max]; m_max <= 0 gives w_max.
double inertia_weight(int m, int m_max, double w_max, double w_min);

/// One particle's new (unclamped) velocity; all vectors size d, unit box.
/// kSeedEq9: w (v + c1 r1 (pb - x) + c2 r2 (gb - x))  (seed eq. 6 then eq. 9);
/// kStandard: w v + c1 r1 (pb - x) + c2 r2 (gb - x).
Eigen::VectorXd pso_velocity(InertiaForm form, double w, double c1, double c2,
                             const Eigen::VectorXd& r1, const Eigen::VectorXd& r2,
                             const Eigen::VectorXd& v, const Eigen::VectorXd& x,
                             const Eigen::VectorXd& pb, const Eigen::VectorXd& gb);

class PsoOptimizer final : public Optimizer {
 public:
  /// Throws std::invalid_argument (naming the field) for invalid bounds or options.
  PsoOptimizer(Bounds bounds, PsoOptions options);

  std::string name() const override { return "PSO"; }
  void ask(Eigen::MatrixXd* candidates) override;
  void tell(const Eigen::VectorXd& costs) override;
  /// The personal best cost of each pending candidate's particle (+inf before its first cost).
  bool prune_thresholds(Eigen::VectorXd* thresholds) const override;
  Summary summary() const override;
  nlohmann::json save_state() const override;
  void restore_state(const nlohmann::json& state) override;

  const PsoOptions& options() const { return options_; }
  /// Committed swarm, unit box, d x population.
  const Eigen::MatrixXd& positions() const { return x_; }
  const Eigen::MatrixXd& velocities() const { return v_; }
  const Eigen::MatrixXd& personal_best_positions() const { return pb_x_; }
  const Eigen::VectorXd& personal_best_costs() const { return pb_cost_; }
  /// Inertia weight used by the update that produces iteration `iteration` (>= 1).
  double inertia_for_iteration(int iteration) const;
  /// Iterations the schedule of eq. 8 is spread over.
  int effective_iterations() const { return effective_iterations_; }

 private:
  std::int64_t budget() const;
  void compute_pending();
  void check_termination();

  PsoOptions options_;
  int effective_iterations_ = 0;
  Eigen::MatrixXd x_, v_;    // committed positions / velocities, d x n
  Eigen::MatrixXd pb_x_;     // personal best positions
  Eigen::VectorXd pb_cost_;  // personal best costs
  int gbest_ = 0;            // index of the best personal best
  double stagnation_reference_ = std::numeric_limits<double>::infinity();
  int last_improvement_ = 0;
  // Pending batch (between ask and tell); recomputed from the committed state, never saved.
  bool pending_ = false;
  Eigen::MatrixXd pending_x_, pending_v_;
  Eigen::MatrixXd pending_real_;  // pending_x_ in real space, d x pending_count_
  Eigen::Index pending_count_ = 0;
};

}  // namespace tuner
