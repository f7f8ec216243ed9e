#include "results/compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>
#include <tuple>

#include "results/html.hpp"
#include "results/number_format.hpp"
#include "results/record.hpp"
#include "results/svg_plot.hpp"

namespace results {
using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json num(double v) {
  if (std::isfinite(v)) return v;
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

std::string pad(const std::string& s, size_t w, bool right) {
  if (s.size() >= w) return s;
  return right ? std::string(w - s.size(), ' ') + s : s + std::string(w - s.size(), ' ');
}

std::string table(const std::vector<std::string>& head,
                  const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> w(head.size());
  for (size_t c = 0; c < head.size(); ++c) w[c] = head[c].size();
  for (const auto& r : rows)
    for (size_t c = 0; c < r.size() && c < w.size(); ++c) w[c] = std::max(w[c], r[c].size());
  auto line = [&](const std::vector<std::string>& r) {
    std::string s;
    for (size_t c = 0; c < head.size(); ++c)
      s += (c ? "  " : "") + pad(c < r.size() ? r[c] : "", w[c], c > 0);
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s + "\n";
  };
  std::string out = line(head);
  size_t total = 0;
  for (size_t c = 0; c < w.size(); ++c) total += w[c] + (c ? 2 : 0);
  out += std::string(total, '-') + "\n";
  for (const auto& r : rows) out += line(r);
  return out;
}

std::string p_text(double p) {
  char buf[32];
  if (p < 1e-4)
    std::snprintf(buf, sizeof buf, "%.2e", p);
  else
    std::snprintf(buf, sizeof buf, "%.4f", p);
  return buf;
}

// A table cell for a number: "n/a" for an undefined one.
std::string cell(double v, int digits = 6) {
  return std::isnan(v) ? std::string("n/a") : human(v, digits);
}

}  // namespace

std::string a12_magnitude(double a12) {
  const double d = std::abs(a12 - 0.5);
  if (d < 0.06) return "negligible";
  if (d < 0.14) return "small";
  if (d < 0.21) return "medium";
  return "large";
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  const size_t m = p.size();
  std::vector<size_t> order(m);
  for (size_t i = 0; i < m; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  std::vector<double> out(m);
  double running = 0.0;
  for (size_t r = 0; r < m; ++r) {
    running = std::max(running, std::min(1.0, static_cast<double>(m - r) * p[order[r]]));
    out[order[r]] = running;
  }
  return out;
}

Comparison compare_records(const std::vector<std::pair<std::string, json>>& records,
                           const CompareOptions& options) {
  Comparison cmp;
  std::string controller_type, controller_source;
  double penalty = std::numeric_limits<double>::infinity();
  // Records of different problems are not comparable without saying so. The problem is the
  // resolved job without what only says how to run it (seeds, threads, output folder): runs
  // of one job made with different --seed are one problem; a different budget is another.
  auto problem_of = [](const json& record) {
    json j = record.value("job_resolved", json::object());
    if (j.is_object())
      for (const char* k : {"seeds", "threads", "outputs"}) j.erase(k);
    return j.dump();
  };
  auto name_of = [](const json& record) {
    const json::json_pointer n("/job_resolved/name");
    return record.contains(n) && record[n].is_string() ? record[n].get<std::string>()
                                                       : std::string("?");
  };
  auto budget_of = [](const json& record) {
    const json::json_pointer b("/job_resolved/budget/evaluations");
    return record.contains(b) ? record[b].dump() : std::string("?");
  };
  // Distinct problems in order of first appearance, with their job names.
  std::vector<std::pair<std::string, std::string>> problems;
  for (const auto& [label, record] : records) {
    const std::string pr = problem_of(record);
    if (std::any_of(problems.begin(), problems.end(), [&](const auto& p) { return p.first == pr; }))
      continue;
    problems.emplace_back(pr, name_of(record));
    if (problems.size() > 1 && !options.allow_mixed)
      throw std::invalid_argument(
          "compare: " + label + " comes from job '" + name_of(record) + "' (budget " +
          budget_of(record) + ") but " + records.front().first + " from another problem: job '" +
          name_of(records.front().second) + "' (budget " + budget_of(records.front().second) +
          "): compare runs of one job, or pass --allow-mixed to group them per job");
  }
  const bool mixed = problems.size() > 1;
  // Group label of a record: its job name, with "#k" when two problems share the name.
  auto group_of = [&](const json& record) {
    const std::string pr = problem_of(record), n = name_of(record);
    int same_name = 0, index = 0;
    for (const auto& [problem, name] : problems) {
      if (name != n) continue;
      ++same_name;
      if (problem == pr) index = same_name;
    }
    return same_name > 1 ? n + "#" + std::to_string(index) : n;
  };
  for (const auto& [label, record] : records) {
    cmp.sources.push_back(label);
    const json::json_pointer type_ptr("/controller/type");
    if (record.contains(type_ptr)) {
      const std::string t = record[type_ptr].get<std::string>();
      if (controller_type.empty()) {
        controller_type = t;
        controller_source = label;
      } else if (t != controller_type) {
        throw std::invalid_argument("compare: " + label + " tunes controller '" + t + "' but " +
                                    controller_source + " tunes '" + controller_type +
                                    "': compare runs of the same controller");
      }
    }
    penalty = std::min(penalty, record_failure_penalty(record));
    const std::string group = mixed ? " [" + group_of(record) + "]" : "";
    for (const auto& r : record.at("runs")) {
      ComparedRun run;
      run.source = label;
      run.optimizer = r.value("optimizer", std::string("?")) + group;
      run.seed = r.value("seed", std::uint64_t{0});
      const json s = r.value("summary", json::object());
      const double tuning = record_number(r.value("tuning_cost", json()));
      run.final_cost = std::isfinite(tuning) ? tuning : record_number(s.value("best_cost", json()));
      run.evaluations = s.value("evaluations", std::int64_t{0});
      run.wall_time_s = s.value("wall_time_s", 0.0);
      for (const auto& h : s.value("history", json::array()))
        run.history.emplace_back(h.value("evaluations", std::int64_t{0}),
                                 record_number(h.value("best_cost", json())));
      cmp.runs.push_back(std::move(run));
    }
  }
  if (cmp.runs.empty()) throw std::invalid_argument("compare: the records hold no runs");
  cmp.failure_penalty = options.failure_penalty.value_or(penalty);
  std::vector<double> finals;
  for (const auto& r : cmp.runs) finals.push_back(r.final_cost);
  cmp.target_cost = options.target_cost.value_or(median(finals));

  std::vector<std::string> labels;
  for (const auto& r : cmp.runs)
    if (std::find(labels.begin(), labels.end(), r.optimizer) == labels.end())
      labels.push_back(r.optimizer);
  std::map<std::string, std::vector<double>> costs;
  for (const auto& label : labels) {
    OptimizerStats st;
    st.optimizer = label;
    std::vector<double> c, evals_to, wall_to, evals;
    std::vector<History> histories;
    for (const auto& r : cmp.runs) {
      if (r.optimizer != label) continue;
      ++st.runs;
      const double fc =
          std::isnan(r.final_cost) ? std::numeric_limits<double>::infinity() : r.final_cost;
      c.push_back(fc);
      if (!std::isfinite(r.final_cost) || r.final_cost >= cmp.failure_penalty) ++st.failures;
      evals.push_back(static_cast<double>(r.evaluations));
      histories.push_back(r.history);
      const std::int64_t e = evaluations_to_reach(r.history, cmp.target_cost);
      if (e >= 0) {
        ++st.reached;
        evals_to.push_back(static_cast<double>(e));
        wall_to.push_back(r.evaluations > 0 ? r.wall_time_s * static_cast<double>(e) /
                                                  static_cast<double>(r.evaluations)
                                            : 0.0);
      }
    }
    st.median = median(c);
    st.q1 = quantile(c, 0.25);
    st.q3 = quantile(c, 0.75);
    st.iqr = st.q3 - st.q1;
    st.best = *std::min_element(c.begin(), c.end());
    st.worst = *std::max_element(c.begin(), c.end());
    st.evaluations_to_target = evals_to.empty() ? kNaN : median(evals_to);
    st.wall_time_to_target_s = wall_to.empty() ? kNaN : median(wall_to);
    st.median_evaluations = median(evals);
    st.anytime = anytime_curve(histories);
    costs[label] = c;
    cmp.optimizers.push_back(std::move(st));
  }
  for (size_t i = 0; i < labels.size(); ++i)
    for (size_t j = i + 1; j < labels.size(); ++j) {
      PairwiseTest t{labels[i], labels[j], mann_whitney_u(costs[labels[i]], costs[labels[j]])};
      t.a12 = t.test.u / static_cast<double>(costs[labels[i]].size() * costs[labels[j]].size());
      cmp.tests.push_back(t);
    }
  std::vector<double> p;
  for (const auto& t : cmp.tests) p.push_back(t.test.p_value);
  const std::vector<double> adjusted = holm_adjust(p);
  for (size_t k = 0; k < cmp.tests.size(); ++k) cmp.tests[k].p_holm = adjusted[k];
  return cmp;
}

std::string comparison_table(const Comparison& c) {
  std::string out = "Runs: " + std::to_string(c.runs.size()) + " from " +
                    std::to_string(c.sources.size()) + " record(s); target cost " +
                    human(c.target_cost) + "; failure penalty " + human(c.failure_penalty) + "\n\n";
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : c.optimizers)
    rows.push_back({s.optimizer, std::to_string(s.runs), cell(s.median), cell(s.iqr), cell(s.best),
                    cell(s.worst), std::to_string(s.failures),
                    std::to_string(s.reached) + "/" + std::to_string(s.runs),
                    cell(s.evaluations_to_target), cell(s.wall_time_to_target_s, 3)});
  out += table({"optimizer", "runs", "median", "IQR", "best", "worst", "failures", "reached",
                "evals@target", "wall@target s"},
               rows);
  bool unreached = false;
  for (const auto& s : c.optimizers) unreached = unreached || s.reached == 0;
  if (unreached) out += "n/a @target: no run of that optimizer reached the target cost\n";
  if (!c.tests.empty()) {
    out += "\nMann-Whitney U (two-sided, final cost), Vargha-Delaney A12, Holm-adjusted p:\n";
    std::vector<std::vector<std::string>> t;
    for (const auto& p : c.tests)
      t.push_back({p.a + " vs " + p.b, human(p.test.u, 6), p_text(p.test.p_value), p_text(p.p_holm),
                   human(p.a12, 3) + " " + a12_magnitude(p.a12),
                   p.test.exact ? "exact" : "normal"});
    out += table({"pair", "U", "p", "p (Holm)", "A12", "method"}, t);
    out += "A12 = P(first has the higher final cost); < 0.5: the first tends to end lower.\n";
  }
  return out;
}

json comparison_json(const Comparison& c) {
  json opts = json::array();
  for (const auto& s : c.optimizers) {
    json curve = {{"evaluations", s.anytime.evaluations},
                  {"median", json::array()},
                  {"min", json::array()},
                  {"max", json::array()}};
    for (size_t i = 0; i < s.anytime.evaluations.size(); ++i) {
      curve["median"].push_back(num(s.anytime.median[i]));
      curve["min"].push_back(num(s.anytime.min[i]));
      curve["max"].push_back(num(s.anytime.max[i]));
    }
    opts.push_back({{"optimizer", s.optimizer},
                    {"runs", s.runs},
                    {"median", num(s.median)},
                    {"q1", num(s.q1)},
                    {"q3", num(s.q3)},
                    {"iqr", num(s.iqr)},
                    {"best", num(s.best)},
                    {"worst", num(s.worst)},
                    {"failures", s.failures},
                    {"reached_target", s.reached},
                    {"evaluations_to_target", num(s.evaluations_to_target)},
                    {"wall_time_to_target_s", num(s.wall_time_to_target_s)},
                    {"median_evaluations", num(s.median_evaluations)},
                    {"anytime", curve}});
  }
  json tests = json::array();
  for (const auto& p : c.tests)
    tests.push_back({{"a", p.a},
                     {"b", p.b},
                     {"u", p.test.u},
                     {"p_value", num(p.test.p_value)},
                     {"method", p.test.exact ? "exact" : "normal"},
                     {"z", p.test.z},
                     {"a12", num(p.a12)},
                     {"a12_magnitude", a12_magnitude(p.a12)},
                     {"p_holm", num(p.p_holm)}});
  json runs = json::array();
  for (const auto& r : c.runs)
    runs.push_back({{"source", r.source},
                    {"optimizer", r.optimizer},
                    {"seed", r.seed},
                    {"final_cost", num(r.final_cost)},
                    {"evaluations", r.evaluations},
                    {"wall_time_s", r.wall_time_s}});
  return {{"sources", c.sources},
          {"target_cost", num(c.target_cost)},
          {"failure_penalty", num(c.failure_penalty)},
          {"optimizers", opts},
          {"mann_whitney", tests},
          {"runs", runs}};
}

std::string comparison_html(const Comparison& c) {
  std::string body = "<h1>Optimizer comparison</h1>\n<p>Sources: ";
  for (size_t i = 0; i < c.sources.size(); ++i)
    body += (i ? ", " : "") + std::string("<code>") + svg::escape(c.sources[i]) + "</code>";
  body += ". Target cost " + svg::escape(human(c.target_cost)) + ", failure penalty " +
          svg::escape(human(c.failure_penalty)) + ".</p>\n";
  body += "<section id=\"anytime\"><h2>Anytime curves</h2>\n";
  std::vector<std::pair<std::string, AnytimeCurve>> curves;
  for (const auto& s : c.optimizers) curves.emplace_back(s.optimizer, s.anytime);
  body += anytime_plot(curves, curves.size() <= 2
                                   ? "Best cost vs evaluations (median over runs, min-max band)"
                                   : "Best cost vs evaluations (median over runs)");
  body += "</section>\n<section id=\"statistics\"><h2>Final cost per optimizer</h2>\n";
  std::vector<std::pair<std::string, std::vector<double>>> groups;
  for (const auto& s : c.optimizers) {
    std::vector<double> v;
    for (const auto& r : c.runs)
      if (r.optimizer == s.optimizer) v.push_back(r.final_cost);
    groups.emplace_back(s.optimizer, v);
  }
  body +=
      box_plot(groups, "Final cost per optimizer (box: quartiles, whiskers: min-max, dots: runs)",
               "final cost");
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : c.optimizers)
    rows.push_back({s.optimizer, std::to_string(s.runs), cell(s.median), cell(s.q1), cell(s.q3),
                    cell(s.best), cell(s.worst), std::to_string(s.failures),
                    std::to_string(s.reached),
                    s.reached ? cell(s.evaluations_to_target) : "n/a (not reached)",
                    s.reached ? cell(s.wall_time_to_target_s, 3) : "n/a (not reached)"});
  body += html_table({"optimizer", "runs", "median", "Q1", "Q3", "best", "worst", "failures",
                      "reached target", "evaluations to target", "wall time to target (s)"},
                     rows);
  body += "</section>\n<section id=\"tests\"><h2>Mann-Whitney U tests</h2>\n";
  std::vector<std::vector<std::string>> t;
  for (const auto& p : c.tests)
    t.push_back({p.a, p.b, human(p.test.u, 6), p_text(p.test.p_value), p_text(p.p_holm),
                 human(p.a12, 3) + " (" + a12_magnitude(p.a12) + ")",
                 p.test.exact ? "exact" : "normal approx."});
  body += html_table({"A", "B", "U (A)", "p (two-sided)", "p (Holm, all pairs)",
                      "A12 = P(A ends higher)", "method"},
                     t);
  body += "</section>\n";
  return html_page("Optimizer comparison", body);
}

}  // namespace results
