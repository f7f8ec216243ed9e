#include "tuner/pruning.hpp"

#include <algorithm>
#include <cmath>

#include "tuner/metrics.hpp"

namespace tuner {
namespace {

double sum_of_squares(std::span<const double> e) {
  double s = 0.0;
  for (double v : e) s += v * v;
  return s;
}

bool starts_with(const std::string& s, std::string_view prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

}  // namespace

double scenario_cost_lower_bound(const ObjectiveSpec& o, const Metrics& lower,
                                 std::span<const double> reference, double duration) {
  const double J = objective_value(o, lower, reference, duration, true);
  return std::isfinite(J) ? std::min(J, o.failure_penalty) : o.failure_penalty;
}

MetricBoundAccumulator::MetricBoundAccumulator(const plant::Model& model, int total_samples,
                                               double total_duration,
                                               const ObjectiveSpec* objective)
    : model_(model), total_samples_(total_samples), total_duration_(total_duration) {
  if (objective != nullptr) {
    groups_ = Groups{false, false, false, false, false, false};
    for (const ObjectiveTerm& term : objective->terms) {
      const std::string& m = term.metric;
      groups_.joint |= starts_with(m, "joint_");
      groups_.ee |= starts_with(m, "ee_");
      groups_.wheel |= m == "wheel_rmse";
      groups_.base |= starts_with(m, "base_");
      groups_.path |= m == "lateral_rmse" || m == "along_track_rmse";
      groups_.torque |= m == "effort" || m == "peak_torque" || m == "saturation_fraction" ||
                        m == "chattering" || m == "reversal_fraction";
    }
    groups_.torque |= objective->chattering.weight > 0.0 || objective->saturation.weight > 0.0 ||
                      objective->reversal.weight > 0.0;
  }
}

void MetricBoundAccumulator::reset() {
  done_ = 0;
  sums_ = Sums{};
  bounds_ = Metrics{};
}

const Metrics& MetricBoundAccumulator::update(const Trace& tr) {
  const int N = tr.samples;
  if (N < done_) reset();
  if (N < 2 || total_samples_ < N || !(total_duration_ > 0.0)) {
    bounds_ = Metrics{};
    return bounds_;
  }
  if (N == done_) return bounds_;
  const auto n = static_cast<std::size_t>(N);
  const std::span<const double> t_all = tr.time();
  const double t0 = t_all.front();
  // New samples [lo, N); new intervals [i - 1, i] for i in [first, N), as the chunk of samples
  // [first - 1, N) (at least two samples).
  const auto lo = static_cast<std::size_t>(done_);
  const std::size_t first = std::max<std::size_t>(lo, 1);
  const std::size_t c0 = first - 1, cn = n - c0;
  const std::span<const double> t = t_all.subspan(c0, cn);
  const double tc = t.front();
  auto chunk = [&](const double* row) { return std::span<const double>(row + c0, cn); };
  auto pointwise = [&](const double* row) { return std::span<const double>(row + lo, n - lo); };
  // Integrals of the chunk; itae's weight is t - t0 of the whole trace:
  // int (t - t0)|e| = int (t - tc)|e| + (tc - t0) int |e|.
  auto add_integrals = [&](std::span<const double> e, double& ia, double& is, double& ita) {
    const double a = iae(t, e);
    ia += a;
    is += ise(t, e);
    ita += itae(t, e) + (tc - t0) * a;
  };
  const int arm0 = model_.arm_v_offset(), nv = tr.nv, n_arm = model_.num_links();
  if (n_arm > 0) {
    if (groups_.joint) {
      for (int c = arm0; c < nv; ++c) {
        const auto e = tr.row(tr.error, c);
        sums_.joint_sq += sum_of_squares(e.subspan(lo, n - lo));
        add_integrals(e.subspan(c0, cn), sums_.joint_iae, sums_.joint_ise, sums_.joint_itae);
      }
    }
    if (groups_.ee) {
      sums_.ee_sq += sum_of_squares(pointwise(tr.ee_error.data()));
      add_integrals(chunk(tr.ee_error.data()), sums_.ee_iae, sums_.ee_ise, sums_.ee_itae);
    }
  }
  if (!model_.fixed_base()) {
    if (groups_.wheel) {
      sums_.wheel_sq += sum_of_squares(tr.row(tr.error, 0).subspan(lo, n - lo)) +
                        sum_of_squares(tr.row(tr.error, 1).subspan(lo, n - lo));
    }
    if (groups_.base) {
      sums_.base_sq += sum_of_squares(pointwise(tr.base_error.data()));
      add_integrals(chunk(tr.base_error.data()), sums_.base_iae, sums_.base_ise, sums_.base_itae);
    }
    if (groups_.path) {
      auto new_part = [&](std::span<const double> r) { return r.subspan(lo, n - lo); };
      const PathErrors pe =
          path_errors(new_part({tr.q.data(), n}), new_part({tr.q.data() + tr.q.cols(), n}),
                      new_part(tr.row(tr.base_ref, 0)), new_part(tr.row(tr.base_ref, 1)),
                      new_part(tr.row(tr.base_ref, 2)));
      sums_.lateral_sq += sum_of_squares(pe.lateral);
      sums_.along_sq += sum_of_squares(pe.along_track);
    }
  }
  if (groups_.torque) {
    const double span = t.back() - t.front();
    for (int c = 0; c < nv; ++c) {
      const auto ta = tr.row(tr.tau_applied, c).subspan(c0, cn);
      const auto tcmd = tr.row(tr.tau_cmd, c);
      sums_.effort += control_effort(t, ta);
      sums_.peak = std::max(sums_.peak, max_abs(tcmd.subspan(lo, n - lo)));
      const double limit = model_.torque_limits()(c);
      if (std::isfinite(limit))
        sums_.saturated[static_cast<std::size_t>(c)] +=
            saturation_fraction(t, tcmd.subspan(c0, cn), limit) * span;
      sums_.variation += chattering(t, ta) * span;
      // Reversals at samples k whose increment d_k = tau_{k+1} - tau_k is new: k >= lo - 1.
      // (the interior samples of the span from k0 - 1 are k0 .. n - 2).
      const std::size_t k0 = std::max<std::size_t>(lo, 2) - 1;
      if (k0 + 1 < n)
        sums_.reversals[static_cast<std::size_t>(c)] += static_cast<double>(reversal_count(
            tr.row(tr.tau_applied, c).subspan(k0 - 1, n - k0 + 1), reversal_deadband(limit)));
    }
  }
  done_ = N;

  const double Nt = total_samples_;
  Metrics& m = bounds_;
  m = Metrics{};
  if (n_arm > 0 && groups_.joint) {
    m.joint_rmse = std::sqrt(sums_.joint_sq / Nt / n_arm);
    m.joint_iae = sums_.joint_iae;
    m.joint_ise = sums_.joint_ise;
    m.joint_itae = sums_.joint_itae;
  }
  if (n_arm > 0 && groups_.ee) {
    m.ee_rmse = std::sqrt(sums_.ee_sq / Nt);
    m.ee_iae = sums_.ee_iae;
    m.ee_ise = sums_.ee_ise;
    m.ee_itae = sums_.ee_itae;
  }
  if (!model_.fixed_base()) {
    if (groups_.wheel) m.wheel_rmse = std::sqrt(0.5 * sums_.wheel_sq / Nt);
    if (groups_.base) {
      m.base_rmse = std::sqrt(sums_.base_sq / Nt);
      m.base_iae = sums_.base_iae;
      m.base_ise = sums_.base_ise;
      m.base_itae = sums_.base_itae;
    }
    if (groups_.path) {
      m.lateral_rmse = std::sqrt(sums_.lateral_sq / Nt);
      m.along_track_rmse = std::sqrt(sums_.along_sq / Nt);
    }
  }
  if (groups_.torque) {
    m.effort = sums_.effort;
    m.peak_torque = sums_.peak;
    for (int c = 0; c < nv; ++c)
      m.saturation_fraction = std::max(
          m.saturation_fraction, sums_.saturated[static_cast<std::size_t>(c)] / total_duration_);
    m.chattering = sums_.variation / total_duration_;
    if (total_samples_ >= 3)
      for (int c = 0; c < nv; ++c)
        m.reversal_fraction =
            std::max(m.reversal_fraction, sums_.reversals[static_cast<std::size_t>(c)] /
                                              static_cast<double>(total_samples_ - 2));
  }
  m.duration = t_all.back() - t0;
  return m;
}

Metrics metric_lower_bounds(const Trace& prefix, int total_samples, double total_duration,
                            const plant::Model& model) {
  MetricBoundAccumulator all(model, total_samples, total_duration);
  return all.update(prefix);  // one chunk: the whole prefix
}

namespace {

// bounded_cost() of one candidate as a resumable sequence of requests "advance this rollout to
// that many samples", so that a driver can serve two candidates' requests side by side
// (bounded_cost_pair()). Every decision depends on this candidate's rollouts only.
class BoundedCostRun {
 public:
  BoundedCostRun(const ObjectiveSpec& objective, const SimulationSettings& settings,
                 std::span<const BoundedScenario> scenarios, double threshold, int period,
                 std::vector<RolloutResult>* results)
      : objective_(objective),
        settings_(settings),
        scenarios_(scenarios),
        results_(results),
        ns_(static_cast<int>(scenarios.size())),
        samples_(rollout_samples(settings)),
        period_(period) {
    constexpr double kMargin = 1e-9;  // the bound vs the final metrics differ by ~1e-15
    for (const BoundedScenario& sc : scenarios) {
      weights_.push_back(sc.weight);
      total_weight_ += sc.weight;
    }
    // Weighted sum of scenario costs that proves cost >= threshold.
    target_ = total_weight_ * (threshold + kMargin * std::abs(threshold));
    const double duration = (samples_ - 1) * settings.control_period;
    results->assign(static_cast<size_t>(ns_), RolloutResult{});
    bound_.assign(static_cast<size_t>(ns_), 0.0);
    gain_.assign(static_cast<size_t>(ns_), 0.0);
    done_.assign(static_cast<size_t>(ns_), 0);
    acc_.reserve(static_cast<size_t>(ns_));
    for (const BoundedScenario& sc : scenarios)
      acc_.emplace_back(*sc.plant, samples_, duration, &objective);
    if (!std::isfinite(target_)) period_ = samples_;
  }

  // The next request: every scenario's first period, then always the scenario whose weighted bound
  // rose most over its own last period (ties: the first). False once the cost is known (then
  // result() holds it); it stays false.
  bool next(RolloutRun** run, int* upto) {
    if (finished_) return false;
    if (first_ < ns_) {
      pending_ = first_;
      *run = scenarios_[static_cast<size_t>(pending_)].run;
      *upto = period_;
      return true;
    }
    double sum = 0.0;
    int next = -1;
    for (int s = 0; s < ns_; ++s) {
      const auto u = static_cast<size_t>(s);
      sum += weights_[u] * bound_[u];
      if (!done_[u] && (next < 0 || weights_[u] * gain_[u] > weights_[static_cast<size_t>(next)] *
                                                                 gain_[static_cast<size_t>(next)]))
        next = s;
    }
    if (next < 0) {  // every scenario finished: the exact cost
      out_.cost = aggregate_costs(objective_, bound_, weights_);
      finished_ = true;
      return false;
    }
    if (sum >= target_) {
      for (int s = 0; s < ns_; ++s) {
        const auto u = static_cast<size_t>(s);
        if (done_[u]) continue;
        scenarios_[u].run->abandon();
        (*results_)[u] = scenarios_[u].run->finish(false);  // its metrics are not needed
      }
      out_.cost = sum / total_weight_;
      out_.pruned = true;
      finished_ = true;
      return false;
    }
    pending_ = next;
    *run = scenarios_[static_cast<size_t>(next)].run;
    *upto = (*run)->samples() + period_;
    return true;
  }

  // After the rollout of the last request was advanced: its bound (its cost once finished).
  void advanced() {
    if (finished_) return;  // no request outstanding
    const auto u = static_cast<size_t>(pending_);
    const BoundedScenario& sc = scenarios_[u];
    double b;
    if (sc.run->running()) {
      b = scenario_cost_lower_bound(objective_, acc_[u].update(sc.run->trace()), sc.reference,
                                    settings_.duration);
    } else {
      (*results_)[u] = sc.run->finish();
      b = scenario_cost(objective_, (*results_)[u], sc.reference, settings_.duration);
      done_[u] = 1;
    }
    gain_[u] = b - bound_[u];
    bound_[u] = b;
    if (first_ < ns_) ++first_;
  }

  const BoundedCost& result() const { return out_; }

 private:
  const ObjectiveSpec& objective_;
  const SimulationSettings& settings_;
  std::span<const BoundedScenario> scenarios_;
  std::vector<RolloutResult>* results_;
  const int ns_, samples_;
  int period_;
  double target_ = 0.0, total_weight_ = 0.0;
  std::vector<double> bound_, gain_, weights_;
  std::vector<char> done_;
  std::vector<MetricBoundAccumulator> acc_;
  int first_ = 0;    // scenarios whose first period has run
  int pending_ = 0;  // the scenario of the last request
  bool finished_ = false;
  BoundedCost out_;
};

}  // namespace

BoundedCost bounded_cost(const ObjectiveSpec& objective, const SimulationSettings& settings,
                         std::span<const BoundedScenario> scenarios, double threshold, int period,
                         std::vector<RolloutResult>* results, const std::function<void()>& step) {
  BoundedCostRun c(objective, settings, scenarios, threshold, period, results);
  RolloutRun* run = nullptr;
  int upto = 0;
  while (c.next(&run, &upto)) {
    run->advance(upto);
    c.advanced();
    if (step) step();
  }
  return c.result();
}

std::array<BoundedCost, 2> bounded_cost_pair(const ObjectiveSpec& objective,
                                             const SimulationSettings& settings,
                                             const std::array<BoundedCandidate, 2>& candidates,
                                             int period, const std::function<void()>& step) {
  BoundedCostRun c[2] = {{objective, settings, candidates[0].scenarios, candidates[0].threshold,
                          period, candidates[0].results},
                         {objective, settings, candidates[1].scenarios, candidates[1].threshold,
                          period, candidates[1].results}};
  RolloutRun* run[2] = {nullptr, nullptr};
  int upto[2] = {0, 0};
  bool more[2] = {c[0].next(&run[0], &upto[0]), c[1].next(&run[1], &upto[1])};
  while (more[0] || more[1]) {
    if (more[0] && more[1]) {
      advance_pair(*run[0], upto[0], *run[1], upto[1]);
    } else {
      const int l = more[0] ? 0 : 1;
      run[l]->advance(upto[l]);
    }
    for (int l = 0; l < 2; ++l) {
      if (!more[l]) continue;
      c[l].advanced();
      more[l] = c[l].next(&run[l], &upto[l]);
    }
    if (step) step();
  }
  return {c[0].result(), c[1].result()};
}

}  // namespace tuner
