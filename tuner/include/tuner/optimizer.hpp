// Common ask/tell interface of every gain optimizer (PSO, SSA, random search, NLopt, pagmo2).
//
// The split follows pagmo2's problem/algorithm idea with explicit state (STYLE.md, principle
// 3): the optimizer never calls the cost function. The driver asks for a batch of candidates,
// evaluates them (in parallel, elsewhere, e.g. one tbb::parallel_for over the batch), and
// tells the costs back in the same order:
//
//   while (!opt.done()) { opt.ask(&X); evaluate(X, &costs); opt.tell(costs); }
//
// Spaces. Candidates handed out by ask() are in the REAL parameter space (the gains). Inside,
// every optimizer works in the unit box u in [0,1]^d; `to_unit` / `from_unit` map between the
// two, linearly or logarithmically per dimension (Bounds::log_scale).
//
// Costs. Lower is better. A failed candidate may be told as +inf or NaN; NaN is treated as
// +inf everywhere (best never becomes NaN, nothing throws). -inf is accepted as is.
//
// Determinism. All randomness comes from common::Rng streams keyed by (seed, run index,
// iteration, candidate, ...), never from threads or clocks, so the same options give a
// bit-identical sequence of asked candidates. save_state() returns a plain JSON value; a fresh
// optimizer built with the same bounds and options that restore_state()s it continues
// bit-identically. Doubles in the state are stored as their IEEE-754 bit patterns (hex
// strings), so the state survives dump()/parse() exactly, +inf and NaN included.
//
// Thread safety. An optimizer object is driven by one thread at a time (ask, tell, done,
// summary, save_state from the same controlling thread). Different optimizer objects are
// independent. Candidates of one batch may be evaluated concurrently by the caller.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tuner {

namespace detail {
/// Short text of a number for error messages ("0.5", "1e-50", "inf").
inline std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Bounds and the unit-box map.

/// Box of the real parameters. `lower`, `upper`: size d, finite, lower < upper.
/// `log_scale`: empty (all linear) or size d; a log-scaled dimension needs lower > 0 and is
/// searched uniformly in log(x).
struct Bounds {
  Eigen::VectorXd lower;
  Eigen::VectorXd upper;
  std::vector<bool> log_scale;

  int dimension() const { return static_cast<int>(lower.size()); }
  bool is_log(int j) const { return !log_scale.empty() && log_scale[static_cast<size_t>(j)]; }

  /// Names the offending field, its value and the rule.
  bool IsValid(std::string* why) const {
    auto fail = [&](const std::string& msg) {
      if (why) *why = msg;
      return false;
    };
    if (lower.size() == 0) return fail("bounds.lower: must have at least 1 entry, got 0");
    if (upper.size() != lower.size())
      return fail("bounds.upper: expected " + std::to_string(lower.size()) + " entries, got " +
                  std::to_string(upper.size()));
    if (!log_scale.empty() && static_cast<Eigen::Index>(log_scale.size()) != lower.size())
      return fail("bounds.log_scale: expected 0 or " + std::to_string(lower.size()) +
                  " entries, got " + std::to_string(log_scale.size()));
    for (int j = 0; j < dimension(); ++j) {
      const std::string at = "[" + std::to_string(j) + "]";
      if (!std::isfinite(lower[j]) || !std::isfinite(upper[j]))
        return fail("bounds.lower/upper" + at + ": must be finite, got " + detail::fmt(lower[j]) +
                    ", " + detail::fmt(upper[j]));
      if (!(lower[j] < upper[j]))
        return fail("bounds.lower" + at + ": must be < upper" + at + ", got " +
                    detail::fmt(lower[j]) + " >= " + detail::fmt(upper[j]));
      if (is_log(j) && !(lower[j] > 0.0))
        return fail("bounds.lower" + at + ": must be > 0 for a log-scaled dimension, got " +
                    detail::fmt(lower[j]));
    }
    return true;
  }
};

/// Real parameter -> unit box. x: size d. Values outside the bounds are clamped to [0,1].
inline Eigen::VectorXd to_unit(const Bounds& b, const Eigen::VectorXd& x) {
  if (x.size() != b.lower.size())
    throw std::invalid_argument("to_unit: expected " + std::to_string(b.lower.size()) +
                                " entries, got " + std::to_string(x.size()));
  Eigen::VectorXd u(x.size());
  for (int j = 0; j < b.dimension(); ++j) {
    double t;
    if (b.is_log(j)) {
      const double ll = std::log(b.lower[j]);
      t = (std::log(std::max(x[j], b.lower[j])) - ll) / (std::log(b.upper[j]) - ll);
    } else {
      t = (x[j] - b.lower[j]) / (b.upper[j] - b.lower[j]);
    }
    u[j] = std::clamp(t, 0.0, 1.0);
  }
  return u;
}

/// One coordinate of from_unit: u_j (clamped to [0,1]) -> x_j in [lower_j, upper_j].
/// j: 0 <= j < b.dimension(), not checked (the hot path of from_unit_into).
inline double from_unit_coeff(const Bounds& b, int j, double u) {
  const double t = std::clamp(u, 0.0, 1.0);
  // The corners exactly, whatever the rounding of the map.
  if (t == 0.0) return b.lower[j];
  if (t == 1.0) return b.upper[j];
  double v;
  if (b.is_log(j)) {
    const double ll = std::log(b.lower[j]);
    v = std::exp(ll + t * (std::log(b.upper[j]) - ll));
  } else {
    v = b.lower[j] + t * (b.upper[j] - b.lower[j]);
  }
  return std::clamp(v, b.lower[j], b.upper[j]);
}

/// from_unit without allocation: the columns of `u` (d x n) into the columns of `*x` (resized
/// to d x n; must not alias u). Throws std::invalid_argument if u has not d rows.
inline void from_unit_into(const Bounds& b, const Eigen::Ref<const Eigen::MatrixXd>& u,
                           Eigen::MatrixXd* x) {
  if (u.rows() != b.lower.size())
    throw std::invalid_argument("from_unit: expected " + std::to_string(b.lower.size()) +
                                " entries, got " + std::to_string(u.rows()));
  x->resize(u.rows(), u.cols());
  for (Eigen::Index i = 0; i < u.cols(); ++i)
    for (int j = 0; j < b.dimension(); ++j) (*x)(j, i) = from_unit_coeff(b, j, u(j, i));
}

/// Unit box -> real parameter. u: size d, clamped to [0,1] first; the result lies in the box,
/// and u_j = 0 / 1 give lower_j / upper_j exactly.
inline Eigen::VectorXd from_unit(const Bounds& b, const Eigen::VectorXd& u) {
  if (u.size() != b.lower.size())
    throw std::invalid_argument("from_unit: expected " + std::to_string(b.lower.size()) +
                                " entries, got " + std::to_string(u.size()));
  Eigen::VectorXd x(u.size());
  for (int j = 0; j < b.dimension(); ++j) x[j] = from_unit_coeff(b, j, u[j]);
  return x;
}

/// Seed eq. 10: fitness = 1 / (1 + f). Only meaningful for f >= 0 (it is singular at f = -1
/// and reverses the order below it), so NaN is returned for f < 0 or f NaN; +inf gives 0.
inline double seed_fitness(double cost) {
  if (std::isnan(cost) || cost < 0.0) return std::numeric_limits<double>::quiet_NaN();
  return 1.0 / (1.0 + cost);
}

/// The rule for failed candidates: NaN counts as +inf.
inline double sanitize_cost(double c) {
  return std::isnan(c) ? std::numeric_limits<double>::infinity() : c;
}

// ---------------------------------------------------------------------------------------------
// Summary.

struct Summary {
  enum class Termination {
    kFailure,          ///< default: not finished, or an error stopped the run
    kMaxEvaluations,   ///< evaluation budget used up
    kMaxIterations,    ///< iteration limit reached
    kTargetReached,    ///< best cost <= target_cost
    kStagnation,       ///< no improvement over the stagnation window
    kXtolReached,      ///< NLopt: step below xtol
    kFtolReached,      ///< NLopt: change of f below ftol
    kConverged,        ///< NLopt: generic success / every multistart run converged
    kRoundoffLimited,  ///< NLopt: roundoff limited progress
    kUserStop,         ///< request_stop() was called
  };

  std::string algorithm;
  Termination termination = Termination::kFailure;
  bool finished = false;  ///< true once done() has become true
  std::string message;
  std::int64_t evaluations = 0;  ///< candidates told so far
  /// PSO: swarm batches incl. the initial one; SSA: update iterations; random search:
  /// batches; NLopt: evaluations; pagmo2: generations after the initial population.
  int iterations = 0;
  std::int64_t batches = 0;  ///< tell() calls so far
  double wall_time_s = 0.0;  ///< from the first ask() to the last tell(), over resumes
  /// The optimizer itself is single-threaded; these describe how the caller may parallelise.
  /// threads_used stays 1 unless the driver records its evaluator's thread count here.
  int threads_requested = 1;
  int threads_used = 1;
  int max_batch_size = 1;   ///< largest batch ask() returns: candidates evaluable concurrently
  std::string parallelism;  ///< one sentence on how the run may be parallelised
  std::uint64_t seed = 0;
  std::uint64_t run_index = 0;
  Eigen::VectorXd best_x;  ///< real space; empty before the first tell()
  double best_cost = std::numeric_limits<double>::infinity();
  double best_fitness = 0.0;  ///< seed eq. 10 of best_cost (NaN if best_cost < 0)
  /// (evaluations so far, best cost so far) after every told batch.
  std::vector<std::pair<std::int64_t, double>> history;

  nlohmann::json to_json() const;
};

inline std::string_view to_string(Summary::Termination t) {
  using T = Summary::Termination;
  switch (t) {
    case T::kFailure:
      return "FAILURE";
    case T::kMaxEvaluations:
      return "MAX_EVALUATIONS";
    case T::kMaxIterations:
      return "MAX_ITERATIONS";
    case T::kTargetReached:
      return "TARGET_REACHED";
    case T::kStagnation:
      return "STAGNATION";
    case T::kXtolReached:
      return "XTOL_REACHED";
    case T::kFtolReached:
      return "FTOL_REACHED";
    case T::kConverged:
      return "CONVERGED";
    case T::kRoundoffLimited:
      return "ROUNDOFF_LIMITED";
    case T::kUserStop:
      return "USER_STOP";
  }
  return "UNKNOWN";
}

namespace detail {

/// Report number: finite doubles as JSON numbers, others as "inf", "-inf", "nan".
inline nlohmann::json report_number(double v) {
  if (std::isfinite(v)) return v;
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

// Exact state encoding: a double is stored as the 16 hex digits of its bit pattern.
inline std::string bits(double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(u));
  return buf;
}
inline double unbits(const nlohmann::json& j) {
  const std::string s = j.get<std::string>();
  if (s.size() != 16) throw std::invalid_argument("state: bad double encoding '" + s + "'");
  const std::uint64_t u = std::stoull(s, nullptr, 16);
  double v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}
inline nlohmann::json bits(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(bits(v[i]));
  return a;
}
inline Eigen::VectorXd unbits_vector(const nlohmann::json& a) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(a.size()));
  for (size_t i = 0; i < a.size(); ++i) v[static_cast<Eigen::Index>(i)] = unbits(a[i]);
  return v;
}
/// Matrix as an array of columns.
inline nlohmann::json bits(const Eigen::MatrixXd& m) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index c = 0; c < m.cols(); ++c) a.push_back(bits(Eigen::VectorXd(m.col(c))));
  return a;
}
inline Eigen::MatrixXd unbits_matrix(const nlohmann::json& a, Eigen::Index rows) {
  Eigen::MatrixXd m(rows, static_cast<Eigen::Index>(a.size()));
  for (size_t c = 0; c < a.size(); ++c) {
    const Eigen::VectorXd col = unbits_vector(a[c]);
    if (col.size() != rows)
      throw std::invalid_argument("state: matrix column: expected " + std::to_string(rows) +
                                  " entries, got " + std::to_string(col.size()));
    m.col(static_cast<Eigen::Index>(c)) = col;
  }
  return m;
}

/// Book-keeping shared by every optimizer: best point, counts, history, termination.
struct Progress {
  std::int64_t evaluations = 0;
  std::int64_t batches = 0;
  int iterations = 0;
  Eigen::VectorXd best_x;
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<std::pair<std::int64_t, double>> history;
  bool finished = false;
  Summary::Termination termination = Summary::Termination::kFailure;
  std::string message;
  bool stop_requested = false;
  double wall_time_s = 0.0;

  /// Records one told batch: candidates in real space (d x n), costs already sanitised.
  void record(const Eigen::MatrixXd& real_candidates, const Eigen::VectorXd& costs) {
    for (Eigen::Index i = 0; i < costs.size(); ++i) {
      if (best_x.size() == 0 || costs[i] < best_cost) {
        best_cost = costs[i];
        best_x = real_candidates.col(i);
      }
    }
    evaluations += costs.size();
    ++batches;
    history.emplace_back(evaluations, best_cost);
  }

  void finish(Summary::Termination t, std::string msg) {
    if (finished) return;
    finished = true;
    termination = t;
    message = std::move(msg);
  }

  nlohmann::json save() const {
    nlohmann::json h = nlohmann::json::array();
    for (const auto& [e, c] : history) h.push_back({e, bits(c)});
    return {{"evaluations", evaluations},
            {"batches", batches},
            {"iterations", iterations},
            {"best_x", bits(best_x)},
            {"best_cost", bits(best_cost)},
            {"history", h},
            {"finished", finished},
            {"termination", static_cast<int>(termination)},
            {"message", message},
            {"stop_requested", stop_requested},
            {"wall_time_s", bits(wall_time_s)}};
  }
  void restore(const nlohmann::json& j) {
    evaluations = j.at("evaluations").get<std::int64_t>();
    batches = j.at("batches").get<std::int64_t>();
    iterations = j.at("iterations").get<int>();
    best_x = unbits_vector(j.at("best_x"));
    best_cost = unbits(j.at("best_cost"));
    history.clear();
    for (const auto& e : j.at("history"))
      history.emplace_back(e.at(0).get<std::int64_t>(), unbits(e.at(1)));
    finished = j.at("finished").get<bool>();
    termination = static_cast<Summary::Termination>(j.at("termination").get<int>());
    message = j.at("message").get<std::string>();
    stop_requested = j.at("stop_requested").get<bool>();
    wall_time_s = unbits(j.at("wall_time_s"));
  }
};

/// Checks a state header written by Optimizer::state_header().
inline void check_state_field(const nlohmann::json& state, const char* key,
                              const nlohmann::json& expected) {
  if (!state.contains(key))
    throw std::invalid_argument(std::string("restore_state: missing field '") + key + "'");
  if (state.at(key) != expected)
    throw std::invalid_argument(std::string("restore_state: field '") + key + "' expected " +
                                expected.dump() + ", got " + state.at(key).dump());
}

}  // namespace detail

inline nlohmann::json Summary::to_json() const {
  using detail::report_number;
  nlohmann::json h = nlohmann::json::array();
  for (const auto& [e, c] : history)
    h.push_back({{"evaluations", e},
                 {"best_cost", report_number(c)},
                 {"fitness", report_number(seed_fitness(c))}});
  nlohmann::json bx = nlohmann::json::array();
  for (Eigen::Index i = 0; i < best_x.size(); ++i) bx.push_back(report_number(best_x[i]));
  return {{"algorithm", algorithm},
          {"termination", std::string(to_string(termination))},
          {"finished", finished},
          {"message", message},
          {"evaluations", evaluations},
          {"iterations", iterations},
          {"batches", batches},
          {"wall_time_s", wall_time_s},
          {"threads_requested", threads_requested},
          {"threads_used", threads_used},
          {"max_batch_size", max_batch_size},
          {"parallelism", parallelism},
          {"seed", seed},
          {"run_index", run_index},
          {"best_x", bx},
          {"best_cost", report_number(best_cost)},
          {"best_fitness", report_number(best_fitness)},
          {"history", h}};
}

// ---------------------------------------------------------------------------------------------
// The interface.

class Optimizer {
 public:
  /// Throws std::invalid_argument naming the field if `bounds` is invalid.
  explicit Optimizer(Bounds bounds) : bounds_(std::move(bounds)) {
    std::string why;
    if (!bounds_.IsValid(&why)) throw std::invalid_argument(why);
  }
  virtual ~Optimizer() = default;
  Optimizer(const Optimizer&) = delete;
  Optimizer& operator=(const Optimizer&) = delete;

  virtual std::string name() const = 0;
  int dimension() const { return bounds_.dimension(); }
  const Bounds& bounds() const { return bounds_; }

  /// Next batch, d x n, columns = candidates in REAL parameter space (n >= 1). Precondition:
  /// !done(). Calling ask() again before tell() returns the same batch. Throws
  /// std::logic_error if done().
  virtual void ask(Eigen::MatrixXd* candidates) = 0;
  /// Costs of the last asked batch, same order, size n. NaN counts as +inf. Throws
  /// std::logic_error without a pending ask, std::invalid_argument on a size mismatch.
  virtual void tell(const Eigen::VectorXd& costs) = 0;
  /// True once a termination criterion holds (or request_stop() was called).
  virtual bool done() const { return progress_.finished || progress_.stop_requested; }
  /// Asks the run to end: done() becomes true; a pending batch may still be told.
  virtual void request_stop() {
    progress_.stop_requested = true;
    progress_.finish(Summary::Termination::kUserStop, "request_stop() called");
  }
  /// Pruning thresholds of the pending batch (size n, the order of ask()): a promise that any
  /// reported cost >= thresholds(i) for candidate i leaves this optimizer in exactly the state
  /// (and summary) the true cost would, so an evaluator may stop evaluating candidate i once
  /// it knows its cost is at least that (tuner/pruning.hpp). Returns false when the optimizer
  /// makes no such promise (the default: it needs every true cost). Precondition: a pending
  /// ask().
  virtual bool prune_thresholds(Eigen::VectorXd* /*thresholds*/) const { return false; }
  /// Snapshot of the run so far (valid at any time; never throws for a failed run).
  virtual Summary summary() const { return progress_summary(done()); }
  /// Complete run state as a plain value (see the header comment on exactness).
  virtual nlohmann::json save_state() const = 0;
  /// Restores a state saved by an optimizer of the same kind, bounds and options; throws
  /// std::invalid_argument naming the first field that does not match.
  virtual void restore_state(const nlohmann::json& state) = 0;

 protected:
  /// The Summary fields every optimizer shares, from progress_.
  Summary progress_summary(bool finished) const {
    Summary s;
    s.algorithm = name();
    s.termination = progress_.termination;
    s.finished = finished;
    s.message = progress_.message;
    s.evaluations = progress_.evaluations;
    s.iterations = progress_.iterations;
    s.batches = progress_.batches;
    s.wall_time_s = progress_.wall_time_s;
    s.best_x = progress_.best_x;
    s.best_cost = progress_.best_cost;
    s.best_fitness = seed_fitness(progress_.best_cost);
    s.history = progress_.history;
    return s;
  }
  /// Call at the start of ask(): starts the wall clock on the first ask after (re)start.
  void start_clock() {
    if (!clock_running_) {
      clock_start_ = std::chrono::steady_clock::now();
      wall_at_start_ = progress_.wall_time_s;
      clock_running_ = true;
    }
  }
  /// Call in tell(): updates the wall time.
  void stop_clock() {
    if (clock_running_)
      progress_.wall_time_s =
          wall_at_start_ +
          std::chrono::duration<double>(std::chrono::steady_clock::now() - clock_start_).count();
  }
  /// Restores progress_ and resets the clock.
  void restore_progress(const nlohmann::json& j) {
    progress_.restore(j);
    clock_running_ = false;
  }
  /// Throws unless `costs` has `expected` entries; returns the sanitised costs.
  static Eigen::VectorXd checked_costs(const Eigen::VectorXd& costs, Eigen::Index expected) {
    if (costs.size() != expected)
      throw std::invalid_argument("tell: costs: expected " + std::to_string(expected) +
                                  " entries, got " + std::to_string(costs.size()));
    Eigen::VectorXd c(costs.size());
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = sanitize_cost(costs[i]);
    return c;
  }
  /// Header every state starts with; check with check_state_header().
  nlohmann::json state_header(std::uint64_t seed, std::uint64_t run_index) const {
    return {{"algorithm", name()},
            {"dimension", dimension()},
            {"seed", seed},
            {"run_index", run_index},
            {"lower", detail::bits(bounds_.lower)},
            {"upper", detail::bits(bounds_.upper)}};
  }
  void check_state_header(const nlohmann::json& s, std::uint64_t seed,
                          std::uint64_t run_index) const {
    const nlohmann::json h = state_header(seed, run_index);
    for (const auto& [k, v] : h.items()) detail::check_state_field(s, k.c_str(), v);
  }

  /// Termination rules shared by the population optimizers (PSO, SSA), checked after every
  /// completed iteration, in this order: target cost, evaluation budget, iteration limit,
  /// stagnation (no improvement of the best by more than `stagnation_tolerance` for
  /// `stagnation_iterations` iterations; 0 disables). `stagnation_reference` and
  /// `last_improvement` are the optimizer's own run state (saved with it).
  void check_population_termination(std::int64_t budget, double target_cost, int max_iterations,
                                    int stagnation_iterations, double stagnation_tolerance,
                                    double& stagnation_reference, int& last_improvement) {
    using T = Summary::Termination;
    const double best = progress_.best_cost;
    if (best < stagnation_reference - stagnation_tolerance) {
      stagnation_reference = best;
      last_improvement = progress_.iterations;
    }
    if (best <= target_cost) {
      progress_.finish(T::kTargetReached, "best cost " + detail::fmt(best) + " <= target_cost " +
                                              detail::fmt(target_cost));
    } else if (progress_.evaluations >= budget && progress_.iterations < max_iterations) {
      progress_.finish(T::kMaxEvaluations,
                       "used the budget of " + std::to_string(budget) + " evaluations");
    } else if (progress_.iterations >= max_iterations) {
      progress_.finish(T::kMaxIterations,
                       "reached max_iterations = " + std::to_string(max_iterations));
    } else if (stagnation_iterations > 0 &&
               progress_.iterations - last_improvement >= stagnation_iterations) {
      progress_.finish(T::kStagnation, "no improvement > " + detail::fmt(stagnation_tolerance) +
                                           " for " + std::to_string(stagnation_iterations) +
                                           " iterations");
    }
  }

  Bounds bounds_;
  detail::Progress progress_;

 private:
  bool clock_running_ = false;
  std::chrono::steady_clock::time_point clock_start_{};
  double wall_at_start_ = 0.0;
};

/// Batch cost: candidates d x n in real space -> costs (size n, pre-sized by the caller).
using BatchCost = std::function<void(const Eigen::MatrixXd&, Eigen::VectorXd*)>;

/// Drives `opt` to completion: ask, evaluate with `batch_cost`, tell, until done().
/// Throws std::invalid_argument if batch_cost resizes the cost vector.
inline Summary minimize(Optimizer& opt, const BatchCost& batch_cost) {
  Eigen::MatrixXd candidates;
  Eigen::VectorXd costs;
  while (!opt.done()) {
    opt.ask(&candidates);
    costs.setConstant(candidates.cols(), std::numeric_limits<double>::quiet_NaN());
    batch_cost(candidates, &costs);
    if (costs.size() != candidates.cols())
      throw std::invalid_argument("minimize: batch_cost returned " + std::to_string(costs.size()) +
                                  " costs for " + std::to_string(candidates.cols()) +
                                  " candidates");
    opt.tell(costs);
  }
  return opt.summary();
}

}  // namespace tuner
