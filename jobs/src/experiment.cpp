#include "jobs/experiment.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

namespace jobs {

using nlohmann::json;

namespace {

constexpr ExperimentMetricInfo kMetrics[] = {
    {"error_band", "[e]",
     "steady-state band a of the feedback error: max |e| over the final steady_window, given "
     "only when the error has settled (error_settling_time) a whole window before it (the "
     "seed's oscillation range [-a, a] in the stable state, Figures 7-8)"},
    {"error_settling_time", "s",
     "last time the feedback error's deviation from its final level exceeds max(settle_fraction "
     "x its peak, twice its final band), given only when that is a whole window before the "
     "final one (Figure 8: time to steady state)"},
    {"position_settling_time", "s",
     "the same on the base position error |p - p_ref| (Figure 9: adaptive adjustment of the "
     "position tracking)"},
    {"speed_settling_time", "s",
     "2 % settling time of the base forward speed step 0 -> reference speed (Figure 10: speed "
     "matches the desired one)"},
    {"final_x_speed", "m/s", "time mean of the world X-axis speed over the final steady_window",
     false},
    {"mean_x_speed", "m/s", "mean world X-axis speed over the rollout, (x_end - x_0) / duration",
     false},
    {"rise_time", "s", "10-90 % rise time of the base forward speed step (Figure 11)"},
    {"overshoot_percent", "%", "overshoot of the base forward speed step (Figure 11)"},
    {"lateral_rmse", "m", "RMS of the lateral (cross-track) error e_x (Table 2)"},
    {"along_track_rmse", "m", "RMS of the along-track error"},
};

const std::vector<std::string> kTopFields = {
    "$schema",  "experiment", "title",          "paper",         "description",
    "seeds",    "base_job",   "feedback_error", "steady_window", "settle_fraction",
    "variants", "cells",      "claims",         "plots",         "choices"};

bool folder_safe(const std::string& s) {
  if (s.empty() || s.size() > 64 || !std::isalnum(static_cast<unsigned char>(s[0]))) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
  });
}

std::string slug(const std::string& name) {
  std::string out;
  for (char c : name) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
    out += ok ? static_cast<char>(std::tolower(static_cast<unsigned char>(c))) : '_';
  }
  return out;
}

// Reads fields of one object, collecting issues; unknown fields get "did you mean".
class Reader {
 public:
  Reader(const json& obj, std::string ptr, std::vector<JobIssue>* issues,
         std::vector<std::string> allowed)
      : obj_(obj), ptr_(std::move(ptr)), issues_(issues), allowed_(std::move(allowed)) {
    if (!obj_.is_object()) {
      issue("", "must be an object");
      return;
    }
    for (const auto& [k, v] : obj_.items()) {
      if (std::find(allowed_.begin(), allowed_.end(), k) != allowed_.end()) continue;
      const std::string near = closest_name(k, allowed_);
      issue("/" + k, "unknown field" + (near.empty() ? "" : "; did you mean \"" + near + "\"?"));
    }
  }
  bool ok() const { return obj_.is_object(); }
  const json* get(const std::string& key, bool required) {
    if (!ok()) return nullptr;
    const auto it = obj_.find(key);
    if (it == obj_.end()) {
      if (required) issue("/" + key, "is required");
      return nullptr;
    }
    return &*it;
  }
  std::string str(const std::string& key, bool required, const std::string& fallback = "") {
    const json* v = get(key, required);
    if (!v) return fallback;
    if (!v->is_string() || v->get<std::string>().empty()) {
      issue("/" + key, "must be a non-empty string");
      return fallback;
    }
    return v->get<std::string>();
  }
  double number(const std::string& key, double fallback, double lo, double hi, bool open_lo) {
    const json* v = get(key, false);
    if (!v) return fallback;
    if (!v->is_number() || !std::isfinite(v->get<double>())) {
      issue("/" + key, "must be a finite number");
      return fallback;
    }
    const double x = v->get<double>();
    if ((open_lo ? x <= lo : x < lo) || x > hi) {
      issue("/" + key, "must be in " + std::string(open_lo ? "(" : "[") + fmt(lo) + ", " + fmt(hi) +
                           "], got " + fmt(x));
      return fallback;
    }
    return x;
  }
  void issue(const std::string& sub, const std::string& msg) {
    issues_->push_back({ptr_ + sub, msg});
  }
  static std::string fmt(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", x);
    return buf;
  }

 private:
  const json& obj_;
  std::string ptr_;
  std::vector<JobIssue>* issues_;
  std::vector<std::string> allowed_;
};

std::string one_of(const std::string& value, const std::vector<std::string>& allowed) {
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + ("\"" + a + "\"");
  const std::string near = closest_name(value, allowed);
  return "\"" + value + "\" is not one of " + list +
         (near.empty() ? "" : "; did you mean \"" + near + "\"?");
}

// Maps a pointer of a variant's job to where the field is written in the experiment file.
std::string map_job_pointer(const std::string& p, std::size_t i, const ExperimentVariant& v) {
  const std::string var = "/variants/" + std::to_string(i);
  auto starts = [&](const std::string& prefix) {
    return p == prefix || p.rfind(prefix + "/", 0) == 0;
  };
  if (starts("/controller")) return var + p;
  if (starts("/optimizers/0")) return var + "/optimizer" + p.substr(13);
  if (starts("/optimizers") && v.tuned()) return var + "/optimizer";
  if (starts("/rbf_fit") && !v.rbf_fit.is_null()) return var + p;
  if (starts("/seeds")) return p;
  if (starts("/name")) return var + "/name";
  return "/base_job" + p;
}

}  // namespace

std::span<const ExperimentMetricInfo> experiment_metrics() {
  return {kMetrics, std::size(kMetrics)};
}

const ExperimentMetricInfo* find_experiment_metric(std::string_view name) {
  for (const auto& m : kMetrics)
    if (m.name == name) return &m;
  return nullptr;
}

std::vector<std::string> ExperimentSpec::scenario_names() const {
  std::vector<std::string> out;
  for (const char* list : {"scenarios", "validation_scenarios"}) {
    const auto it = base_job.find(list);
    if (it == base_job.end() || !it->is_array()) {
      if (std::string(list) == "scenarios" && it == base_job.end()) out.push_back("nominal");
      continue;
    }
    for (const auto& s : *it)
      if (s.is_object() && s.contains("name") && s["name"].is_string())
        out.push_back(s["name"].get<std::string>());
  }
  return out;
}

json ExperimentSpec::variant_job(std::size_t i) const {
  const ExperimentVariant& v = variants.at(i);
  json job = base_job.is_object() ? base_job : json::object();
  std::string job_name = slug(name + "-" + v.name);
  if (job_name.size() > 64) job_name.resize(64);
  job["name"] = job_name;
  job["controller"] = v.controller;
  if (v.tuned()) job["optimizers"] = json::array({v.optimizer});
  if (!v.rbf_fit.is_null()) job["rbf_fit"] = v.rbf_fit;
  job["seeds"] = seeds;
  return job;
}

ExperimentSpec parse_experiment(const json& doc, const std::string& file) {
  std::vector<JobIssue> issues;
  ExperimentSpec spec;
  Reader top(doc, "", &issues, kTopFields);
  if (!top.ok()) throw JobError(file, issues);
  spec.name = top.str("experiment", true);
  if (!spec.name.empty() && !folder_safe(spec.name))
    top.issue("/experiment",
              "must start with a letter or digit and contain only letters, digits, '_', '.', "
              "'-' (at most 64), got \"" +
                  spec.name + "\"");
  spec.title = top.str("title", true);
  spec.paper = top.str("paper", true);
  top.str("description", false);
  if (const json* s = top.get("seeds", false)) {
    spec.seeds.clear();
    if (!s->is_array() || s->empty()) {
      top.issue("/seeds", "must be a non-empty array of distinct integers >= 0");
    } else {
      std::set<std::uint64_t> seen;
      for (std::size_t k = 0; k < s->size(); ++k) {
        const json& x = (*s)[k];
        if (!x.is_number_unsigned()) {
          top.issue("/seeds/" + std::to_string(k), "must be an integer >= 0");
          continue;
        }
        if (!seen.insert(x.get<std::uint64_t>()).second)
          top.issue("/seeds/" + std::to_string(k), "duplicate seed " + x.dump());
        spec.seeds.push_back(x.get<std::uint64_t>());
      }
    }
  }
  if (const json* b = top.get("base_job", true)) {
    if (!b->is_object()) {
      top.issue("/base_job", "must be an object (a job without controller and optimizers)");
    } else {
      spec.base_job = *b;
      for (const char* k : {"controller", "optimizers", "seeds", "name"})
        if (b->contains(k))
          top.issue(std::string("/base_job/") + k,
                    std::string("is set by the experiment (") +
                        (std::string(k) == "seeds" ? "top-level seeds" : "per variant") +
                        "); remove it from base_job");
    }
  }
  const std::vector<std::string> signals = {"along_track", "lateral", "joint1"};
  spec.feedback_error = top.str("feedback_error", false, spec.feedback_error);
  if (std::find(signals.begin(), signals.end(), spec.feedback_error) == signals.end())
    top.issue("/feedback_error", one_of(spec.feedback_error, signals));
  spec.steady_window = top.number("steady_window", spec.steady_window, 0.0, 600.0, true);
  spec.settle_fraction = top.number("settle_fraction", spec.settle_fraction, 0.0, 0.5, true);

  // Variants.
  std::set<std::string> variant_names;
  if (const json* vs = top.get("variants", true)) {
    if (!vs->is_array() || vs->empty())
      top.issue("/variants", "must be a non-empty array");
    else
      for (std::size_t i = 0; i < vs->size(); ++i) {
        const std::string p = "/variants/" + std::to_string(i);
        Reader r((*vs)[i], p, &issues,
                 {"name", "description", "controller", "optimizer", "rbf_fit"});
        if (!r.ok()) continue;
        ExperimentVariant v;
        v.name = r.str("name", true);
        v.description = r.str("description", false);
        if (!v.name.empty() && !variant_names.insert(v.name).second)
          r.issue("/name", "duplicate variant name \"" + v.name + "\"");
        if (const json* c = r.get("controller", true)) v.controller = *c;
        if (const json* o = r.get("optimizer", false)) {
          if (!o->is_object())
            r.issue("/optimizer", "must be an object (a job optimizer)");
          else
            v.optimizer = *o;
        }
        if (const json* f = r.get("rbf_fit", false)) v.rbf_fit = *f;
        spec.variants.push_back(std::move(v));
      }
  }
  // Each variant's job, validated by the job validator; pointers mapped back.
  if (spec.base_job.is_object()) {
    std::set<std::pair<std::string, std::string>> seen;
    for (std::size_t i = 0; i < spec.variants.size(); ++i) {
      if (spec.variants[i].controller.is_null()) continue;
      for (const JobIssue& ji : validate(spec.variant_job(i), file)) {
        const JobIssue mapped{map_job_pointer(ji.pointer, i, spec.variants[i]), ji.message};
        if (seen.insert({mapped.pointer, mapped.message}).second) issues.push_back(mapped);
      }
    }
  }
  const std::vector<std::string> scenarios = spec.scenario_names();
  auto check_scenario = [&](Reader& r, const std::string& key, const std::string& value) {
    if (!value.empty() && std::find(scenarios.begin(), scenarios.end(), value) == scenarios.end())
      r.issue("/" + key, "no scenario \"" + value + "\" in base_job; " + one_of(value, scenarios));
  };
  auto check_variant = [&](Reader& r, const std::string& key, const std::string& value) {
    if (!value.empty() && !variant_names.count(value))
      r.issue("/" + key, "no variant named \"" + value + "\"; " +
                             one_of(value, {variant_names.begin(), variant_names.end()}));
  };
  std::vector<std::string> metric_names;
  for (const auto& m : kMetrics) metric_names.emplace_back(m.name);
  auto check_metric = [&](Reader& r, const std::string& value) {
    if (!value.empty() && !find_experiment_metric(value))
      r.issue("/metric", one_of(value, metric_names));
  };

  // Cells.
  std::set<std::string> cell_keys;
  if (const json* cs = top.get("cells", true)) {
    if (!cs->is_array() || cs->empty())
      top.issue("/cells", "must be a non-empty array");
    else
      for (std::size_t i = 0; i < cs->size(); ++i) {
        Reader r((*cs)[i], "/cells/" + std::to_string(i), &issues,
                 {"variant", "scenario", "metric", "paper", "source", "note"});
        if (!r.ok()) continue;
        ExperimentCell c;
        c.variant = r.str("variant", true);
        c.scenario = r.str("scenario", true);
        c.metric = r.str("metric", true);
        c.source = r.str("source", true);
        c.note = r.str("note", false);
        check_variant(r, "variant", c.variant);
        check_scenario(r, "scenario", c.scenario);
        check_metric(r, c.metric);
        if (const json* pv = r.get("paper", true)) {
          if (pv->is_number() && std::isfinite(pv->get<double>()))
            c.paper = pv->get<double>();
          else if (!pv->is_null())
            r.issue("/paper",
                    "must be a finite number, or null when the paper does not report "
                    "the cell");
        }
        if (!cell_keys.insert(c.variant + "\n" + c.scenario + "\n" + c.metric).second)
          r.issue("", "duplicate cell (" + c.variant + ", " + c.scenario + ", " + c.metric + ")");
        spec.cells.push_back(std::move(c));
      }
  }
  // Claims.
  if (const json* cl = top.get("claims", false)) {
    if (!cl->is_array())
      top.issue("/claims", "must be an array");
    else
      for (std::size_t i = 0; i < cl->size(); ++i) {
        Reader r((*cl)[i], "/claims/" + std::to_string(i), &issues,
                 {"scenario", "metric", "best", "direction", "source"});
        if (!r.ok()) continue;
        ExperimentClaim c;
        c.scenario = r.str("scenario", true);
        c.metric = r.str("metric", true);
        c.best = r.str("best", true);
        c.direction = r.str("direction", true);
        c.source = r.str("source", true);
        check_scenario(r, "scenario", c.scenario);
        check_metric(r, c.metric);
        check_variant(r, "best", c.best);
        if (!c.direction.empty() && c.direction != "lowest" && c.direction != "highest")
          r.issue("/direction", one_of(c.direction, {"lowest", "highest"}));
        bool has_cells = false;
        for (const auto& cell : spec.cells)
          has_cells |=
              cell.scenario == c.scenario && cell.metric == c.metric && cell.variant == c.best;
        if (!c.best.empty() && !c.scenario.empty() && !c.metric.empty() && !has_cells)
          r.issue("", "no cell (" + c.best + ", " + c.scenario + ", " + c.metric +
                          "): a claim ranks the variants of the cells of its scenario and metric");
        spec.claims.push_back(std::move(c));
      }
  }
  // Plots.
  std::set<std::string> files;
  const std::vector<std::string> kinds = {"error", "position", "x_speed", "bars"};
  if (const json* ps = top.get("plots", true)) {
    if (!ps->is_array() || ps->empty())
      top.issue("/plots", "must be a non-empty array");
    else
      for (std::size_t i = 0; i < ps->size(); ++i) {
        Reader r((*ps)[i], "/plots/" + std::to_string(i), &issues,
                 {"file", "figure", "kind", "title", "scenarios", "metric", "log_y"});
        if (!r.ok()) continue;
        ExperimentPlot p;
        p.file = r.str("file", true);
        p.figure = r.str("figure", true);
        p.kind = r.str("kind", true);
        p.title = r.str("title", true);
        if (!p.file.empty() && (!folder_safe(p.file) || p.file.size() < 5 ||
                                p.file.substr(p.file.size() - 4) != ".svg"))
          r.issue("/file",
                  "must be a plain file name ending in .svg (letters, digits, '_', '.', "
                  "'-'), got \"" +
                      p.file + "\"");
        if (!p.file.empty() && !files.insert(p.file).second)
          r.issue("/file", "duplicate plot file \"" + p.file + "\"");
        if (!p.kind.empty() && std::find(kinds.begin(), kinds.end(), p.kind) == kinds.end())
          r.issue("/kind", one_of(p.kind, kinds));
        if (const json* s = r.get("scenarios", true)) {
          if (!s->is_array() || s->empty())
            r.issue("/scenarios", "must be a non-empty array");
          else
            for (std::size_t k = 0; k < s->size(); ++k) {
              if (!(*s)[k].is_string()) {
                r.issue("/scenarios/" + std::to_string(k), "must be a string");
                continue;
              }
              p.scenarios.push_back((*s)[k].get<std::string>());
              check_scenario(r, "scenarios/" + std::to_string(k), p.scenarios.back());
            }
          if (p.kind != "bars" && p.scenarios.size() > 1)
            r.issue("/scenarios", "a \"" + p.kind + "\" plot shows one scenario, got " +
                                      std::to_string(p.scenarios.size()));
        }
        if (p.kind == "bars") {
          p.metric = r.str("metric", true);
          check_metric(r, p.metric);
        } else if (r.get("metric", false)) {
          r.issue("/metric", "only a \"bars\" plot takes a metric");
        }
        if (const json* l = r.get("log_y", false)) {
          if (!l->is_boolean())
            r.issue("/log_y", "must be true or false");
          else
            p.log_y = l->get<bool>();
        }
        spec.plots.push_back(std::move(p));
      }
  }
  // Choices.
  if (const json* ch = top.get("choices", true)) {
    if (!ch->is_array() || ch->empty())
      top.issue("/choices", "must be a non-empty array");
    else
      for (std::size_t i = 0; i < ch->size(); ++i) {
        Reader r((*ch)[i], "/choices/" + std::to_string(i), &issues, {"what", "choice", "reason"});
        if (!r.ok()) continue;
        spec.choices.push_back({r.str("what", true), r.str("choice", true), r.str("reason", true)});
      }
  }
  if (!issues.empty()) throw JobError(file, issues);
  return spec;
}

}  // namespace jobs
