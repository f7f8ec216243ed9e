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

}  // namespace

Metrics metric_lower_bounds(const Trace& tr, int total_samples, double total_duration,
                            const plant::Model& model) {
  Metrics m;  // every field 0: "no bound"
  const int N = tr.samples;
  if (N < 2 || total_samples < N || !(total_duration > 0.0)) return m;
  const auto n = static_cast<std::size_t>(N);
  const double Nt = total_samples;
  const std::span<const double> t = tr.time();
  // Fraction of the final duration covered: scales per-duration figures measured on the prefix.
  const double covered = (t.back() - t.front()) / total_duration;
  const int arm0 = model.arm_v_offset(), nv = tr.nv, n_arm = model.num_links();
  if (n_arm > 0) {
    double sq = 0.0;
    for (int c = arm0; c < nv; ++c) {
      const auto e = tr.row(tr.error, c);
      sq += sum_of_squares(e) / Nt;
      m.joint_iae += iae(t, e);
      m.joint_ise += ise(t, e);
      m.joint_itae += itae(t, e);
    }
    m.joint_rmse = std::sqrt(sq / n_arm);
    const std::span<const double> ee(tr.ee_error.data(), n);
    m.ee_rmse = std::sqrt(sum_of_squares(ee) / Nt);
    m.ee_iae = iae(t, ee);
    m.ee_ise = ise(t, ee);
    m.ee_itae = itae(t, ee);
  }
  if (!model.fixed_base()) {
    m.wheel_rmse = std::sqrt(
        0.5 * (sum_of_squares(tr.row(tr.error, 0)) + sum_of_squares(tr.row(tr.error, 1))) / Nt);
    const std::span<const double> be(tr.base_error.data(), n);
    m.base_rmse = std::sqrt(sum_of_squares(be) / Nt);
    m.base_iae = iae(t, be);
    m.base_ise = ise(t, be);
    m.base_itae = itae(t, be);
    const PathErrors pe =
        path_errors({tr.q.data(), n}, {tr.q.data() + tr.q.cols(), n}, tr.row(tr.base_ref, 0),
                    tr.row(tr.base_ref, 1), tr.row(tr.base_ref, 2));
    m.lateral_rmse = std::sqrt(sum_of_squares(pe.lateral) / Nt);
    m.along_track_rmse = std::sqrt(sum_of_squares(pe.along_track) / Nt);
  }
  for (int c = 0; c < nv; ++c) {
    const auto ta = tr.row(tr.tau_applied, c), tc = tr.row(tr.tau_cmd, c);
    m.effort += control_effort(t, ta);
    m.peak_torque = std::max(m.peak_torque, max_abs(tc));
    m.saturation_fraction = std::max(
        m.saturation_fraction, covered * saturation_fraction(t, tc, model.torque_limits()(c)));
    m.chattering += covered * chattering(t, ta);
  }
  m.duration = t.back() - t.front();
  return m;
}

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

CostBoundMonitor::CostBoundMonitor(int period, const ObjectiveSpec& objective,
                                   std::span<const double> reference, const plant::Model& model,
                                   const SimulationSettings& settings, double needed)
    : RolloutMonitor(period),
      objective_(objective),
      reference_(reference),
      model_(model),
      total_samples_(rollout_samples(settings)),
      total_duration_((total_samples_ - 1) * settings.control_period),
      needed_(needed) {}

bool CostBoundMonitor::abandon(const Trace& trace) {
  last_bound_ = scenario_cost_lower_bound(
      objective_, metric_lower_bounds(trace, total_samples_, total_duration_, model_), reference_);
  return last_bound_ >= needed_;
}

}  // namespace tuner
