#include "tuner/random_search.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/random.hpp"

namespace tuner {
namespace {
constexpr std::uint64_t kTagRandom = 0x524e44ULL;  // "RND"
}  // namespace

bool RandomSearchOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (batch_size < 1) return fail("batch_size: must be >= 1, got " + std::to_string(batch_size));
  if (max_evaluations < 1)
    return fail("max_evaluations: must be >= 1, got " + std::to_string(max_evaluations));
  if (std::isnan(target_cost)) return fail("target_cost: must not be NaN, got nan");
  return true;
}

RandomSearch::RandomSearch(Bounds bounds, RandomSearchOptions options)
    : Optimizer(std::move(bounds)), options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument(why);
  if (options_.initial_point.size() != 0 && options_.initial_point.size() != dimension())
    throw std::invalid_argument("initial_point: expected " + std::to_string(dimension()) +
                                " values, got " + std::to_string(options_.initial_point.size()));
}

void RandomSearch::ask(Eigen::MatrixXd* candidates) {
  if (done()) throw std::logic_error("RANDOM_SEARCH: ask() called after done()");
  start_clock();
  if (!pending_) {
    const int d = dimension();
    const std::int64_t first = progress_.evaluations;
    const Eigen::Index n =
        std::min<std::int64_t>(options_.batch_size, options_.max_evaluations - first);
    pending_x_.resize(d, n);
    Eigen::VectorXd u(d);
    for (Eigen::Index i = 0; i < n; ++i) {
      common::Rng rng(common::stream_key(
          {options_.seed, options_.run_index, kTagRandom, static_cast<std::uint64_t>(first + i)}));
      for (int j = 0; j < d; ++j) u[j] = rng.uniform();
      pending_x_.col(i) = from_unit(bounds_, u);
      if (first + i == 0 && options_.initial_point.size() == d)
        pending_x_.col(i) = options_.initial_point.cwiseMax(bounds_.lower).cwiseMin(bounds_.upper);
    }
    pending_ = true;
  }
  *candidates = pending_x_;
}

void RandomSearch::tell(const Eigen::VectorXd& costs_in) {
  if (!pending_) throw std::logic_error("RANDOM_SEARCH: tell() without a pending ask()");
  const Eigen::VectorXd costs = checked_costs(costs_in, pending_x_.cols());
  progress_.record(pending_x_, costs);
  ++progress_.iterations;
  pending_ = false;
  stop_clock();
  if (progress_.best_cost <= options_.target_cost)
    progress_.finish(Summary::Termination::kTargetReached,
                     "best cost " + detail::fmt(progress_.best_cost) + " <= target_cost " +
                         detail::fmt(options_.target_cost));
  else if (progress_.evaluations >= options_.max_evaluations)
    progress_.finish(
        Summary::Termination::kMaxEvaluations,
        "used the budget of " + std::to_string(options_.max_evaluations) + " evaluations");
}

bool RandomSearch::prune_thresholds(Eigen::VectorXd* thresholds) const {
  if (!options_.prune || !pending_) return false;
  // tell() changes the best (and so the history and the target test) only for a cost below
  // the best so far (strict <, whichever candidate of the batch comes first), so any cost >=
  // the best before the batch has the effect of any other such cost. Before the first finite
  // cost there is no threshold.
  const double t = progress_.best_x.size() > 0 && std::isfinite(progress_.best_cost)
                       ? progress_.best_cost
                       : std::numeric_limits<double>::infinity();
  *thresholds = Eigen::VectorXd::Constant(pending_x_.cols(), t);
  return true;
}

Summary RandomSearch::summary() const {
  Summary s = Optimizer::summary();
  s.seed = options_.seed;
  s.run_index = options_.run_index;
  s.max_batch_size = options_.batch_size;
  s.parallelism = "each ask() returns " + std::to_string(options_.batch_size) +
                  " independent candidates: evaluate them in parallel";
  return s;
}

nlohmann::json RandomSearch::save_state() const {
  nlohmann::json s = state_header(options_.seed, options_.run_index);
  s["progress"] = progress_.save();
  return s;
}

void RandomSearch::restore_state(const nlohmann::json& s) {
  check_state_header(s, options_.seed, options_.run_index);
  restore_progress(s.at("progress"));
  pending_ = false;
}

}  // namespace tuner
