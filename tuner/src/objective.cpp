#include "tuner/objective.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string_view>
#include <utility>

namespace tuner {

Aggregation aggregation_from_string(const std::string& name) {
  if (name == "mean") return Aggregation::kMean;
  if (name == "worst") return Aggregation::kWorst;
  if (name == "cvar") return Aggregation::kCvar;
  throw std::invalid_argument("unknown aggregation \"" + name +
                              "\": allowed values are mean, worst, cvar");
}

std::string to_string(Aggregation a) {
  switch (a) {
    case Aggregation::kMean:
      return "mean";
    case Aggregation::kWorst:
      return "worst";
    case Aggregation::kCvar:
      return "cvar";
  }
  return "unknown";
}

std::vector<std::string> metric_names() {
  std::vector<std::string> names;
  for (const auto& [name, value] : Metrics{}.to_map()) names.push_back(name);
  return names;
}

double metric_value(const Metrics& metrics, const std::string& name) {
  for (const auto& [n, v] : metrics.to_map())
    if (n == name) return v;
  std::string list;
  for (const auto& n : metric_names()) list += (list.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown metric \"" + name + "\"; allowed: " + list);
}

bool ObjectiveSpec::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (terms.empty()) return fail("terms: must have at least one term");
  const auto names = metric_names();
  for (size_t i = 0; i < terms.size(); ++i) {
    const std::string at = "terms[" + std::to_string(i) + "]";
    if (std::find(names.begin(), names.end(), terms[i].metric) == names.end())
      return fail(at + ".metric: unknown metric \"" + terms[i].metric + "\"");
    if (!(terms[i].weight >= 0.0) || !std::isfinite(terms[i].weight))
      return fail(at + ".weight: must be a finite number >= 0, got " +
                  std::to_string(terms[i].weight));
    if (!std::isnan(terms[i].floor) && !(terms[i].floor > 0.0 && std::isfinite(terms[i].floor)))
      return fail(at + ".floor: must be a finite number > 0, got " +
                  std::to_string(terms[i].floor));
  }
  {
    const NormalisationFloors& f = floors;
    const std::pair<const char*, double> fl[] = {{"length", f.length},   {"angle", f.angle},
                                                 {"time", f.time},       {"torque", f.torque},
                                                 {"percent", f.percent}, {"fraction", f.fraction}};
    for (const auto& [n, v] : fl)
      if (!(v > 0.0 && std::isfinite(v)))
        return fail(std::string("floors.") + n + ": must be a finite number > 0, got " +
                    std::to_string(v));
  }
  if (!(cvar_level > 0.0 && cvar_level < 1.0))
    return fail("cvar_level: must be in (0, 1), got " + std::to_string(cvar_level));
  if (!(failure_penalty > 0.0) || !std::isfinite(failure_penalty))
    return fail("failure_penalty: must be a finite number > 0, got " +
                std::to_string(failure_penalty));
  for (const auto* p : {&chattering, &saturation, &reversal}) {
    const char* n = p == &chattering ? "chattering" : p == &saturation ? "saturation" : "reversal";
    if (!(p->weight >= 0.0)) return fail(std::string(n) + ".weight: must be >= 0");
    if (p->weight > 0.0 && !(p->threshold > 0.0))
      return fail(std::string(n) + ".threshold: must be > 0");
  }
  return true;
}

double hinge_penalty(const HingePenalty& p, double v) {
  return p.weight > 0.0 ? p.weight * std::max(0.0, v / p.threshold - 1.0) : 0.0;
}

namespace {

bool ends_with(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
bool starts_with(const std::string& s, std::string_view prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

}  // namespace

ErrorFamily error_family(const std::string& m) {
  if (starts_with(m, "joint_") || m == "wheel_rmse") return ErrorFamily::kAngle;
  if (starts_with(m, "ee_") || starts_with(m, "base_") || starts_with(m, "lateral_") ||
      starts_with(m, "along_track_"))
    return ErrorFamily::kLength;
  metric_value(Metrics{}, m);  // throws for an unknown name
  return ErrorFamily::kNone;
}

double term_floor(const ObjectiveSpec& o, std::size_t i, double T) {
  const ObjectiveTerm& term = o.terms.at(i);
  if (std::isfinite(term.floor)) return term.floor;
  const std::string& m = term.metric;
  const NormalisationFloors& f = o.floors;
  if (m == "rise_time" || m == "settling_time" || m == "duration") return f.time;
  if (m == "overshoot_percent") return f.percent;
  if (m == "saturation_fraction" || m == "reversal_fraction") return f.fraction;
  if (m == "peak_torque") return f.torque;
  if (m == "chattering") return f.torque;  // N m/s: F per second
  if (m == "effort") return f.torque * f.torque * T;
  const ErrorFamily family = error_family(m);
  if (family == ErrorFamily::kNone)
    throw std::invalid_argument("term_floor: metric \"" + m + "\" has no floor family");
  const double e = family == ErrorFamily::kAngle ? f.angle : f.length;
  if (ends_with(m, "_iae")) return e * T;
  if (ends_with(m, "_ise")) return e * e * T;
  if (ends_with(m, "_itae")) return 0.5 * e * T * T;
  return e;  // rmse, peak after transient, steady band: the error's unit
}

double objective_value(const ObjectiveSpec& o, const Metrics& metrics,
                       std::span<const double> reference, double duration, bool lower_bound) {
  double J = 0.0, wsum = 0.0;
  for (size_t i = 0; i < o.terms.size(); ++i) {
    wsum += o.terms[i].weight;
    double m = metric_value(metrics, o.terms[i].metric);
    // Lower bounds: a value without a bound (0, or NaN: a failure, bounded by P) is only >= 0.
    if (lower_bound && !(m > 0.0)) m = 0.0;
    if (!std::isfinite(m)) return std::numeric_limits<double>::quiet_NaN();
    if (!reference.empty()) {
      // Below its floor an error counts as the floor: no reward for precision the floor says
      // is meaningless (max() keeps lower bounds valid: it is monotone).
      const double f = term_floor(o, i, duration);
      m = std::max(m, f) / std::max(std::abs(reference[i]), f);
    }
    J += o.terms[i].weight * m;
  }
  if (!reference.empty() && wsum > 0.0) J /= wsum;
  return J + hinge_penalty(o.saturation, metrics.saturation_fraction) +
         hinge_penalty(o.reversal, metrics.reversal_fraction) +
         hinge_penalty(o.chattering, metrics.chattering);
}

double scenario_cost(const ObjectiveSpec& o, const RolloutResult& r,
                     std::span<const double> reference, double duration) {
  if (!r.completed()) {
    const double frac = duration > 0.0 ? std::clamp(r.stop_time / duration, 0.0, 1.0) : 0.0;
    return o.failure_penalty * (2.0 - frac);
  }
  const double J = objective_value(o, r.metrics, reference, duration, false);
  return std::isfinite(J) ? J : o.failure_penalty;  // undefined metric of a completed run
}

double aggregate_costs(const ObjectiveSpec& o, std::span<const double> costs,
                       std::span<const double> weights) {
  if (costs.empty()) return std::numeric_limits<double>::infinity();
  if (!weights.empty() && weights.size() != costs.size())
    throw std::invalid_argument("aggregate_costs: " + std::to_string(weights.size()) +
                                " weights for " + std::to_string(costs.size()) + " costs");
  auto weight = [&](size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  switch (o.aggregation) {
    case Aggregation::kMean: {
      double s = 0.0, w = 0.0;
      for (size_t i = 0; i < costs.size(); ++i) {  // fixed order: deterministic
        s += weight(i) * costs[i];
        w += weight(i);
      }
      return s / w;
    }
    case Aggregation::kWorst:
      return *std::max_element(costs.begin(), costs.end());
    case Aggregation::kCvar: {
      // Mean of the worst (1 - level) share of the total weight, with the boundary sample
      // weighted fractionally (Rockafellar-Uryasev on the weighted empirical distribution).
      std::vector<size_t> order(costs.size());
      double total = 0.0;
      for (size_t i = 0; i < costs.size(); ++i) {
        order[i] = i;
        total += weight(i);
      }
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t a, size_t b) { return costs[a] > costs[b]; });
      const double tail = (1.0 - o.cvar_level) * total;
      double acc = 0.0, w = 0.0;
      for (size_t i : order) {
        const double take = std::min(weight(i), tail - w);
        if (take <= 0.0) break;
        acc += take * costs[i];
        w += take;
      }
      return w > 0.0 ? acc / w : costs[order.front()];
    }
  }
  return std::numeric_limits<double>::infinity();
}

std::vector<double> scenario_weights(std::span<const Scenario> scenarios) {
  std::vector<double> w;
  w.reserve(scenarios.size());
  for (const Scenario& s : scenarios) w.push_back(s.weight);
  return w;
}

}  // namespace tuner
