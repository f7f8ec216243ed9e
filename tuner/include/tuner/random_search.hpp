// Uniform random search in the unit box: the floor every optimizer must beat.
//
// Candidate k (0-based, counted over the whole run) is u_k ~ U[0,1)^d from the stream
// (seed, run_index, k) and mapped to the real box with from_unit (so log-scaled dimensions are
// sampled log-uniformly). The sequence of candidates therefore does not depend on batch_size.
// With an initial point (the controller's defaults, as every optimizer of a job gets), candidate
// 0 is that point instead, so the search never ends worse than the defaults it started from
// (under the draws it evaluated them with).
// One iteration = one batch of batch_size candidates (the last one truncated to the budget).
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "tuner/optimizer.hpp"

namespace tuner {

struct RandomSearchOptions {
  int batch_size = 100;                  ///< candidates per ask(), >= 1
  std::int64_t max_evaluations = 20000;  ///< budget (same as PSO's 100 x 200), >= 1
  double target_cost = -std::numeric_limits<double>::infinity();  ///< -inf disables
  std::uint64_t seed = 0;
  std::uint64_t run_index = 0;
  /// Evaluated first, as candidate 0 (empty: none). Must lie in the bounds' dimension.
  Eigen::VectorXd initial_point;
  /// Offer the best cost so far as every candidate's pruning threshold (prune_thresholds()):
  /// only a candidate below it changes the search (its best, history and termination).
  bool prune = true;

  bool IsValid(std::string* why) const;
};

class RandomSearch final : public Optimizer {
 public:
  RandomSearch(Bounds bounds, RandomSearchOptions options);

  std::string name() const override { return "RANDOM_SEARCH"; }
  void ask(Eigen::MatrixXd* candidates) override;
  void tell(const Eigen::VectorXd& costs) override;
  bool prune_thresholds(Eigen::VectorXd* thresholds) const override;
  Summary summary() const override;
  nlohmann::json save_state() const override;
  void restore_state(const nlohmann::json& state) override;

  const RandomSearchOptions& options() const { return options_; }

 private:
  RandomSearchOptions options_;
  bool pending_ = false;
  Eigen::MatrixXd pending_x_;  // real space
};

}  // namespace tuner
