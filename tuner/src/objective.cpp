#include "tuner/objective.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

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
  }
  if (!(cvar_level > 0.0 && cvar_level < 1.0))
    return fail("cvar_level: must be in (0, 1), got " + std::to_string(cvar_level));
  if (!(failure_penalty > 0.0) || !std::isfinite(failure_penalty))
    return fail("failure_penalty: must be a finite number > 0, got " +
                std::to_string(failure_penalty));
  for (const auto* p : {&chattering, &saturation}) {
    const char* n = p == &chattering ? "chattering" : "saturation";
    if (!(p->weight >= 0.0)) return fail(std::string(n) + ".weight: must be >= 0");
    if (p->weight > 0.0 && !(p->threshold > 0.0))
      return fail(std::string(n) + ".threshold: must be > 0");
  }
  return true;
}

double hinge_penalty(const HingePenalty& p, double v) {
  return p.weight > 0.0 ? p.weight * std::max(0.0, v / p.threshold - 1.0) : 0.0;
}

double scenario_cost(const ObjectiveSpec& o, const RolloutResult& r,
                     std::span<const double> reference, double duration) {
  if (!r.completed()) {
    const double frac = duration > 0.0 ? std::clamp(r.stop_time / duration, 0.0, 1.0) : 0.0;
    return o.failure_penalty * (2.0 - frac);
  }
  double J = 0.0;
  for (size_t i = 0; i < o.terms.size(); ++i) {
    double m = metric_value(r.metrics, o.terms[i].metric);
    if (!std::isfinite(m)) return o.failure_penalty;  // undefined metric of a completed run
    if (!reference.empty()) m /= std::max(std::abs(reference[i]), o.normalisation_floor);
    J += o.terms[i].weight * m;
  }
  J += hinge_penalty(o.chattering, r.metrics.chattering) +
       hinge_penalty(o.saturation, r.metrics.saturation_fraction);
  return std::isfinite(J) ? J : o.failure_penalty;
}

double aggregate_costs(const ObjectiveSpec& o, std::span<const double> costs) {
  if (costs.empty()) return std::numeric_limits<double>::infinity();
  switch (o.aggregation) {
    case Aggregation::kMean: {
      double s = 0.0;
      for (double c : costs) s += c;  // fixed order: deterministic
      return s / static_cast<double>(costs.size());
    }
    case Aggregation::kWorst:
      return *std::max_element(costs.begin(), costs.end());
    case Aggregation::kCvar: {
      // Mean of the worst (1 - level) fraction, with the boundary sample weighted fractionally
      // (Rockafellar-Uryasev on the empirical distribution).
      std::vector<double> c(costs.begin(), costs.end());
      std::sort(c.begin(), c.end(), std::greater<double>());
      const double tail = (1.0 - o.cvar_level) * static_cast<double>(c.size());
      double acc = 0.0, w = 0.0;
      for (double v : c) {
        const double take = std::min(1.0, tail - w);
        if (take <= 0.0) break;
        acc += take * v;
        w += take;
      }
      return w > 0.0 ? acc / w : c.front();
    }
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace tuner
