#include "tuner/diagnostics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "tuner/evaluator.hpp"
#include "tuner/metrics.hpp"
#include "tuner/objective.hpp"

namespace tuner {
namespace {

using nlohmann::json;

std::string g3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string pct(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * fraction);
  return buf;
}

json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

}  // namespace

std::vector<ChannelDiagnostics> channel_diagnostics(const Trace& tr, const plant::Model& model) {
  std::vector<ChannelDiagnostics> out;
  if (tr.samples < 2) return out;
  const std::span<const double> t = tr.time();
  const double T = t.back() - t.front();
  for (int c = 0; c < tr.nv; ++c) {
    const auto ta = tr.row(tr.tau_applied, c), tc = tr.row(tr.tau_cmd, c);
    const double limit = model.torque_limits()(c);
    ChannelDiagnostics d;
    d.channel = model.v_names()[static_cast<size_t>(c)];
    const bool limited = std::isfinite(limit);
    d.saturation_fraction = limited ? saturation_fraction(t, tc, limit) : 0.0;
    d.peak_ratio = limited ? max_abs(tc) / limit : 0.0;
    d.total_variation_per_s = T > 0.0 ? chattering(t, ta) : 0.0;
    d.reversal_fraction = reversal_fraction(ta, reversal_deadband(limit));
    const double rated = model.velocity_limits()(c);
    const bool known = std::isfinite(rated) && c < static_cast<int>(tr.peak_speed.size());
    d.peak_velocity_ratio = known ? tr.peak_speed[static_cast<size_t>(c)] / rated : 0.0;
    out.push_back(d);
  }
  return out;
}

std::vector<ParameterPosition> parameter_positions(const Bounds& b,
                                                   const std::vector<std::string>& names,
                                                   const Eigen::VectorXd& x,
                                                   const DiagnosticThresholds& th) {
  std::vector<ParameterPosition> out;
  for (int j = 0; j < b.dimension(); ++j) {
    ParameterPosition p;
    p.name = j < static_cast<int>(names.size()) ? names[static_cast<size_t>(j)]
                                                : "x" + std::to_string(j);
    p.value = x(j);
    p.lower = b.lower(j);
    p.upper = b.upper(j);
    p.log_scale = b.is_log(j);
    const double v = p.log_scale ? std::log(p.value) : p.value;
    const double lo = p.log_scale ? std::log(p.lower) : p.lower;
    const double hi = p.log_scale ? std::log(p.upper) : p.upper;
    p.position = hi > lo ? std::clamp((v - lo) / (hi - lo), 0.0, 1.0) : 0.5;
    p.near_bound = p.position <= th.bound_margin || p.position >= 1.0 - th.bound_margin;
    out.push_back(p);
  }
  return out;
}

std::pair<double, double> sensitivity_moves(const Bounds& b, const Eigen::VectorXd& x, int j,
                                            double step) {
  const double v = x(j);
  const double down = b.is_log(j) ? v / (1.0 + step) : v - step * std::abs(v);
  const double up = b.is_log(j) ? v * (1.0 + step) : v + step * std::abs(v);
  return {std::clamp(down, b.lower(j), b.upper(j)), std::clamp(up, b.lower(j), b.upper(j))};
}

void add_flags(Diagnostics* d) {
  const DiagnosticThresholds& th = d->thresholds;
  auto flag = [&](const char* severity, const char* code, std::string message, std::string advice) {
    d->flags.push_back({severity, code, std::move(message), std::move(advice)});
  };
  for (const ParameterPosition& p : d->parameters) {
    if (!p.near_bound) continue;
    const bool upper = p.position >= 0.5;
    const std::string limits =
        "add what limits them in practice (saturation/reversal penalties, a scenario with noise, "
        "a payload or late drives)";
    flag("warning", "near_bound",
         p.name + " = " + g3(p.value) + " is within " + pct(th.bound_margin) + " of its " +
             (upper ? "upper" : "lower") + " bound " + g3(upper ? p.upper : p.lower) +
             (p.log_scale ? " (log scale)" : "") +
             (p.at_admissible_limit ? ", the end of the range the controller accepts" : ""),
         p.at_admissible_limit ? "the objective asks for " + p.name +
                                     " beyond what the controller accepts: " + limits +
                                     ", or fix " + p.name + " at that value and tune the others"
         : !upper && p.zero_allowed
             ? "the objective wants little or none of this term: fix " + p.name +
                   " at 0 (a plain number in controller.parameters) and tune the others, or "
                   "widen its lower bound"
             : "the best gain may lie outside the box: widen the bound of " + p.name +
                   " (controller.parameters), or, if the objective keeps rewarding ever " +
                   (upper ? "larger" : "smaller") + " values, " + limits);
  }
  if (std::isfinite(d->delay_margin_ratio) && d->delay_margin_ratio > th.delay_margin_ratio) {
    std::string stopped, worst_name;  // the scenarios whose late rollout stopped; the worst ratio
    double worst = -1.0;
    for (const ScenarioDiagnostics& s : d->scenarios) {
      if (s.held_out || std::isnan(s.late_drives_cost)) continue;  // own drives: not moved
      if (!s.late_drives_completed) {
        stopped += (stopped.empty() ? "" : ", ") + s.scenario + " stopped early";
      } else if (s.cost > 0.0 && s.late_drives_cost / s.cost > worst) {
        worst = s.late_drives_cost / s.cost;
        worst_name = s.scenario;
      }
    }
    const std::string where = !stopped.empty()     ? stopped
                              : worst_name.empty() ? ""
                                                   : worst_name + " x" + g3(worst);
    flag("warning", "delay_margin",
         "with every drive one control period late the tuning cost is " + g3(d->late_drives_cost) +
             ", " + g3(d->delay_margin_ratio) + " times the tuned " + g3(d->tuning_cost) +
             " (limit " + g3(th.delay_margin_ratio) + "; " + where + ")",
         "the gains sit at the loop's stability limit, which a slower bus cycle, a busy "
         "controller or a slower drive crosses: tune with a margin by adding a copy of each "
         "scenario named, with its drives one period late (actuation.wheels.delay and "
         "actuation.joints.delay + 1), as a tuning scenario (gains tuned with one late plant "
         "can lose the margin on the plants the tuning does not delay), or lower the upper "
         "bounds of the gains");
  }
  if (std::isfinite(d->excitation_ratio) && d->excitation_ratio > th.excitation_ratio) {
    const ScenarioDiagnostics* worst = nullptr;
    for (const ScenarioDiagnostics& s : d->scenarios)
      if (!s.held_out && std::isfinite(s.excitation_ratio) &&
          (!worst || s.excitation_ratio > worst->excitation_ratio))
        worst = &s;
    const std::string where =
        worst ? "tuning scenario " + worst->scenario +
                    (worst->excited_completed ? "" : " (whose excited rollout stops early)")
              : "a tuning scenario";
    flag("warning", "unstable",
         "with Gaussian noise of " + g3(th.excitation) +
             " rad on every wheel and joint angle (far below an encoder count) the error terms "
             "of " +
             where + " grow " + g3(d->excitation_ratio) + " times (limit " +
             g3(th.excitation_ratio) +
             "): the loop is unstable there, and without the excitation its unstable mode "
             "starts from round-off and does not grow into view before the rollout ends",
         "the tuning cannot see this instability: give that scenario sensor noise of about one "
         "encoder count (sensor_noise.joint_angle, sensor_noise.wheel_angle) so that the tuning "
         "meets it, and the objective a torque-variation term (chattering), which grows as the "
         "loop loses damping; or lower the upper bounds of the gains");
  }
  for (size_t i = 0; i < d->sensitivity.size(); ++i) {
    const ParameterSensitivity& p = d->sensitivity[i];
    if (!(p.ratio > th.sensitivity_ratio)) continue;
    const bool up =  // the side that costs more (an unscored side never)
        std::isnan(p.cost_down) || (!std::isnan(p.cost_up) && p.cost_up > p.cost_down);
    const double to = up ? p.value_up : p.value_down;
    // The move actually made (clipped to a bound it may be smaller than the step).
    const double from = i < d->parameters.size() ? d->parameters[i].value : to;
    const double moved = from != 0.0 ? std::abs(to / from - 1.0) : th.sensitivity_step;
    flag("info", "sensitive",
         p.name + " moved " + pct(moved) + (up ? " up (to " : " down (to ") + g3(to) +
             ") multiplies the tuning cost by " + g3(p.ratio) + " (" + g3(d->tuning_cost) + " -> " +
             g3(up ? p.cost_up : p.cost_down) + "; limit " + g3(th.sensitivity_ratio) + ")",
         "the gains work in a narrow range of " + p.name +
             ": keep its value exact on the target (gain files carry full precision), and "
             "check the delay margin; a structural parameter such as a fractional order changes "
             "the meaning of the gains it scales, so a narrow range there is not by itself a "
             "risk");
  }
  if (std::isfinite(d->heldout_ratio) && d->heldout_ratio > th.heldout_ratio) {
    flag("warning", "heldout_ratio",
         "held-out cost " + g3(d->validation_cost) + " is " + g3(d->heldout_ratio) +
             " times the tuning cost " + g3(d->tuning_cost) + " (limit " + g3(th.heldout_ratio) +
             ")",
         "the tuning scenarios do not cover what the held-out scenarios test: add a tuning "
         "scenario of the same kind (another wind speed or direction, payload, noise level)");
  }
  auto compare = [&](double tuned, double other, const char* code, const char* who,
                     const char* where) {
    if (!(std::isfinite(tuned) && std::isfinite(other)) || !(tuned >= other)) return;
    const bool defaults = std::string(code) == "worse_than_defaults";
    flag("warning", code,
         std::string("the tuned gains cost ") + g3(tuned) + " on the " + where +
             " scenarios, no better than " + who + " (" + g3(other) + ", same draws)",
         defaults ? "the search did not improve on its start: check the tuned parameters and "
                    "bounds, raise the budget, or tune on more draws of the noisy scenarios"
                  : "this controller, as tuned, is no better than the reference one: tune more "
                    "of its parameters, widen the bounds, or check that the controller suits "
                    "the scenarios (delays, noise, payload)");
  };
  compare(d->tuning_cost, d->default_tuning_cost, "worse_than_defaults", "the untuned defaults",
          "tuning");  // possible with noise: the search saw other draws than the final scoring
  compare(d->validation_cost, d->default_validation_cost, "worse_than_defaults",
          "the untuned defaults", "held-out");
  compare(d->tuning_cost, d->reference_tuning_cost, "worse_than_reference",
          "the reference controller", "tuning");
  compare(d->validation_cost, d->reference_validation_cost, "worse_than_reference",
          "the reference controller", "held-out");
  // Not-excited terms: a warning when no tuning scenario excites the term, else info.
  std::vector<std::string> excited_somewhere, unexcited;
  for (const ScenarioDiagnostics& s : d->scenarios) {
    const std::string where =
        std::string(s.held_out ? "held-out" : "tuning") + " scenario \"" + s.scenario + "\"";
    if (!s.completed)
      flag("warning", "failed",
           "the tuned gains' rollout on " + where + " stopped early (" + s.stop_reason + ")",
           "the gains are not safe there: add that scenario to the tuning scenarios or narrow "
           "the bounds");
    if (s.traction_loss_fraction > 0.0)
      flag("warning", "traction",
           "a drive wheel needs more force than the floor's friction gives at " +
               pct(s.traction_loss_fraction) + " of the control steps on " + where + " (peak " +
               g3(s.peak_traction_ratio) +
               " x mu N): there it would slip, which the rolling model does not simulate",
           "lower the wheel gains' upper bounds, soften the reference's start "
           "(reference.base.max_acceleration, max_jerk), or check plant.base "
           "traction_coefficient and drive_load_share");
    for (const ChannelDiagnostics& c : s.channels) {
      if (c.saturation_fraction > th.saturation)
        flag("warning", "saturation",
             c.channel + " is at its torque limit " + pct(c.saturation_fraction) +
                 " of the time on " + where + " (limit " + pct(th.saturation) + "; peak command " +
                 g3(c.peak_ratio) + " x the limit)",
             "raise objective.penalties.saturation, lower the gain bounds, or soften the "
             "reference (reference.base.max_acceleration)");
      if (c.peak_velocity_ratio > 1.0)
        flag("warning", "velocity_limit",
             c.channel + " reaches " + g3(c.peak_velocity_ratio) + " x its rated speed on " +
                 where + " (plant velocity_limit)",
             "the joint cannot follow at this speed: slow the reference (arm period, base "
             "speed), lower the gains' upper bounds, or check the plant's velocity_limit");
      if (c.reversal_fraction > th.reversal)
        flag("warning", "reversal",
             c.channel + ": the torque increment reverses sign at " + pct(c.reversal_fraction) +
                 " of the control steps on " + where + " (limit " + pct(th.reversal) +
                 "; a period-2 limit cycle scores 100 %)",
             "the loop chatters at the control rate: raise objective.penalties.reversal, lower "
             "the upper bounds of the gains, or widen the boundary layer of the switching term");
    }
  }
  for (const ScenarioDiagnostics& s : d->scenarios) {
    if (s.held_out) continue;
    for (const auto& u : s.not_excited)
      if (std::find(unexcited.begin(), unexcited.end(), u.metric) == unexcited.end())
        unexcited.push_back(u.metric);
  }
  for (const std::string& m : unexcited) {
    std::string where;
    bool somewhere = false;
    double ref = 0.0, floor = 0.0;  // the largest reference value among them, and its floor
    for (const ScenarioDiagnostics& s : d->scenarios) {
      if (s.held_out) continue;
      bool here = false;
      for (const auto& u : s.not_excited)
        if (u.metric == m) {
          here = true;
          if (std::abs(u.reference) >= std::abs(ref)) {
            ref = u.reference;
            floor = u.floor;
          }
        }
      if (here)
        where += (where.empty() ? "\"" : ", \"") + s.scenario + "\"";
      else
        somewhere = true;
    }
    flag(
        somewhere ? "info" : "warning", "not_excited",
        m + " is not excited on tuning scenario(s) " + where + ": the reference controller's " +
            "value there is at most " + g3(std::abs(ref)) + ", below the floor " + g3(floor) +
            (somewhere ? " there (other tuning scenarios excite it)" : " on every tuning scenario"),
        somewhere ? "nothing to do if that is expected; the term costs its value / floor there"
                  : "the term measures nothing the tuning scenarios provoke: add a scenario that "
                    "excites it (side wind or a curved path for lateral errors) or drop it");
  }
}

Diagnostics diagnose(Evaluator& ev, const Eigen::VectorXd& x, const controllers::Params& tuned,
                     const std::vector<ScenarioScore>& tuning,
                     const std::vector<ScenarioScore>& validation,
                     const std::vector<std::vector<ChannelDiagnostics>>& channels,
                     std::uint64_t run, std::uint64_t batch,
                     const DiagnosticThresholds& thresholds) {
  const TuningProblem& pb = ev.problem();
  Diagnostics d;
  d.thresholds = thresholds;
  d.parameters = parameter_positions(ev.bounds(), ev.tuned_names(), x, thresholds);
  for (ParameterPosition& p : d.parameters) {
    const int i = ev.controller().parameter_index(p.name);
    if (i < 0 || !p.near_bound) continue;
    const controllers::ParamInfo& info = ev.controller().parameters()[static_cast<size_t>(i)];
    const bool upper = p.position >= 0.5;
    p.zero_allowed = info.zero_allowed;
    // A log-scaled parameter accepts any positive value (a zero-allowed gain also 0, the end
    // of what a box searched linearly from 0 can reach); a linear one its default range.
    p.at_admissible_limit = info.log_scale
                                ? !upper && info.zero_allowed && p.lower <= 0.0
                                : (upper ? p.upper >= info.upper : p.lower <= info.lower);
  }
  if (pb.objective.normalise) d.reference_controller = pb.reference_controller_type;
  for (const ObjectiveTerm& t : pb.objective.terms) d.terms.emplace_back(t.metric, t.weight);
  for (const auto& [name, h] :
       {std::pair<const char*, const HingePenalty*>{"saturation", &pb.objective.saturation},
        {"reversal", &pb.objective.reversal},
        {"chattering", &pb.objective.chattering}})
    if (h->weight > 0.0) d.penalties.push_back({name, h->threshold, h->weight});
  const controllers::Params defaults = ev.params_for(ev.initial_point());
  std::vector<ScenarioScore> dt, dv;
  dt = ev.score(defaults, pb.scenarios, run, batch, &d.default_tuning_cost);
  if (!pb.validation.empty())
    dv = ev.score(defaults, pb.validation, run, batch, &d.default_validation_cost);
  auto aggregate = [&](const std::vector<ScenarioScore>& ss, const std::vector<Scenario>& list) {
    std::vector<double> c;
    for (const auto& s : ss) c.push_back(s.cost);
    return c.empty() ? std::numeric_limits<double>::quiet_NaN()
                     : aggregate_costs(pb.objective, c, scenario_weights(list));
  };
  d.tuning_cost = aggregate(tuning, pb.scenarios);
  d.validation_cost = aggregate(validation, pb.validation);
  if (std::isfinite(d.validation_cost) && d.tuning_cost > 0.0)
    d.heldout_ratio = d.validation_cost / d.tuning_cost;
  // The delay margin; not measured (NaN) when every tuning scenario has drives of its own.
  const bool any_moved = std::any_of(pb.scenarios.begin(), pb.scenarios.end(),
                                     [](const Scenario& s) { return !s.own_drives; });
  std::vector<ScenarioScore> late;
  if (any_moved) late = ev.score_late_drives(tuned, 1, run, batch, &d.late_drives_cost);
  if (any_moved && std::isfinite(d.tuning_cost) && d.tuning_cost > 0.0)
    d.delay_margin_ratio = d.late_drives_cost / d.tuning_cost;
  const std::vector<ScenarioScore> excited =
      ev.score_excited(tuned, thresholds.excitation, run, batch, &d.excited_cost);
  {  // each tuned parameter moved alone, every move scored in one parallel batch
    std::vector<controllers::Params> moved;
    std::vector<std::pair<size_t, int>> slot;  // (parameter, 0 down / 1 up) of moved[i]
    for (int j = 0; j < static_cast<int>(x.size()); ++j) {
      ParameterSensitivity s;
      s.name = d.parameters[static_cast<size_t>(j)].name;
      std::tie(s.value_down, s.value_up) =
          sensitivity_moves(ev.bounds(), x, j, thresholds.sensitivity_step);
      for (int side = 0; side < 2; ++side) {
        const double v = side ? s.value_up : s.value_down;
        if (v == x(j)) continue;
        Eigen::VectorXd xm = x;
        xm(j) = v;
        controllers::Params p = ev.params_for(xm);
        p.rbf = tuned.rbf;
        moved.push_back(std::move(p));
        slot.emplace_back(static_cast<size_t>(j), side);
      }
      d.sensitivity.push_back(s);
    }
    std::vector<double> costs;
    if (!moved.empty()) ev.score_many(moved, pb.scenarios, run, batch, &costs);
    for (size_t i = 0; i < slot.size(); ++i) {
      ParameterSensitivity& s = d.sensitivity[slot[i].first];
      (slot[i].second ? s.cost_up : s.cost_down) = costs[i];
    }
    for (ParameterSensitivity& s : d.sensitivity) {
      const double worst = std::fmax(s.cost_down, s.cost_up);  // NaN only if both are
      if (std::isfinite(d.tuning_cost) && d.tuning_cost > 0.0 && !std::isnan(worst))
        s.ratio = worst / d.tuning_cost;
    }
  }
  std::vector<ScenarioScore> rt, rvl;
  if (pb.objective.normalise) {
    rt = ev.score_reference(pb.scenarios, run, batch, &d.reference_tuning_cost);
    if (!pb.validation.empty())
      rvl = ev.score_reference(pb.validation, run, batch, &d.reference_validation_cost);
  }
  const std::vector<std::vector<double>>& rv = ev.reference_values();
  const size_t nt = pb.scenarios.size();
  // The excitation check compares the objective's error terms alone: a torque-variation term
  // or a penalty responds to the excitation itself, an unstable loop's errors grow.
  ObjectiveSpec errors = pb.objective;
  errors.terms.clear();
  errors.saturation.weight = errors.reversal.weight = errors.chattering.weight = 0.0;
  std::vector<size_t> error_terms;
  for (size_t i = 0; i < pb.objective.terms.size(); ++i)
    if (error_family(pb.objective.terms[i].metric) != ErrorFamily::kNone) {
      errors.terms.push_back(pb.objective.terms[i]);
      error_terms.push_back(i);
    }
  auto error_cost = [&](const ScenarioScore& sc, size_t s) {
    if (errors.terms.empty()) return std::numeric_limits<double>::quiet_NaN();
    std::vector<double> ref;
    if (s < rv.size())
      for (size_t i : error_terms) ref.push_back(rv[s][i]);
    return scenario_cost(errors, sc.result, ref, pb.simulation.duration);
  };
  for (int held = 0; held < 2; ++held) {
    const auto& scores = held ? validation : tuning;
    const auto& defs = held ? dv : dt;
    const auto& refs = held ? rvl : rt;
    for (size_t s = 0; s < scores.size(); ++s) {
      const size_t k = held ? nt + s : s;  // index over tuning then validation
      ScenarioDiagnostics sd;
      sd.scenario = scores[s].scenario;
      sd.held_out = held == 1;
      sd.completed = scores[s].result.completed();
      sd.stop_reason = to_string(scores[s].result.reason);
      sd.cost = scores[s].cost;
      sd.traction_loss_fraction = scores[s].result.metrics.traction_loss_fraction;
      sd.peak_traction_ratio = scores[s].result.metrics.peak_traction_ratio;
      if (s < defs.size()) sd.default_cost = defs[s].cost;
      if (s < refs.size()) sd.reference_cost = refs[s].cost;
      if (!held && s < late.size() && !pb.scenarios[s].own_drives) {
        sd.late_drives_cost = late[s].cost;
        sd.late_drives_completed = late[s].result.completed();
      }
      if (!held && s < excited.size()) {
        sd.excited_cost = excited[s].cost;
        sd.excited_completed = excited[s].result.completed();
        const double before = error_cost(scores[s], s), after = error_cost(excited[s], s);
        if (before > 0.0) {
          sd.excitation_ratio = after / before;
          d.excitation_ratio = std::fmax(d.excitation_ratio, sd.excitation_ratio);
        }
      }
      if (k < channels.size()) sd.channels = channels[k];
      if (k < rv.size())
        for (size_t i = 0; i < pb.objective.terms.size(); ++i) {
          const ScenarioDiagnostics::TermReference tr{
              pb.objective.terms[i].metric, rv[k][i],
              term_floor(pb.objective, i, pb.simulation.duration)};
          sd.reference_terms.push_back(tr);
          if (std::abs(tr.reference) < tr.floor) sd.not_excited.push_back(tr);
        }
      d.scenarios.push_back(std::move(sd));
    }
  }
  add_flags(&d);
  return d;
}

bool Diagnostics::pass() const {
  for (const DiagnosticFlag& f : flags)
    if (f.severity == "warning") return false;
  return true;
}

json Diagnostics::to_json() const {
  json params = json::array();
  for (const ParameterPosition& p : parameters)
    params.push_back({{"name", p.name},
                      {"value", p.value},
                      {"lower", p.lower},
                      {"upper", p.upper},
                      {"log_scale", p.log_scale},
                      {"position", p.position},
                      {"near_bound", p.near_bound},
                      {"at_admissible_limit", p.at_admissible_limit}});
  json sens = json::array();
  for (const ParameterSensitivity& p : sensitivity)
    sens.push_back({{"name", p.name},
                    {"value_down", p.value_down},
                    {"value_up", p.value_up},
                    {"cost_down", num(p.cost_down)},
                    {"cost_up", num(p.cost_up)},
                    {"ratio", num(p.ratio)}});
  json scenarios = json::array();
  for (const ScenarioDiagnostics& s : this->scenarios) {
    json channels = json::array();
    for (const ChannelDiagnostics& c : s.channels)
      channels.push_back({{"channel", c.channel},
                          {"saturation_fraction", num(c.saturation_fraction)},
                          {"peak_ratio", num(c.peak_ratio)},
                          {"peak_velocity_ratio", num(c.peak_velocity_ratio)},
                          {"total_variation_per_s", num(c.total_variation_per_s)},
                          {"reversal_fraction", num(c.reversal_fraction)}});
    auto term_refs = [](const std::vector<ScenarioDiagnostics::TermReference>& v) {
      json a = json::array();
      for (const auto& u : v)
        a.push_back(
            {{"metric", u.metric}, {"reference", num(u.reference)}, {"floor", num(u.floor)}});
      return a;
    };
    scenarios.push_back({{"scenario", s.scenario},
                         {"held_out", s.held_out},
                         {"completed", s.completed},
                         {"stop_reason", s.stop_reason},
                         {"cost", num(s.cost)},
                         {"default_cost", num(s.default_cost)},
                         {"reference_cost", num(s.reference_cost)},
                         {"late_drives_cost", num(s.late_drives_cost)},
                         {"late_drives_completed", s.late_drives_completed},
                         {"excited_cost", num(s.excited_cost)},
                         {"excited_completed", s.excited_completed},
                         {"excitation_ratio", num(s.excitation_ratio)},
                         {"channels", channels},
                         {"traction_loss_fraction", num(s.traction_loss_fraction)},
                         {"peak_traction_ratio", num(s.peak_traction_ratio)},
                         {"reference_terms", term_refs(s.reference_terms)},
                         {"not_excited", term_refs(s.not_excited)}});
  }
  json flags_json = json::array();
  for (const DiagnosticFlag& f : flags)
    flags_json.push_back(
        {{"severity", f.severity}, {"code", f.code}, {"message", f.message}, {"advice", f.advice}});
  json terms_json = json::array();
  for (const auto& [metric, weight] : terms)
    terms_json.push_back({{"metric", metric}, {"weight", weight}});
  json penalties_json = json::array();
  for (const Penalty& p : penalties)
    penalties_json.push_back({{"name", p.name}, {"threshold", p.threshold}, {"weight", p.weight}});
  return json{{"pass", pass()},
              {"reference_controller", reference_controller},
              {"terms", terms_json},
              {"penalties", penalties_json},
              {"thresholds",
               {{"bound_margin", thresholds.bound_margin},
                {"heldout_ratio", thresholds.heldout_ratio},
                {"saturation", thresholds.saturation},
                {"reversal", thresholds.reversal},
                {"sensitivity_step", thresholds.sensitivity_step},
                {"sensitivity_ratio", thresholds.sensitivity_ratio},
                {"delay_margin_ratio", thresholds.delay_margin_ratio},
                {"excitation", thresholds.excitation},
                {"excitation_ratio", thresholds.excitation_ratio}}},
              {"parameters", params},
              {"sensitivity", sens},
              {"tuning_cost", num(tuning_cost)},
              {"validation_cost", num(validation_cost)},
              {"heldout_ratio", num(heldout_ratio)},
              {"late_drives_cost", num(late_drives_cost)},
              {"delay_margin_ratio", num(delay_margin_ratio)},
              {"excited_cost", num(excited_cost)},
              {"excitation_ratio", num(excitation_ratio)},
              {"default_tuning_cost", num(default_tuning_cost)},
              {"default_validation_cost", num(default_validation_cost)},
              {"reference_tuning_cost", num(reference_tuning_cost)},
              {"reference_validation_cost", num(reference_validation_cost)},
              {"scenarios", scenarios},
              {"flags", flags_json}};
}

}  // namespace tuner
