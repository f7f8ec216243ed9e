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
                                 std::span<const double> reference) {
  double J = 0.0;
  for (std::size_t i = 0; i < o.terms.size(); ++i) {
    double m = metric_value(lower, o.terms[i].metric);
    if (!(m > 0.0)) continue;  // no bound (or NaN: a failure, bounded by P below)
    if (!reference.empty()) m /= std::max(std::abs(reference[i]), o.normalisation_floor);
    J += o.terms[i].weight * m;
  }
  J += hinge_penalty(o.chattering, lower.chattering) +
       hinge_penalty(o.saturation, lower.saturation_fraction);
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
      groups_.torque |=
          m == "effort" || m == "peak_torque" || m == "saturation_fraction" || m == "chattering";
    }
    groups_.torque |= objective->chattering.weight > 0.0 || objective->saturation.weight > 0.0;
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
      sums_.saturated[static_cast<std::size_t>(c)] +=
          saturation_fraction(t, tcmd.subspan(c0, cn), model_.torque_limits()(c)) * span;
      sums_.variation += chattering(t, ta) * span;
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
  }
  m.duration = t_all.back() - t0;
  return m;
}

Metrics metric_lower_bounds(const Trace& prefix, int total_samples, double total_duration,
                            const plant::Model& model) {
  MetricBoundAccumulator all(model, total_samples, total_duration);
  return all.update(prefix);  // one chunk: the whole prefix
}

BoundedCost bounded_cost(const ObjectiveSpec& objective, const SimulationSettings& settings,
                         std::span<const BoundedScenario> scenarios, double threshold, int period,
                         std::vector<RolloutResult>* results) {
  constexpr double kMargin = 1e-9;  // the bound vs the final metrics differ by ~1e-15
  const int ns = static_cast<int>(scenarios.size());
  const int samples = rollout_samples(settings);
  const double duration = (samples - 1) * settings.control_period;
  // Sum of scenario costs that proves cost >= threshold.
  const double target = ns * (threshold + kMargin * std::abs(threshold));
  results->assign(static_cast<size_t>(ns), RolloutResult{});
  std::vector<double> bound(static_cast<size_t>(ns), 0.0), gain(static_cast<size_t>(ns), 0.0);
  std::vector<char> done(static_cast<size_t>(ns), 0);
  std::vector<MetricBoundAccumulator> acc;
  acc.reserve(static_cast<size_t>(ns));
  for (const BoundedScenario& sc : scenarios)
    acc.emplace_back(*sc.plant, samples, duration, &objective);
  if (!std::isfinite(target)) period = samples;
  // Updates scenario s's bound (its cost once finished) after it was advanced.
  auto update = [&](int s) {
    const auto u = static_cast<size_t>(s);
    const BoundedScenario& sc = scenarios[u];
    double b;
    if (sc.run->running()) {
      b = scenario_cost_lower_bound(objective, acc[u].update(sc.run->trace()), sc.reference);
    } else {
      (*results)[u] = sc.run->finish();
      b = scenario_cost(objective, (*results)[u], sc.reference, settings.duration);
      done[u] = 1;
    }
    gain[u] = b - bound[u];
    bound[u] = b;
  };
  // Runs scenario s up to `upto` samples and updates its bound.
  auto run = [&](int s, int upto) {
    scenarios[static_cast<size_t>(s)].run->advance(upto);
    update(s);
  };
  // Every scenario's first period, two at a time side by side (advance_pair(): the same
  // rollouts, their plants' dynamics in SIMD lanes). No decision is taken before all of them
  // have run, so this is the order of work one at a time would give, with the same results.
  for (int s = 0; s < ns; s += 2) {
    if (s + 1 < ns) {
      advance_pair(*scenarios[static_cast<size_t>(s)].run,
                   *scenarios[static_cast<size_t>(s + 1)].run, period);
      update(s);
      update(s + 1);
    } else {
      run(s, period);
    }
  }
  BoundedCost out;
  for (;;) {
    double sum = 0.0;
    int next = -1;
    for (int s = 0; s < ns; ++s) {
      const auto u = static_cast<size_t>(s);
      sum += bound[u];
      if (!done[u] && (next < 0 || gain[u] > gain[static_cast<size_t>(next)])) next = s;
    }
    if (next < 0) {  // every scenario finished: the exact cost
      out.cost = aggregate_costs(objective, bound);
      return out;
    }
    if (sum >= target) {
      for (int s = 0; s < ns; ++s) {
        const auto u = static_cast<size_t>(s);
        if (done[u]) continue;
        scenarios[u].run->abandon();
        (*results)[u] = scenarios[u].run->finish(false);  // its metrics are not needed
      }
      out.cost = sum / ns;
      out.pruned = true;
      return out;
    }
    run(next, scenarios[static_cast<size_t>(next)].run->samples() + period);
  }
}

}  // namespace tuner
