#include "tuner/pagmo_optimizer.hpp"

#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/algorithms/xnes.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/s11n.hpp>
#include <pagmo/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <variant>

#include "common/random.hpp"
#include "common/validation.hpp"

namespace tuner {
namespace {

using common::fail;
using pagmo::vector_double;

constexpr std::uint64_t kTagPagmo = 0x50474d4fULL;  // "PGMO"
constexpr std::uint64_t kTagInit = 1;
constexpr std::uint64_t kTagAlgorithmSeed = 2;
constexpr std::uint64_t kTagPopulationSeed = 3;
constexpr double kBig = std::numeric_limits<double>::max();

using Algo = std::variant<pagmo::cmaes, pagmo::xnes, pagmo::sade, pagmo::pso_gen>;

// What pagmo sees of a cost: +-DBL_MAX for +-inf and NaN (NaN counts as +inf), so it only ever
// compares finite values.
double to_pagmo(double c) {
  if (std::isnan(c) || c == std::numeric_limits<double>::infinity()) return kBig;
  if (c == -std::numeric_limits<double>::infinity()) return -kBig;
  return c;
}

// Bitwise identity of a decision vector: the cache key, and its 64-bit FNV-1a in the call log.
std::string key_of(const vector_double& x) {
  return std::string(reinterpret_cast<const char*>(x.data()), x.size() * sizeof(double));
}
std::uint64_t hash_of(const vector_double& x) {
  std::uint64_t h = 14695981039346656037ull;
  const auto* p = reinterpret_cast<const unsigned char*>(x.data());
  for (size_t i = 0; i < x.size() * sizeof(double); ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

// --- base64 (RFC 4648, with padding) for the binary archive and the call log in the state ---
constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64(const std::string& in) {
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t v = (static_cast<unsigned char>(in[i]) << 16) |
                            (static_cast<unsigned char>(in[i + 1]) << 8) |
                            static_cast<unsigned char>(in[i + 2]);
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += kB64[(v >> 6) & 63];
    out += kB64[v & 63];
  }
  if (i < in.size()) {
    std::uint32_t v = static_cast<unsigned char>(in[i]) << 16;
    if (i + 1 < in.size()) v |= static_cast<unsigned char>(in[i + 1]) << 8;
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < in.size() ? kB64[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string unbase64(const std::string& in) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  if (in.size() % 4 != 0) throw std::invalid_argument("restore_state: bad base64 length");
  std::string out;
  out.reserve(in.size() / 4 * 3);
  for (size_t i = 0; i < in.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = in[i + static_cast<size_t>(k)];
      if (c == '=' && i + 4 == in.size() && k >= 2) {
        v[k] = 0;
        ++pad;
      } else if ((v[k] = value(c)) < 0 || pad > 0) {
        throw std::invalid_argument("restore_state: bad base64 text");
      }
    }
    const std::uint32_t w =
        (static_cast<std::uint32_t>(v[0]) << 18) | (static_cast<std::uint32_t>(v[1]) << 12) |
        (static_cast<std::uint32_t>(v[2]) << 6) | static_cast<std::uint32_t>(v[3]);
    out += static_cast<char>((w >> 16) & 255);
    if (pad < 2) out += static_cast<char>((w >> 8) & 255);
    if (pad < 1) out += static_cast<char>(w & 255);
  }
  return out;
}

// --- the bridge problem ----------------------------------------------------------------------

// Answers one evolve pass's fitness calls: first from the call log (PAGMO_PSO: every call of the
// completed generations, in order), then from this generation's cache; any other x is recorded
// (once, in call order) and answered with a placeholder worse than every cost.
struct Oracle {
  const std::vector<std::pair<std::uint64_t, double>>* log = nullptr;
  const std::unordered_map<std::string, double>* cache = nullptr;
  std::size_t calls = 0;
  std::vector<std::pair<std::uint64_t, double>> fresh;  // answered calls beyond the log
  std::vector<vector_double> missed;
  std::unordered_set<std::string> missed_keys;

  double answer(const vector_double& x) {
    const std::size_t k = calls++;
    if (log != nullptr && k < log->size()) {
      const auto& [h, f] = (*log)[k];
      if (h != hash_of(x))
        throw std::runtime_error("PAGMO_PSO: replay diverged at fitness call " + std::to_string(k) +
                                 " (the state belongs to another build of pagmo)");
      return f;
    }
    std::string key = key_of(x);
    if (auto it = cache->find(key); it != cache->end()) {
      fresh.emplace_back(hash_of(x), it->second);
      return it->second;
    }
    if (missed_keys.insert(std::move(key)).second) missed.push_back(x);
    return kBig;
  }
};

// pagmo user-defined problem: the unit box, fitness from the Oracle (0 without one: the trial
// generation at construction).
struct BridgeProblem {
  Oracle* oracle = nullptr;
  unsigned dim = 1;
  vector_double fitness(const vector_double& x) const {
    return {oracle != nullptr ? oracle->answer(x) : 0.0};
  }
  std::pair<vector_double, vector_double> get_bounds() const {
    return {vector_double(dim, 0.0), vector_double(dim, 1.0)};
  }
  std::string get_name() const { return "tuner ask/tell bridge"; }
};

// The algorithm with our fixed settings: tolerance exits off (the budget, `iterations` and
// target_cost end a run), memory on, samples clamped to the box (CMA-ES, xNES).
Algo make_algo(const PagmoOptions& o, unsigned gen, unsigned seed) {
  switch (o.algorithm) {
    case PagmoAlgorithm::kCmaes:
      return pagmo::cmaes(gen, -1, -1, -1, -1, o.sigma0, /*ftol=*/0.0, /*xtol=*/0.0,
                          /*memory=*/true, /*force_bounds=*/true, seed);
    case PagmoAlgorithm::kXnes:
      return pagmo::xnes(gen, -1, -1, -1, o.sigma0, /*ftol=*/0.0, /*xtol=*/0.0, /*memory=*/true,
                         /*force_bounds=*/true, seed);
    case PagmoAlgorithm::kSade:
      return pagmo::sade(gen, /*variant=*/2u, /*variant_adptv=*/1u, /*ftol=*/0.0, /*xtol=*/0.0,
                         /*memory=*/true, seed);
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  return pagmo::pso_gen(gen, o.omega, o.eta1, o.eta2, o.max_vel, static_cast<unsigned>(o.variant),
                        static_cast<unsigned>(o.neighb_type), static_cast<unsigned>(o.neighb_param),
                        /*memory=*/false, seed);
}

std::string archive(const Algo& a) {
  std::ostringstream os(std::ios::binary);
  {
    boost::archive::binary_oarchive oa(os);
    std::visit([&](const auto& alg) { oa << alg; }, a);
  }
  return base64(os.str());
}

template <typename T>
Algo unarchive_as(const std::string& bytes) {
  T alg;
  std::istringstream is(bytes, std::ios::binary);
  boost::archive::binary_iarchive ia(is);
  ia >> alg;
  return alg;
}

Algo unarchive(PagmoAlgorithm a, const std::string& text) {
  const std::string bytes = unbase64(text);
  try {
    switch (a) {
      case PagmoAlgorithm::kCmaes:
        return unarchive_as<pagmo::cmaes>(bytes);
      case PagmoAlgorithm::kXnes:
        return unarchive_as<pagmo::xnes>(bytes);
      case PagmoAlgorithm::kSade:
        return unarchive_as<pagmo::sade>(bytes);
      case PagmoAlgorithm::kPsoGen:
        break;
    }
    return unarchive_as<pagmo::pso_gen>(bytes);
  } catch (const boost::archive::archive_exception& e) {
    throw std::invalid_argument(std::string("restore_state: field 'pagmo_algorithm': ") + e.what());
  }
}

// The text after pagmo_throw's "what: " (its message without file and function).
std::string pagmo_message(const std::string& what) {
  const size_t at = what.find("what: ");
  std::string m = at == std::string::npos ? what : what.substr(at + 6);
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  return m;
}

// The options that shape the trajectory; a state only restores into identical ones.
nlohmann::json fingerprint(const PagmoOptions& o) {
  return {{"algorithm", to_string(o.algorithm)}, {"population", o.population},
          {"max_iterations", o.max_iterations},  {"max_evaluations", o.max_evaluations},
          {"sigma0", detail::bits(o.sigma0)},    {"omega", detail::bits(o.omega)},
          {"eta1", detail::bits(o.eta1)},        {"eta2", detail::bits(o.eta2)},
          {"max_vel", detail::bits(o.max_vel)},  {"variant", o.variant},
          {"neighb_type", o.neighb_type},        {"neighb_param", o.neighb_param}};
}

std::string display_name(PagmoAlgorithm a) {
  switch (a) {
    case PagmoAlgorithm::kCmaes:
      return "CMA-ES";
    case PagmoAlgorithm::kXnes:
      return "xNES";
    case PagmoAlgorithm::kSade:
      return "SADE";
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  return "generational PSO";
}

}  // namespace

std::string to_string(PagmoAlgorithm a) {
  switch (a) {
    case PagmoAlgorithm::kCmaes:
      return "cmaes";
    case PagmoAlgorithm::kXnes:
      return "xnes";
    case PagmoAlgorithm::kSade:
      return "sade";
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  return "pagmo_pso";
}

int PagmoOptions::min_population(PagmoAlgorithm a) {
  switch (a) {
    case PagmoAlgorithm::kCmaes:
      return 5;
    case PagmoAlgorithm::kXnes:
      return 4;
    case PagmoAlgorithm::kSade:
      return 7;
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  return 2;
}

int PagmoOptions::default_population(PagmoAlgorithm a) {
  return a == PagmoAlgorithm::kPsoGen ? 30 : 20;
}

bool PagmoOptions::IsValid(std::string* why) const {
  using detail::fmt;
  const int min_pop = min_population(algorithm);
  if (population < min_pop)
    return fail(why, "population: must be >= " + std::to_string(min_pop) + " (pagmo's " +
                         display_name(algorithm) + " needs at least " + std::to_string(min_pop) +
                         " individuals), got " + std::to_string(population));
  if (max_iterations < 0)
    return fail(why, "max_iterations: must be >= 0 (0 = as many as the budget allows), got " +
                         std::to_string(max_iterations));
  if (max_evaluations < population)
    return fail(why, "population: must be <= the budget of " + std::to_string(max_evaluations) +
                         " evaluations (the initial population is the first batch), got " +
                         std::to_string(population));
  if (std::isnan(target_cost)) return fail(why, "target_cost: must not be NaN, got nan");
  if (algorithm == PagmoAlgorithm::kCmaes || algorithm == PagmoAlgorithm::kXnes) {
    if (!(sigma0 > 0.0 && sigma0 <= 1.0))
      return fail(why, "sigma0: must be in (0, 1] (unit-box units), got " + fmt(sigma0));
  }
  if (algorithm == PagmoAlgorithm::kPsoGen) {
    if (!(omega >= 0.0 && omega <= 1.0))
      return fail(why, "omega: must be in [0, 1], got " + fmt(omega));
    if (!(eta1 >= 0.0 && eta1 <= 4.0))
      return fail(why, "eta1: must be in [0, 4], got " + fmt(eta1));
    if (!(eta2 >= 0.0 && eta2 <= 4.0))
      return fail(why, "eta2: must be in [0, 4], got " + fmt(eta2));
    if (!(max_vel > 0.0 && max_vel <= 1.0))
      return fail(why, "max_vel: must be in (0, 1] (fraction of each range), got " + fmt(max_vel));
    if (variant < 1 || variant > 6)
      return fail(why, "variant: must be an integer in [1, 6], got " + std::to_string(variant));
    if (neighb_type < 1 || neighb_type > 4)
      return fail(why,
                  "neighb_type: must be 1 (gbest), 2 (lbest), 3 (von Neumann) or 4 (adaptive "
                  "random), got " +
                      std::to_string(neighb_type));
    if (neighb_param < 1)
      return fail(why, "neighb_param: must be >= 1, got " + std::to_string(neighb_param));
    if (neighb_type == 2 && (neighb_param < 2 || neighb_param / 2 >= population))
      return fail(why,
                  "neighb_param: the lbest ring needs 2 <= neighb_param and neighb_param / 2 < "
                  "population = " +
                      std::to_string(population) + ", got " + std::to_string(neighb_param));
  }
  return true;
}

// ---------------------------------------------------------------------------------------------

struct PagmoOptimizer::Impl {
  struct Pass {
    bool complete = false;
    std::vector<vector_double> missed;
    std::vector<std::pair<std::uint64_t, double>> fresh;
    Eigen::MatrixXd x;  // the evolved population
    Eigen::VectorXd f;
    std::optional<Algo> alg;  // the evolved algorithm (incremental mode)
  };

  PagmoOptions o;
  int d = 0;
  bool replay = false;  // PAGMO_PSO: replay the whole run (see the header comment)
  unsigned alg_seed = 0, pop_seed = 0;
  std::optional<Algo> base;   // CMA-ES / xNES / SADE: the algorithm at the generation start
  Eigen::MatrixXd pop_x;      // base population (unit box): generation start / initial
  Eigen::VectorXd pop_f;      // its pagmo fitness values
  Eigen::MatrixXd evolved_x;  // replay: the population after the last completed generation
  Eigen::VectorXd evolved_f;  //
  std::vector<std::pair<std::uint64_t, double>> log;  // replay: calls of completed generations
  std::unordered_map<std::string, double> cache;      // this generation's evaluations
  std::vector<std::pair<vector_double, double>> cache_order;  // the same, in insertion order
  int generations = 0;
  bool initial_told = false;
  bool pending = false;
  Eigen::MatrixXd pending_u;  // unit box, d x m

  pagmo::population make_population(Oracle* oracle, const Eigen::MatrixXd& x,
                                    const Eigen::VectorXd& f) const {
    pagmo::population pop{pagmo::problem{BridgeProblem{oracle, static_cast<unsigned>(d)}}, 0u,
                          pop_seed};
    vector_double xi(static_cast<size_t>(d));
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      for (int j = 0; j < d; ++j) xi[static_cast<size_t>(j)] = x(j, i);
      pop.push_back(xi, {f[i]});
    }
    return pop;
  }

  // One generation (incremental) or the whole run up to generation G + 1 (replay), answered
  // from the log and the cache.
  Pass run_pass() const {
    Oracle oracle;
    oracle.log = replay ? &log : nullptr;
    oracle.cache = &cache;
    Algo alg = replay ? make_algo(o, static_cast<unsigned>(generations) + 1u, alg_seed) : *base;
    const pagmo::population pop = make_population(&oracle, pop_x, pop_f);
    const pagmo::population out = std::visit([&](const auto& a) { return a.evolve(pop); }, alg);
    if (replay && oracle.calls < log.size())
      throw std::runtime_error("PAGMO_PSO: replay diverged: " + std::to_string(oracle.calls) +
                               " fitness calls, the log has " + std::to_string(log.size()));
    Pass p;
    p.complete = oracle.missed.empty();
    p.missed = std::move(oracle.missed);
    p.fresh = std::move(oracle.fresh);
    const auto& xs = out.get_x();
    const auto& fs = out.get_f();
    p.x.resize(d, static_cast<Eigen::Index>(xs.size()));
    p.f.resize(static_cast<Eigen::Index>(fs.size()));
    for (size_t i = 0; i < xs.size(); ++i) {
      for (int j = 0; j < d; ++j)
        p.x(j, static_cast<Eigen::Index>(i)) = xs[i][static_cast<size_t>(j)];
      p.f[static_cast<Eigen::Index>(i)] = fs[i][0];
    }
    if (!replay) p.alg = std::move(alg);
    return p;
  }

  void commit(Pass& p) {
    if (replay) {
      log.insert(log.end(), p.fresh.begin(), p.fresh.end());
      evolved_x = p.x;
      evolved_f = p.f;
    } else {
      base = std::move(p.alg);
      pop_x = p.x;
      pop_f = p.f;
    }
    cache.clear();
    cache_order.clear();
    ++generations;
  }

  void add_to_cache(const vector_double& x, double f) {
    if (cache.emplace(key_of(x), f).second) cache_order.emplace_back(x, f);
  }
};

PagmoOptimizer::PagmoOptimizer(Bounds bounds, PagmoOptions options)
    : Optimizer(std::move(bounds)), options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument(why);
  const int d = dimension();
  const int n = options_.population;
  if (options_.initial_point.size() != 0 && options_.initial_point.size() != d)
    throw std::invalid_argument("initial_point: expected " + std::to_string(d) + " values, got " +
                                std::to_string(options_.initial_point.size()));
  Impl& s = *impl_;
  s.o = options_;
  s.d = d;
  s.replay = options_.algorithm == PagmoAlgorithm::kPsoGen;
  const std::uint64_t tag = static_cast<std::uint64_t>(options_.algorithm);
  // pagmo seeds are 32-bit: the high half of the stream key.
  s.alg_seed = static_cast<unsigned>(
      common::stream_key({options_.seed, options_.run_index, kTagPagmo, tag, kTagAlgorithmSeed}) >>
      32);
  s.pop_seed = static_cast<unsigned>(
      common::stream_key({options_.seed, options_.run_index, kTagPagmo, tag, kTagPopulationSeed}) >>
      32);
  // The initial population: the initial point, then uniform draws.
  s.pending_u.resize(d, n);
  for (int i = 0; i < n; ++i) {
    common::Rng rng(common::stream_key({options_.seed, options_.run_index, kTagPagmo, tag, kTagInit,
                                        static_cast<std::uint64_t>(i)}));
    for (int j = 0; j < d; ++j) s.pending_u(j, i) = rng.uniform();
  }
  if (options_.initial_point.size() == d)
    s.pending_u.col(0) =
        to_unit(bounds_, options_.initial_point.cwiseMax(bounds_.lower).cwiseMin(bounds_.upper));
  s.pending = true;
  if (!s.replay) s.base = make_algo(options_, 1u, s.alg_seed);
  // What pagmo itself rejects shows now (validation), not in the first generation: one trial
  // generation on the initial positions with a constant problem.
  try {
    const Algo trial = make_algo(options_, 1u, s.alg_seed);
    const pagmo::population pop = s.make_population(nullptr, s.pending_u, Eigen::VectorXd::Zero(n));
    (void)std::visit([&](const auto& a) { return a.evolve(pop); }, trial);
  } catch (const std::exception& e) {
    throw std::invalid_argument("population: pagmo's " + display_name(options_.algorithm) +
                                " rejects a population of " + std::to_string(n) + " in " +
                                std::to_string(d) + " dimensions: " + pagmo_message(e.what()));
  }
}

PagmoOptimizer::~PagmoOptimizer() = default;

std::string PagmoOptimizer::name() const {
  switch (options_.algorithm) {
    case PagmoAlgorithm::kCmaes:
      return "PAGMO_CMAES";
    case PagmoAlgorithm::kXnes:
      return "PAGMO_XNES";
    case PagmoAlgorithm::kSade:
      return "PAGMO_SADE";
    case PagmoAlgorithm::kPsoGen:
      break;
  }
  return "PAGMO_PSO";
}

unsigned PagmoOptimizer::algorithm_seed() const {
  return impl_->alg_seed;
}

Eigen::MatrixXd PagmoOptimizer::population_x() const {
  if (!impl_->initial_told) return Eigen::MatrixXd(dimension(), 0);
  return impl_->replay ? impl_->evolved_x : impl_->pop_x;
}

Eigen::VectorXd PagmoOptimizer::population_f() const {
  if (!impl_->initial_told) return Eigen::VectorXd(0);
  return impl_->replay ? impl_->evolved_f : impl_->pop_f;
}

void PagmoOptimizer::ask(Eigen::MatrixXd* candidates) {
  if (done()) throw std::logic_error(name() + ": ask() called after done()");
  if (!impl_->pending) throw std::logic_error(name() + ": no batch to ask (the run has ended)");
  start_clock();
  from_unit_into(bounds_, impl_->pending_u, candidates);
}

void PagmoOptimizer::tell(const Eigen::VectorXd& costs_in) {
  Impl& s = *impl_;
  if (!s.pending) throw std::logic_error(name() + ": tell() without a pending ask()");
  const Eigen::VectorXd costs = checked_costs(costs_in, s.pending_u.cols());
  Eigen::MatrixXd real;
  from_unit_into(bounds_, s.pending_u, &real);
  progress_.record(real, costs);
  s.pending = false;
  std::optional<Impl::Pass> unfinished;
  if (!s.initial_told) {
    s.pop_x = s.pending_u;
    s.pop_f.resize(costs.size());
    for (Eigen::Index i = 0; i < costs.size(); ++i) s.pop_f[i] = to_pagmo(costs[i]);
    s.evolved_x = s.pop_x;
    s.evolved_f = s.pop_f;
    s.initial_told = true;
  } else {
    vector_double xi(static_cast<size_t>(dimension()));
    for (Eigen::Index i = 0; i < costs.size(); ++i) {
      for (int j = 0; j < dimension(); ++j) xi[static_cast<size_t>(j)] = s.pending_u(j, i);
      s.add_to_cache(xi, to_pagmo(costs[i]));
    }
    Impl::Pass p = s.run_pass();
    if (p.complete) {
      s.commit(p);
      progress_.iterations = s.generations;
    } else {
      unfinished = std::move(p);  // the algorithm drew more after using a result: ask for them
    }
  }
  stop_clock();
  if (progress_.best_cost <= options_.target_cost)
    progress_.finish(Summary::Termination::kTargetReached,
                     "best cost " + detail::fmt(progress_.best_cost) + " <= target_cost " +
                         detail::fmt(options_.target_cost));
  if (progress_.finished) return;
  using T = Summary::Termination;
  if (!unfinished) {
    if (options_.max_iterations > 0 && s.generations >= options_.max_iterations) {
      progress_.finish(T::kMaxIterations,
                       "reached iterations = " + std::to_string(options_.max_iterations));
      return;
    }
    unfinished = s.run_pass();
    if (unfinished->complete) {
      progress_.finish(T::kConverged, "pagmo's " + display_name(options_.algorithm) +
                                          " ended generation " + std::to_string(s.generations + 1) +
                                          " without asking for an evaluation");
      return;
    }
  }
  const std::int64_t remaining = options_.max_evaluations - progress_.evaluations;
  const auto need = static_cast<std::int64_t>(unfinished->missed.size());
  if (need > remaining) {
    progress_.finish(
        T::kMaxEvaluations,
        remaining == 0
            ? "used the budget of " + std::to_string(options_.max_evaluations) + " evaluations"
            : "budget spent: generation " + std::to_string(s.generations + 1) + " needs " +
                  std::to_string(need) + " evaluations, " + std::to_string(remaining) + " of the " +
                  std::to_string(options_.max_evaluations) + " remain");
    return;
  }
  s.pending_u.resize(dimension(), need);
  for (Eigen::Index i = 0; i < need; ++i)
    for (int j = 0; j < dimension(); ++j)
      s.pending_u(j, i) = unfinished->missed[static_cast<size_t>(i)][static_cast<size_t>(j)];
  s.pending = true;
}

Summary PagmoOptimizer::summary() const {
  Summary s = Optimizer::summary();
  s.seed = options_.seed;
  s.run_index = options_.run_index;
  s.max_batch_size = options_.population;
  s.parallelism = "each generation is one batch of up to " + std::to_string(options_.population) +
                  " independent candidates: evaluate them in parallel";
  return s;
}

nlohmann::json PagmoOptimizer::save_state() const {
  const Impl& s = *impl_;
  nlohmann::json j = state_header(options_.seed, options_.run_index);
  j["options"] = fingerprint(options_);
  j["progress"] = progress_.save();
  j["generations"] = s.generations;
  j["initial_told"] = s.initial_told;
  j["population"] = {{"x", detail::bits(s.pop_x)}, {"f", detail::bits(s.pop_f)}};
  if (s.replay) {
    j["evolved"] = {{"x", detail::bits(s.evolved_x)}, {"f", detail::bits(s.evolved_f)}};
    // 16 bytes per fitness call: the key's hash and the answer, little-endian raw, base64.
    std::string raw(s.log.size() * 16, '\0');
    for (size_t k = 0; k < s.log.size(); ++k) {
      std::memcpy(&raw[k * 16], &s.log[k].first, 8);
      std::memcpy(&raw[k * 16 + 8], &s.log[k].second, 8);
    }
    j["log_calls"] = s.log.size();
    j["log"] = base64(raw);
  } else {
    j["pagmo_algorithm"] = archive(*s.base);
  }
  nlohmann::json cache = nlohmann::json::array();
  for (const auto& [x, f] : s.cache_order)
    cache.push_back({detail::bits(Eigen::Map<const Eigen::VectorXd>(
                                      x.data(), static_cast<Eigen::Index>(x.size()))
                                      .eval()),
                     detail::bits(f)});
  j["cache"] = cache;
  j["pending"] = s.pending ? detail::bits(s.pending_u) : nlohmann::json();
  return j;
}

void PagmoOptimizer::restore_state(const nlohmann::json& j) {
  check_state_header(j, options_.seed, options_.run_index);
  detail::check_state_field(j, "options", fingerprint(options_));
  const int d = dimension();
  Impl s;
  s.o = impl_->o;
  s.d = d;
  s.replay = impl_->replay;
  s.alg_seed = impl_->alg_seed;
  s.pop_seed = impl_->pop_seed;
  s.generations = j.at("generations").get<int>();
  s.initial_told = j.at("initial_told").get<bool>();
  s.pop_x = detail::unbits_matrix(j.at("population").at("x"), d);
  s.pop_f = detail::unbits_vector(j.at("population").at("f"));
  const Eigen::Index n = s.initial_told ? options_.population : 0;
  if (s.pop_x.cols() != n || s.pop_f.size() != n)
    throw std::invalid_argument("restore_state: field 'population': expected " + std::to_string(n) +
                                " individuals");
  if (s.replay) {
    s.evolved_x = detail::unbits_matrix(j.at("evolved").at("x"), d);
    s.evolved_f = detail::unbits_vector(j.at("evolved").at("f"));
    const std::string raw = unbase64(j.at("log").get<std::string>());
    const auto calls = j.at("log_calls").get<std::size_t>();
    if (raw.size() != calls * 16)
      throw std::invalid_argument("restore_state: field 'log': expected " + std::to_string(calls) +
                                  " calls");
    s.log.resize(calls);
    for (size_t k = 0; k < calls; ++k) {
      std::memcpy(&s.log[k].first, &raw[k * 16], 8);
      std::memcpy(&s.log[k].second, &raw[k * 16 + 8], 8);
    }
  } else {
    s.base = unarchive(options_.algorithm, j.at("pagmo_algorithm").get<std::string>());
  }
  for (const auto& e : j.at("cache")) {
    const Eigen::VectorXd x = detail::unbits_vector(e.at(0));
    if (x.size() != d) throw std::invalid_argument("restore_state: field 'cache': bad entry");
    s.add_to_cache(vector_double(x.data(), x.data() + d), detail::unbits(e.at(1)));
  }
  s.pending = !j.at("pending").is_null();
  if (s.pending) s.pending_u = detail::unbits_matrix(j.at("pending"), d);
  restore_progress(j.at("progress"));
  *impl_ = std::move(s);
}

}  // namespace tuner
