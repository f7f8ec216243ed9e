#include "results/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <tuple>

#include "plant/model_json.hpp"
#include "results/export.hpp"
#include "results/html.hpp"
#include "results/number_format.hpp"
#include "results/record.hpp"
#include "results/stats.hpp"
#include "results/svg_plot.hpp"

namespace results {
using nlohmann::json;

namespace {

std::string text(const json& j) {
  if (j.is_string()) return j.get<std::string>();
  if (j.is_number()) return human(j.get<double>(), 6);
  if (j.is_null()) return "-";
  return j.dump();
}

std::vector<double> row_of(const tuner::Trace& t, const tuner::TraceRows& m, int r) {
  const auto s = t.row(m, r);
  return {s.begin(), s.end()};
}

std::vector<double> head(const std::vector<double>& v, int n) {
  return {v.begin(),
          v.begin() + std::min<std::ptrdiff_t>(n, static_cast<std::ptrdiff_t>(v.size()))};
}

std::string channel_name(const json& record, int c) {
  const json::json_pointer ptr("/controller/channels");
  if (record.contains(ptr) && c < static_cast<int>(record[ptr].size()))
    return record[ptr][static_cast<size_t>(c)].get<std::string>();
  return "channel " + std::to_string(c + 1);
}

// Channels [c0, c1) of a trace row block in one plot; `limits` (per channel, empty = none):
// dashed +-limit lines in each channel's colour.
std::string channel_plot(const json& record, const tuner::Trace& t, const tuner::TraceRows& m,
                         int c0, int c1, const std::string& title, const std::string& ylabel,
                         const std::vector<double>& limits = {}) {
  svg::Plot p;
  p.title = title;
  p.x.label = "time (s)";
  p.y.label = ylabel;
  p.width = 540;
  const std::vector<double> time(t.t.begin(), t.t.begin() + t.samples);
  c1 = std::min({c1, static_cast<int>(m.rows()), t.nv});
  if (time.empty() || c0 >= c1) return "";
  for (int c = c0; c < c1; ++c) {
    const std::string colour = svg::palette()[static_cast<size_t>(c - c0) % svg::palette().size()];
    p.lines.push_back({channel_name(record, c), time, row_of(t, m, c), colour});
    const double L = c < static_cast<int>(limits.size()) ? limits[static_cast<size_t>(c)] : NAN;
    if (std::isfinite(L)) {
      const std::vector<double> ends = {time.front(), time.back()};
      p.lines.push_back({c == c0 ? "torque limits (dashed)" : "", ends, {L, L}, colour, true, 1.0});
      p.lines.push_back({"", ends, {-L, -L}, colour, true, 1.0});
    }
  }
  return svg::render(p);
}

// Torque limit of every channel from the record's resolved plant (empty if unavailable).
// The record's resolved plant, or nullopt when it has none (or an invalid one).
std::optional<plant::Model> record_plant(const json& record) {
  try {
    const json::json_pointer ptr("/job_resolved/plant");
    if (!record.contains(ptr)) return std::nullopt;
    std::vector<plant::ModelIssue> issues;
    const plant::ModelDescription d = plant::description_from_json(record[ptr], "", &issues);
    if (!issues.empty()) return std::nullopt;
    return plant::Model(d);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::vector<double> torque_limits(const json& record) {
  const std::optional<plant::Model> m = record_plant(record);
  if (!m) return {};
  return {m->torque_limits().data(), m->torque_limits().data() + m->nv()};
}

// Display group (with its rank in the table) and unit of a rollout metric
// (tuner::Metrics::to_map() names, docs/metrics.md).
struct MetricGroup {
  int rank;
  std::string group, unit;
};

MetricGroup metric_group(const std::string& n) {
  auto starts = [&](const char* p) { return n.rfind(p, 0) == 0; };
  auto ends = [&](const char* x) {
    const std::string e(x);
    return n.size() >= e.size() && n.compare(n.size() - e.size(), e.size(), e) == 0;
  };
  const std::string e = starts("joint_") || n == "wheel_rmse" ? "rad" : "m";
  std::string unit = ends("_iae")    ? e + " s"
                     : ends("_ise")  ? e + "^2 s"
                     : ends("_itae") ? e + " s^2"
                                     : e;
  if (starts("joint_")) return {1, "arm joints", unit};
  if (starts("ee_")) return {2, "end effector", unit};
  if (n == "wheel_rmse" || starts("base_") || starts("lateral_") || starts("along_track_"))
    return {3, "base", unit};
  if (n == "rise_time" || n == "settling_time") return {4, "step response", "s"};
  if (n == "overshoot_percent") return {4, "step response", "%"};
  if (n == "duration") return {6, "run", "s"};
  unit = n == "effort"        ? "N^2 m^2 s"
         : n == "peak_torque" ? "N m"
         : n == "chattering"  ? "N m/s"
                              : "-";
  return {5, "actuators", unit};
}

std::string metrics_tables(const json& run, const char* key, const std::string& caption) {
  const json scores = run.value(key, json::array());
  if (scores.empty()) return "<p class=\"note\">No " + svg::escape(caption) + " scenarios.</p>\n";
  // The objective's terms, marked in the table (from the run's diagnostics).
  std::map<std::string, double> terms;
  const json d = run.value("diagnostics", json());
  if (d.is_object())
    for (const auto& t : d.value("terms", json::array()))
      terms[t.value("metric", std::string())] = t.value("weight", 0.0);
  std::vector<std::string> headers = {"group", "metric", "unit"};
  for (const auto& s : scores) headers.push_back(s.value("scenario", std::string("?")));
  std::vector<std::vector<std::string>> rows;
  auto add = [&](const std::string& group, const std::string& name, const std::string& unit,
                 auto get) {
    std::vector<std::string> r = {group, name, unit};
    for (const auto& s : scores) r.push_back(get(s));
    rows.push_back(r);
  };
  add("result", "cost", "-", [](const json& s) { return text(s.value("cost", json())); });
  add("result", "completed", "",
      [](const json& s) { return s.value("completed", false) ? "yes" : "no"; });
  add("result", "stop reason", "",
      [](const json& s) { return text(s.value("stop_reason", json())); });
  add("result", "controller fallbacks", "steps",
      [](const json& s) { return text(s.value("controller_fallbacks", json())); });
  // Metrics by group, the objective's terms first within their group, each with its unit.
  std::vector<std::tuple<int, int, std::string>> names;  // group rank, 0 = term, name
  for (const auto& s : scores) {
    const json metrics = s.value("metrics", json::object());
    for (const auto& [k, v] : metrics.items()) {
      const auto entry = std::make_tuple(metric_group(k).rank, terms.count(k) ? 0 : 1, k);
      if (std::find(names.begin(), names.end(), entry) == names.end()) names.push_back(entry);
    }
  }
  std::sort(names.begin(), names.end());
  for (const auto& [rank, not_term, n] : names) {
    const MetricGroup g = metric_group(n);
    const std::string label =
        not_term ? n : n + " (objective term, weight " + human(terms[n], 3) + ")";
    add(g.group, label, g.unit, [&](const json& s) {
      const json m = s.value("metrics", json::object());
      return m.contains(n) ? text(m[n]) : std::string("-");
    });
  }
  return "<h3>" + svg::escape(caption) + "</h3>\n" + html_table(headers, rows);
}

std::string verdict_section(const json& run) {
  std::string b = "<section id=\"verdict\"><h2>Verdict</h2>\n";
  const json d = run.value("diagnostics", json());
  if (!d.is_object()) {
    return b +
           "<p class=\"note\">No diagnostics for this run (interrupted, or a record "
           "written before diagnostics existed).</p>\n</section>\n";
  }
  const bool pass = d.value("pass", false);
  const json flags = d.value("flags", json::array());
  size_t warnings = 0;
  for (const auto& f : flags) warnings += f.value("severity", std::string()) == "warning";
  b += std::string("<p class=\"verdict ") + (pass ? "pass" : "fail") + "\">" +
       (pass ? "Passes every deployability check"
             : std::to_string(warnings) +
                   " deployability warning(s): read them before using "
                   "these gains") +
       "</p>\n";
  if (!flags.empty()) {
    b += "<ul>\n";
    for (const auto& f : flags)
      b += "<li class=\"" + svg::escape(f.value("severity", std::string())) + "\"><b>" +
           svg::escape(f.value("severity", std::string())) + "</b> (" +
           svg::escape(f.value("code", std::string())) +
           "): " + svg::escape(f.value("message", std::string())) + "<span class=\"advice\">" +
           svg::escape(f.value("advice", std::string())) + "</span></li>\n";
    b += "</ul>\n";
  }
  // Costs: tuned against the untuned defaults and the reference controller.
  b += "<h3>Cost of the tuned gains against the defaults and the reference controller</h3>\n";
  b += html_table({"scenarios", "tuned", "untuned defaults", "reference controller"},
                  {{"tuning", text(d.value("tuning_cost", json())),
                    text(d.value("default_tuning_cost", json())),
                    text(d.value("reference_tuning_cost", json()))},
                   {"held-out", text(d.value("validation_cost", json())),
                    text(d.value("default_validation_cost", json())),
                    text(d.value("reference_validation_cost", json()))}});
  b += "<p class=\"note\">With normalisation a cost of 1 means as good as the reference "
       "controller on that scenario. Held-out / tuning = " +
       svg::escape(text(d.value("heldout_ratio", json()))) + ".</p>\n";
  {
    std::vector<std::vector<std::string>> rows;
    for (const auto& sc : d.value("scenarios", json::array()))
      rows.push_back(
          {sc.value("scenario", std::string()), sc.value("held_out", false) ? "held out" : "tuning",
           text(sc.value("cost", json())), text(sc.value("default_cost", json())),
           text(sc.value("reference_cost", json())), text(sc.value("excitation_ratio", json())),
           sc.value("completed", true) ? "" : sc.value("stop_reason", std::string())});
    const json excitation = d.value("thresholds", json::object()).value("excitation", json());
    if (!rows.empty())
      b += html_table({"scenario", "set", "tuned", "untuned defaults", "reference controller",
                       "excitation ratio", "stopped early"},
                      rows);
    if (!rows.empty() && excitation.is_number())
      b += "<p class=\"note\">Excitation ratio: the tuned gains' error terms with Gaussian noise "
           "of " +
           svg::escape(text(excitation)) +
           " rad on every wheel and joint angle over those without (the excitation check, "
           "docs/metrics.md; above 2 the loop is unstable there).</p>\n";
  }
  // The objective and the reference it normalises by: raw values per scenario.
  const json terms = d.value("terms", json::array());
  const std::string ref = d.value("reference_controller", std::string());
  if (!terms.empty()) {
    std::string list;
    for (const auto& t : terms)
      list += (list.empty() ? "" : ", ") + t.value("metric", std::string()) + " (weight " +
              text(t.value("weight", json())) + ")";
    std::string pens;
    for (const auto& p : d.value("penalties", json::array()))
      pens += (pens.empty() ? "" : ", ") + p.value("name", std::string()) + " (threshold " +
              text(p.value("threshold", json())) + ", weight " + text(p.value("weight", json())) +
              ")";
    b += "<h3>Objective</h3>\n<p>Terms: " + svg::escape(list) + ". " +
         (ref.empty() ? std::string("Raw weighted sum (no normalisation).")
                      : "Each term is divided by the reference controller <b>" + svg::escape(ref) +
                            "</b>'s value on the same scenario (at least the term's floor), "
                            "the sum by the sum of the weights.") +
         " Hinge penalties: " + svg::escape(pens.empty() ? std::string("none") : pens) + ".</p>\n";
    std::vector<std::vector<std::string>> rows;
    for (const auto& sc : d.value("scenarios", json::array()))
      for (const auto& t : sc.value("reference_terms", json::array())) {
        const bool unexcited = std::abs(t.value("reference", 0.0)) < t.value("floor", 0.0);
        rows.push_back({sc.value("scenario", std::string()) +
                            (sc.value("held_out", false) ? " (held out)" : ""),
                        t.value("metric", std::string()), text(t.value("reference", json())),
                        text(t.value("floor", json())), unexcited ? "not excited" : ""});
      }
    if (!rows.empty())
      b += html_table({"scenario", "term", ref + " value (metric unit)", "floor", ""}, rows);
  }
  // Parameters in their bounds.
  const json params = d.value("parameters", json::array());
  if (!params.empty()) {
    b += "<h3>Tuned parameters in their bounds</h3>\n<table>\n<tr><th>parameter</th>"
         "<th>value</th><th>lower</th><th>upper</th><th>scale</th><th>where in the range</th>"
         "</tr>\n";
    for (const auto& p : params) {
      const double pos = p.value("position", 0.5);
      char left[32];
      std::snprintf(left, sizeof left, "%.1f", std::clamp(pos, 0.0, 1.0) * 100.0 * 0.98);
      b += "<tr><td>" + svg::escape(p.value("name", std::string())) + "</td><td class=\"num\">" +
           svg::escape(text(p.value("value", json()))) + "</td><td class=\"num\">" +
           svg::escape(text(p.value("lower", json()))) + "</td><td class=\"num\">" +
           svg::escape(text(p.value("upper", json()))) + "</td><td>" +
           (p.value("log_scale", false) ? "log" : "linear") + "</td><td><span class=\"range" +
           (p.value("near_bound", false) ? " edge" : "") + "\"><i style=\"left:" + left +
           "%\"></i></span></td></tr>\n";
    }
    b += "</table>\n";
  }
  // Actuator figures per scenario and channel.
  std::vector<std::vector<std::string>> rows;
  for (const auto& sc : d.value("scenarios", json::array()))
    for (const auto& c : sc.value("channels", json::array()))
      rows.push_back(
          {sc.value("scenario", std::string()) + (sc.value("held_out", false) ? " (held out)" : ""),
           c.value("channel", std::string()), text(c.value("saturation_fraction", json())),
           text(c.value("peak_ratio", json())), text(c.value("peak_velocity_ratio", json())),
           text(c.value("total_variation_per_s", json())),
           text(c.value("reversal_fraction", json()))});
  if (!rows.empty()) {
    b += "<h3>Actuators of the tuned gains</h3>\n";
    b += html_table({"scenario", "channel", "time at limit (-)", "peak command / limit (-)",
                     "peak speed / rated speed (-; 0: none rated)", "torque variation (N m/s)",
                     "reversal fraction (-)"},
                    rows);
  }
  return b + "</section>\n";
}

}  // namespace

std::string render_report_html(const json& record, const ReportInputs& in) {
  const json runs = record.value("runs", json::array());
  const std::string job_name = record.contains("job_resolved") && record["job_resolved"].is_object()
                                   ? record["job_resolved"].value("name", std::string("job"))
                                   : std::string("job");
  const std::string title = in.title.empty() ? "Tuning report: " + job_name : in.title;
  std::string b = "<h1>" + svg::escape(title) + "</h1>\n";

  // Summary.
  b += "<section id=\"summary\">\n";
  const size_t best = runs.empty() ? 0 : best_run_index(record);
  const json best_run = runs.empty() ? json::object() : runs[best];
  const std::string controller =
      record.contains("controller") ? record["controller"].value("type", std::string("?")) : "?";
  b += "<p>Controller <b>" + svg::escape(controller) + "</b>; " + std::to_string(runs.size()) +
       " run(s). ";
  if (!runs.empty())
    b += "Best run: <b>" + svg::escape(best_run.value("optimizer", std::string("?"))) +
         "</b>, seed " + svg::escape(text(best_run.value("seed", json()))) + ", tuning cost " +
         svg::escape(text(best_run.value("tuning_cost", json()))) + ", held-out cost " +
         svg::escape(text(best_run.value("validation_cost", json()))) + ".";
  if (!in.run_folder.empty()) b += " Run folder <code>" + svg::escape(in.run_folder) + "</code>.";
  b += "</p>\n</section>\n";

  // Verdict: the deployability diagnostics of the best run (tuner/diagnostics.hpp).
  b += verdict_section(best_run);

  // Best gains.
  b += "<section id=\"gains\"><h2>Best gains</h2>\n";
  if (!runs.empty() && record.contains("controller")) {
    try {
      const GainSet g = gain_set_from_record(record, "", std::nullopt, in.run_folder);
      std::vector<std::vector<std::string>> rows;
      for (const auto& p : g.parameters)
        rows.push_back({p.name, shortest(p.value), p.unit, p.tuned ? "yes" : "no", p.description});
      b += html_table({"parameter", "value", "unit", "tuned", "description"}, rows);
    } catch (const std::exception& e) {
      b += "<p class=\"note\">Gains unavailable: " + svg::escape(e.what()) + "</p>\n";
    }
  } else {
    std::vector<std::vector<std::string>> rows;
    const json tuned = best_run.value("best_tuned", json::object());
    for (const auto& [k, v] : tuned.items()) rows.push_back({k, text(v)});
    b += html_table({"parameter", "value"}, rows);
  }
  b += "</section>\n";

  // Runs.
  b += "<section id=\"runs\"><h2>Runs</h2>\n";
  {
    std::vector<std::vector<std::string>> rows;
    for (const auto& r : runs) {
      const json s = r.value("summary", json::object());
      rows.push_back({text(r.value("optimizer", json())), text(r.value("seed", json())),
                      text(r.value("tuning_cost", json())),
                      text(r.value("validation_cost", json())), text(s.value("best_cost", json())),
                      text(s.value("evaluations", json())), text(s.value("wall_time_s", json())),
                      text(s.value("termination", json()))});
    }
    b += html_table({"optimizer", "seed", "tuning cost", "held-out cost", "search best cost",
                     "evaluations", "wall time (s)", "termination"},
                    rows);
  }
  b += "</section>\n";

  // Convergence.
  b += "<section id=\"convergence\"><h2>Convergence</h2>\n";
  {
    std::vector<std::string> labels;
    std::map<std::string, std::vector<History>> histories;
    for (const auto& r : runs) {
      const std::string label = r.value("optimizer", std::string("?"));
      if (!histories.count(label)) labels.push_back(label);
      History h;
      for (const auto& e : r.value("summary", json::object()).value("history", json::array()))
        h.emplace_back(e.value("evaluations", std::int64_t{0}),
                       record_number(e.value("best_cost", json())));
      histories[label].push_back(h);
    }
    std::vector<std::pair<std::string, AnytimeCurve>> curves;
    for (const auto& l : labels) curves.emplace_back(l, anytime_curve(histories[l]));
    b += "<div class=\"plots\">" +
         anytime_plot(curves, "Best cost vs evaluations (median over seeds, min-max band)", 1100,
                      380) +
         "</div>\n";
  }
  b += "</section>\n";

  // Tracking, errors, torques.
  std::string tracking, errors, torques;
  const std::vector<double> limits = torque_limits(record);
  const std::optional<plant::Model> plant_model = record_plant(record);
  const bool all_revolute = !plant_model || plant_model->all_revolute();
  for (const auto& st : in.traces) {
    if (!st.trace || st.trace->samples < 1) continue;
    const tuner::Trace& t = *st.trace;
    const std::string name = st.scenario + (st.held_out ? " (held out)" : "");
    const std::vector<double> time(t.t.begin(), t.t.begin() + t.samples);
    std::string plots;
    const bool mobile = t.nq > t.nv && t.base_ref.rows() >= 2 && t.q.rows() >= 2;
    if (mobile) {
      svg::Plot p;
      p.title = "Base path: " + name;
      p.x.label = "x (m)";
      p.y.label = "y (m)";
      p.equal_aspect = true;
      p.width = 540;
      p.lines.push_back(
          {"actual", row_of(t, t.q, 0), row_of(t, t.q, 1), svg::palette()[0], false, 2.4});
      p.lines.push_back(
          {"desired", row_of(t, t.base_ref, 0), row_of(t, t.base_ref, 1), "#000000", true, 1.4});
      plots += svg::render(p);
    }
    svg::Plot e;
    e.title = "End-effector error: " + name;
    e.x.label = "time (s)";
    e.y.label = "|p_ee - p_task| (m)";
    e.width = 540;
    e.lines.push_back({"end effector", time, head(t.ee_error, t.samples), svg::palette()[1]});
    if (mobile && !t.lateral.empty())
      e.lines.push_back({"base lateral", time, head(t.lateral, t.samples), svg::palette()[2]});
    plots += svg::render(e);
    tracking += "<h3>" + svg::escape(name) + "</h3>\n<div class=\"plots\">" + plots + "</div>\n";
    // One panel per channel group (wheels, arm joints): each with its own scale.
    const int w = mobile ? 2 : 0;
    errors +=
        channel_plot(record, t, t.error, 0, w, "Wheel errors q_ref - q: " + name, "error (rad)");
    errors += channel_plot(record, t, t.error, w, t.nv, "Joint errors q_ref - q: " + name,
                           all_revolute ? "error (rad)" : "error (rad; m for sliding joints)");
    torques += channel_plot(record, t, t.tau_applied, 0, w, "Wheel torques: " + name,
                            "torque (N m)", limits);
    torques +=
        channel_plot(record, t, t.tau_applied, w, t.nv, "Joint torques: " + name,
                     all_revolute ? "torque (N m)" : "torque (N m; N for sliding joints)", limits);
  }
  const std::string none = "<p class=\"note\">No trace of the best gains was recorded.</p>\n";
  b += "<section id=\"tracking\"><h2>Tracking of the best gains</h2>\n" +
       (tracking.empty() ? none : tracking) + "</section>\n";
  auto wrap = [](const std::string& svgs) { return "<div class=\"plots\">" + svgs + "</div>\n"; };
  b += "<section id=\"errors\"><h2>Errors over time</h2>\n" +
       (errors.empty() ? none : wrap(errors)) + "</section>\n";
  b += "<section id=\"torques\"><h2>Torques over time</h2>\n" +
       (torques.empty() ? none : wrap(torques)) + "</section>\n";

  // Metrics.
  b += "<section id=\"metrics\"><h2>Metrics of the best gains</h2>\n";
  b += metrics_tables(best_run, "tuning", "Tuning scenarios");
  b += metrics_tables(best_run, "validation", "Held-out scenarios");
  b += "</section>\n";

  // Provenance.
  b += "<section id=\"provenance\"><h2>Provenance</h2>\n";
  {
    std::vector<std::vector<std::string>> rows;
    const json provenance = record.value("provenance", json::object());
    for (const auto& [k, v] : provenance.items()) rows.push_back({k, text(v)});
    if (!in.run_folder.empty()) rows.push_back({"run_folder", in.run_folder});
    b += html_table({"field", "value"}, rows);
  }
  b += "</section>\n";

  return html_page(title, b);
}

}  // namespace results
