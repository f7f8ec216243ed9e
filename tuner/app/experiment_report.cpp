// Report of `tuner experiment` (docs/paper.md "Report"): results.json with every number,
// report.md and report.html with the paper's value beside ours for every cell, the orderings
// computed from our medians, the plots of the file, the choices, and where ours differ.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "experiment.hpp"
#include "results/compare.hpp"
#include "results/files.hpp"
#include "results/html.hpp"
#include "results/number_format.hpp"
#include "results/stats.hpp"
#include "results/svg_plot.hpp"
#include "tuner/metrics.hpp"

namespace tuner_cli {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// A median within this relative distance of the paper's value counts as "about equal".
constexpr double kAboutEqual = 0.10;
/// |value| below this (in the metric's unit) is numerical round-off, e.g. the ~1e-17 m lateral
/// error of a symmetric straight run: flagged, since its ratio or ordering means nothing.
constexpr double kRoundOff = 1e-12;

json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}
double val(const json& v) {
  return v.is_number() ? v.get<double>() : kNaN;
}
std::string h(double v) {
  return std::isfinite(v) ? results::human(v, 3) : "n/a";
}

const ExperimentVariantOutcome* find_variant(const ExperimentRun& run, const std::string& name) {
  for (const auto& v : run.variants)
    if (v.name == name) return &v;
  return nullptr;
}

std::string unit_of(const ExperimentRun& run, const std::string& metric) {
  const auto* info = jobs::find_experiment_metric(metric);
  const std::string u = info ? std::string(info->unit) : "";
  return u == "[e]" ? run.feedback_error_unit : u;
}

// Per-seed values of one (variant, scenario, metric), in seed order.
std::vector<double> cell_values(const ExperimentVariantOutcome& v, const std::string& scenario,
                                const std::string& metric) {
  std::vector<double> out;
  for (const auto& s : v.seeds) {
    const auto it = s.metrics.find(scenario);
    out.push_back(it == s.metrics.end() ? kNaN : it->second.at(metric));
  }
  return out;
}

json spread(const std::vector<double>& values) {
  std::vector<double> ok;
  for (double v : values)
    if (std::isfinite(v)) ok.push_back(v);
  json s = {{"values", json::array()}, {"failed", static_cast<int>(values.size() - ok.size())}};
  for (double v : values) s["values"].push_back(num(v));
  if (ok.empty()) {
    for (const char* k : {"median", "min", "max", "q1", "q3"}) s[k] = nullptr;
    return s;
  }
  s["median"] = results::median(ok);
  s["min"] = *std::min_element(ok.begin(), ok.end());
  s["max"] = *std::max_element(ok.begin(), ok.end());
  s["q1"] = results::quantile(ok, 0.25);
  s["q3"] = results::quantile(ok, 0.75);
  return s;
}

std::string cell_verdict(double paper, double ours) {
  if (!std::isfinite(paper)) return "paper does not report it";
  if (!std::isfinite(ours)) return "no value of ours (every seed failed or undefined)";
  if (paper == 0.0) return ours == 0.0 ? "equal" : "ours higher (paper 0)";
  const double r = ours / paper;
  if (std::abs(r - 1.0) <= kAboutEqual) return "about equal (within 10 %)";
  std::ostringstream os;
  os << (r < 1.0 ? "ours lower" : "ours higher") << " (x" << results::human(r, 2) << ")";
  if (std::abs(ours) < kRoundOff) os << "; ours is at round-off level (< 1e-12)";
  return os.str();
}

// Variants sorted by value, ascending; NaN last (stable for ties).
std::vector<size_t> ascending(const std::vector<double>& v) {
  std::vector<size_t> idx(v.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) {
    const bool fa = std::isfinite(v[a]), fb = std::isfinite(v[b]);
    if (fa != fb) return fa;
    return fa && v[a] < v[b];
  });
  return idx;
}

/// An ordering is decided when its Holm-adjusted two-sided Mann-Whitney p is below this.
constexpr double kAlpha = 0.05;

// The paper's claim "a < b" (or "a is the lowest / highest") on one (scenario, metric), tested
// on the per-seed values: two-sided Mann-Whitney U (results::mann_whitney_u), p Holm-adjusted
// later over every claimed pair of the experiment.
json pair_test(const ExperimentRun& run, const std::string& scenario, const std::string& metric,
               const std::string& a, const std::string& b) {
  // A seed without a value ranks last (+infinity) where that means worse than any value
  // (ExperimentMetricInfo::missing_ranks_last); otherwise it is left out.
  const jobs::ExperimentMetricInfo* info = jobs::find_experiment_metric(metric);
  const bool censored = info != nullptr && info->missing_ranks_last;
  int missing[2] = {0, 0};
  auto values = [&](const std::string& name, int side) {
    std::vector<double> out;
    if (const auto* v = find_variant(run, name))
      for (double x : cell_values(*v, scenario, metric)) {
        if (std::isfinite(x)) {
          out.push_back(x);
        } else if (censored) {
          out.push_back(std::numeric_limits<double>::infinity());
          ++missing[side];
        }
      }
    return out;
  };
  const std::vector<double> va = values(a, 0), vb = values(b, 1);
  json t = {{"claim", a + " < " + b},
            {"lower", a},
            {"higher", b},
            {"n", {va.size(), vb.size()}},
            {"ranked_last", {missing[0], missing[1]}}};
  // No test without values, or when no seed of either side has one (all ranked last).
  if (va.empty() || vb.empty() ||
      (static_cast<int>(va.size()) == missing[0] && static_cast<int>(vb.size()) == missing[1])) {
    t["p"] = nullptr;
    return t;
  }
  const results::MannWhitneyResult mw = results::mann_whitney_u(va, vb);
  t["u"] = mw.u;
  t["p"] = mw.p_value;
  t["exact"] = mw.exact;
  // The direction of the test: U counts the pairs in which a's value is the higher, so
  // U < n_a n_b / 2 means a tends lower.
  t["a_tends_lower"] = mw.u < 0.5 * static_cast<double>(va.size() * vb.size());
  t["median_lower"] = num(results::median(va));
  t["median_higher"] = num(results::median(vb));
  return t;
}

// A tested median: a number, or "none" when half the seeds or more have no value (+inf).
std::string median_text(const json& m) {
  return m.is_number() ? h(m.get<double>()) : "none";
}

// "n_a vs n_b", and how many of them rank last for want of a value.
std::string seeds_text(const json& t) {
  std::string s =
      std::to_string(t["n"][0].get<int>()) + " vs " + std::to_string(t["n"][1].get<int>());
  const int la = t["ranked_last"][0].get<int>(), lb = t["ranked_last"][1].get<int>();
  if (la + lb > 0)
    s += " (" + std::to_string(la) + " and " + std::to_string(lb) + " without a value, last)";
  return s;
}

// Holm over every tested pair of the experiment, then each pair's verdict and each ordering's
// summary of them.
void decide_pairs(json* orderings) {
  std::vector<json*> tested;
  std::vector<double> p;
  for (auto& o : *orderings)
    for (auto& t : o["tests"])
      if (t["p"].is_number()) {
        tested.push_back(&t);
        p.push_back(t["p"].get<double>());
      }
  const std::vector<double> holm = results::holm_adjust(p);
  for (size_t k = 0; k < tested.size(); ++k) (*tested[k])["p_holm"] = holm[k];
  for (auto& o : *orderings) {
    int reproduced = 0, reversed = 0, undecided = 0;
    for (auto& t : o["tests"]) {
      std::string v;
      if (!t.contains("p_holm")) {
        v = "not decided (no value of ours for one side)";
        ++undecided;
      } else if (t["p_holm"].get<double>() >= kAlpha) {
        v = "not decided at p < 0.05";
        ++undecided;
      } else if (t["a_tends_lower"].get<bool>()) {
        v = "reproduced";
        ++reproduced;
      } else {
        v = "reversed";
        ++reversed;
      }
      t["verdict"] = v;
    }
    if (o["tests"].empty()) continue;
    o["tests_summary"] = {
        {"reproduced", reproduced}, {"reversed", reversed}, {"not_decided", undecided}};
    o["verdict"] = o["verdict"].get<std::string>() + "; tested: " + std::to_string(reproduced) +
                   " reproduced, " + std::to_string(reversed) + " reversed, " +
                   std::to_string(undecided) + " not decided (Mann-Whitney, Holm, p < 0.05)";
  }
}

json orderings_json(const ExperimentRun& run, const json& cells) {
  const jobs::ExperimentSpec& spec = *run.spec;
  std::vector<std::pair<std::string, std::string>> groups;
  for (const auto& c : spec.cells) {
    const std::pair<std::string, std::string> g{c.scenario, c.metric};
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  json out = json::array();
  for (const auto& [scenario, metric] : groups) {
    std::vector<std::string> names;
    std::vector<double> ours, paper;
    for (const auto& c : cells)
      if (c["scenario"] == scenario && c["metric"] == metric) {
        names.push_back(c["variant"].get<std::string>());
        ours.push_back(val(c["ours"]["median"]));
        paper.push_back(val(c["paper"]));
      }
    const jobs::ExperimentClaim* claim = nullptr;
    for (const auto& cl : spec.claims)
      if (cl.scenario == scenario && cl.metric == metric) claim = &cl;
    json o = {{"scenario", scenario}, {"metric", metric}, {"unit", unit_of(run, metric)}};
    const auto oi = ascending(ours);
    std::string text;
    o["ours"] = json::array();
    o["ours_medians"] = json::array();
    for (size_t k = 0; k < oi.size(); ++k) {
      o["ours"].push_back(names[oi[k]]);
      o["ours_medians"].push_back(num(ours[oi[k]]));
      text += (k ? " < " : "") + names[oi[k]] + " (" + h(ours[oi[k]]) + ")";
    }
    o["ours_text"] = text;
    std::vector<std::string> verdicts;
    const bool round_off = std::all_of(ours.begin(), ours.end(), [](double x) {
      return std::isfinite(x) && std::abs(x) < kRoundOff;
    });
    if (round_off)
      verdicts.push_back("every value of ours is at round-off level (< 1e-12): no ordering");
    // The paper's ordering of the variants it gives a value for (controls it does not report
    // are ours alone).
    const bool paper_full =
        std::count_if(paper.begin(), paper.end(), [](double p) { return std::isfinite(p); }) > 1;
    if (paper_full) {
      const auto pi = ascending(paper);
      o["paper"] = json::array();
      std::string ptext;
      for (size_t k = 0; k < pi.size() && std::isfinite(paper[pi[k]]); ++k) {
        o["paper"].push_back(names[pi[k]]);
        ptext += (k ? " < " : "") + names[pi[k]] + " (" + h(paper[pi[k]]) + ")";
      }
      o["paper_text"] = ptext;
      int pairs = 0, reversed = 0;
      for (size_t a = 0; a < names.size(); ++a)
        for (size_t b = 0; b < names.size(); ++b)
          if (paper[a] < paper[b]) {
            ++pairs;
            if (!(std::isfinite(ours[a]) && std::isfinite(ours[b]) && ours[a] < ours[b]))
              ++reversed;
          }
      o["pairs"] = pairs;
      o["pairs_reversed"] = reversed;
      if (!round_off)
        verdicts.push_back(reversed == 0 ? "ordering agrees"
                                         : "ordering differs (" + std::to_string(reversed) +
                                               " of " + std::to_string(pairs) + " pairs reversed)");
    } else {
      o["paper"] = nullptr;
    }
    if (claim && !round_off) {
      const bool lowest = claim->direction == "lowest";
      std::string best;
      double bv = kNaN;
      for (size_t k = 0; k < names.size(); ++k)
        if (std::isfinite(ours[k]) &&
            (!std::isfinite(bv) || (lowest ? ours[k] < bv : ours[k] > bv))) {
          bv = ours[k];
          best = names[k];
        }
      o["claim"] = {{"best", claim->best},
                    {"direction", claim->direction},
                    {"source", claim->source},
                    {"ours_best", best.empty() ? json() : json(best)}};
      verdicts.push_back(best == claim->best
                             ? "paper's " + claim->direction + " (" + claim->best + ") is ours too"
                             : "paper's " + claim->direction + " is " + claim->best + ", ours is " +
                                   (best.empty() ? "undefined" : best));
    }
    if (verdicts.empty())
      verdicts.push_back(names.size() > 1 ? "paper gives no ordering" : "one variant: no ordering");
    std::string v;
    for (const auto& s : verdicts) v += (v.empty() ? "" : "; ") + s;
    o["verdict"] = v;
    // Every pair the paper orders (a full ordering, else its best against each other variant),
    // tested on the per-seed values; none when our values are round-off.
    o["tests"] = json::array();
    if (!round_off) {
      std::set<std::pair<std::string, std::string>> claimed;
      if (paper_full)
        for (size_t a = 0; a < names.size(); ++a)
          for (size_t b = 0; b < names.size(); ++b)
            if (paper[a] < paper[b]) claimed.insert({names[a], names[b]});
      if (claim)
        for (const auto& other : names)
          if (other != claim->best)
            claimed.insert(claim->direction == "lowest" ? std::pair{claim->best, other}
                                                        : std::pair{other, claim->best});
      for (const auto& [a, b] : claimed)
        o["tests"].push_back(pair_test(run, scenario, metric, a, b));
    }
    out.push_back(o);
  }
  decide_pairs(&out);
  return out;
}

// ---- plots ----

results::svg::Plot empty_plot(const std::string& title, int height) {
  results::svg::Plot plot;
  plot.title = title;
  plot.width = 760;
  plot.height = height;
  return plot;
}

results::svg::Plot signal_plot(const ExperimentRun& run, const jobs::ExperimentPlot& p,
                               const json& cells) {
  namespace svg = results::svg;
  svg::Plot plot = empty_plot(p.title, 380);
  plot.x.label = "t (s)";
  const std::string& sc = p.scenarios.front();
  const auto& pal = svg::palette();
  bool reference_drawn = false;
  for (size_t i = 0; i < run.variants.size(); ++i) {
    const auto& v = run.variants[i];
    const auto it = v.series.find(sc);
    if (it == v.series.end() || it->second.t.empty()) continue;
    const ExperimentSeries& s = it->second;
    const std::string colour = pal[i % pal.size()];
    svg::Line l;
    l.label = v.name;
    l.color = colour;
    l.x = s.t;
    if (p.kind == "error") {
      plot.y.label = "|feedback error| (" + run.feedback_error_unit + ")";
      plot.y.log = true;
      for (double e : s.feedback_error) l.y.push_back(std::abs(e));
      plot.lines.push_back(l);
      // Our band (first seed) solid, the paper's dashed, over the steady window.
      const double t_end = s.t.back(),
                   t_start = std::max(s.t.front(), t_end - run.spec->steady_window);
      const double band =
          tuner::steady_state_band(s.t, s.feedback_error, run.spec->steady_window).band;
      svg::Line b{"", {t_start, t_end}, {band, band}, colour, false, 2.6};
      plot.lines.push_back(b);
      for (const auto& c : cells)
        if (c["variant"] == v.name && c["scenario"] == sc && c["metric"] == "error_band" &&
            c["paper"].is_number()) {
          const double pb = c["paper"].get<double>();
          plot.lines.push_back({"", {s.t.front(), t_end}, {pb, pb}, colour, true, 1.2});
        }
    } else {
      // position: X vs its reference; x_speed: X-axis speed vs the desired speed.
      const bool position = p.kind == "position";
      plot.y.label = position ? "x (m)" : "X-axis speed (m/s)";
      l.y = position ? s.x : s.x_speed;
      if (!reference_drawn) {
        plot.lines.push_back({position ? "reference" : "desired", s.t,
                              position ? s.x_ref : s.x_speed_ref, "#000000", true, 1.2});
        reference_drawn = true;
      }
      plot.lines.push_back(l);
    }
  }
  return plot;
}

results::svg::Plot bars_plot(const ExperimentRun& run, const jobs::ExperimentPlot& p,
                             const json& cells) {
  namespace svg = results::svg;
  svg::Plot plot = empty_plot(p.title, 400);
  const std::string u = unit_of(run, p.metric);
  plot.y.label = p.metric + (u.empty() ? "" : " (" + u + ")");
  plot.y.log = p.log_y;
  plot.x.label = "scenario";
  const auto& pal = svg::palette();
  const double nv = static_cast<double>(run.variants.size());
  // Every group named under its bars; every variant in the legend once (at its first bar).
  for (size_t g = 0; g < p.scenarios.size(); ++g)
    plot.x.categories.emplace_back(static_cast<double>(g) * (nv + 1.0) + 0.5 * nv, p.scenarios[g]);
  std::vector<bool> in_legend(run.variants.size(), false);
  bool paper_in_legend = false;
  // Bars start at 0 (linear) or a decade below the smallest value (log).
  double floor_value = 0.0;
  if (p.log_y) {
    double lo = std::numeric_limits<double>::infinity();
    for (const auto& c : cells)
      if (c["metric"] == p.metric)
        for (const char* k : {"min"})
          if (c["ours"][k].is_number() && c["ours"][k].get<double>() > 0)
            lo = std::min(lo, c["ours"][k].get<double>());
    floor_value = std::isfinite(lo) ? lo / 10.0 : 1e-12;
  }
  for (size_t g = 0; g < p.scenarios.size(); ++g)
    for (size_t i = 0; i < run.variants.size(); ++i) {
      const auto& v = run.variants[i];
      const double x0 = static_cast<double>(g) * (nv + 1.0) + static_cast<double>(i);
      const std::string colour = pal[i % pal.size()];
      for (const auto& c : cells) {
        if (c["variant"] != v.name || c["scenario"] != p.scenarios[g] || c["metric"] != p.metric)
          continue;
        const double med = val(c["ours"]["median"]);
        if (std::isfinite(med) && (!p.log_y || med > 0)) {
          plot.bands.push_back({in_legend[i] ? "" : v.name,
                                {x0 + 0.1, x0 + 0.9},
                                {floor_value, floor_value},
                                {med, med},
                                colour,
                                0.55});
          in_legend[i] = true;
        }
        const double lo = val(c["ours"]["min"]), hi = val(c["ours"]["max"]);
        if (std::isfinite(lo) && std::isfinite(hi))
          plot.lines.push_back({"", {x0 + 0.5, x0 + 0.5}, {lo, hi}, "#333333", false, 1.4});
        if (c["paper"].is_number()) {
          plot.lines.push_back({paper_in_legend ? "" : "paper (dashed)",
                                {x0 + 0.05, x0 + 0.95},
                                {c["paper"].get<double>(), c["paper"].get<double>()},
                                "#000000",
                                true,
                                2.0});
          paper_in_legend = true;
        }
      }
    }
  // A variant without any finite bar still gets its legend entry (an empty band), so the
  // legend lists every variant of the experiment.
  for (size_t i = 0; i < run.variants.size(); ++i)
    if (!in_legend[i])
      plot.bands.push_back(
          {run.variants[i].name + " (no value)", {}, {}, {}, pal[i % pal.size()], 0.55});
  plot.x.min = -0.5;
  plot.x.max = static_cast<double>(p.scenarios.size()) * (nv + 1.0) - 0.5;
  return plot;
}

std::string md_escape(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '|' ? std::string("\\|") : std::string(1, c);
  return o;
}

}  // namespace

json experiment_results_json(const ExperimentRun& run) {
  const jobs::ExperimentSpec& spec = *run.spec;
  json r = {{"schema_version", 1},
            {"experiment", spec.name},
            {"title", spec.title},
            {"paper", spec.paper},
            {"file", run.file},
            {"command", run.command},
            {"started_utc", run.started_utc},
            {"wall_time_s", run.wall_time_s},
            {"seeds", run.seeds},
            {"budget_scale", run.budget_scale},
            {"full_budget", run.full_budget},
            {"feedback_error", spec.feedback_error},
            {"feedback_error_unit", run.feedback_error_unit},
            {"steady_window", spec.steady_window},
            {"settle_fraction", spec.settle_fraction}};
  json vars = json::array();
  for (const auto& v : run.variants) {
    json seeds = json::array();
    for (const auto& s : v.seeds) {
      json sc = json::object();
      for (const auto& [name, m] : s.metrics) {
        json mm = json::object();
        for (const auto& [k, x] : m) mm[k] = num(x);
        sc[name] = {{"stop_reason", s.stop_reason.at(name)}, {"metrics", mm}};
      }
      seeds.push_back({{"seed", s.seed},
                       {"tuning_cost", num(s.tuning_cost)},
                       {"untuned_cost", num(s.untuned_cost)},
                       {"diagnostics", s.diagnostics},
                       {"rbf_fit", s.rbf_fit},
                       {"evaluations", s.evaluations},
                       {"wall_time_s", s.wall_time_s},
                       {"gains", s.gains},
                       {"scenarios", sc}});
    }
    vars.push_back({{"name", v.name},
                    {"tuned", v.tuned},
                    {"optimizer", v.optimizer},
                    {"budget", v.budget},
                    {"seeds", seeds}});
  }
  r["variants"] = vars;
  json cells = json::array();
  for (const auto& c : spec.cells) {
    const auto* v = find_variant(run, c.variant);
    const json s = spread(v ? cell_values(*v, c.scenario, c.metric) : std::vector<double>{});
    const double paper = c.paper ? *c.paper : kNaN;
    cells.push_back({{"variant", c.variant},
                     {"scenario", c.scenario},
                     {"metric", c.metric},
                     {"unit", unit_of(run, c.metric)},
                     {"paper", c.paper ? json(*c.paper) : json(nullptr)},
                     {"source", c.source},
                     {"note", c.note},
                     {"ours", s},
                     {"ratio", std::isfinite(paper) && paper != 0 && s["median"].is_number()
                                   ? json(s["median"].get<double>() / paper)
                                   : json(nullptr)},
                     {"verdict", cell_verdict(paper, val(s["median"]))}});
  }
  r["cells"] = cells;
  r["orderings"] = orderings_json(run, cells);
  json claims = {{"tests", 0},       {"reproduced", 0},       {"reversed", 0},
                 {"not_decided", 0}, {"round_off_groups", 0}, {"alpha", kAlpha}};
  for (const auto& o : r["orderings"]) {
    if (o["verdict"].get<std::string>().find("round-off") != std::string::npos)
      claims["round_off_groups"] = claims["round_off_groups"].get<int>() + 1;
    for (const auto& t : o["tests"]) {
      const std::string v = t["verdict"];
      const char* key = v == "reproduced" ? "reproduced"
                        : v == "reversed" ? "reversed"
                                          : "not_decided";
      claims[key] = claims[key].get<int>() + 1;
      claims["tests"] = claims["tests"].get<int>() + 1;
    }
  }
  r["claims"] = claims;
  json choices = json::array();
  for (const auto& c : spec.choices)
    choices.push_back({{"what", c.what}, {"choice", c.choice}, {"reason", c.reason}});
  r["choices"] = choices;
  json plots = json::array();
  for (const auto& p : spec.plots)
    plots.push_back({{"file", p.file}, {"figure", p.figure}, {"kind", p.kind}, {"title", p.title}});
  r["plots"] = plots;
  return r;
}

json write_experiment_report(const ExperimentRun& run, const std::string& folder_name) {
  const jobs::ExperimentSpec& spec = *run.spec;
  const fs::path folder(folder_name);
  const json r = experiment_results_json(run);
  // Plots.
  std::vector<std::pair<const jobs::ExperimentPlot*, std::string>> svgs;
  for (const auto& p : spec.plots) {
    const results::svg::Plot plot =
        p.kind == "bars" ? bars_plot(run, p, r["cells"]) : signal_plot(run, p, r["cells"]);
    std::string text = results::svg::render(plot);
    results::write_file_atomically(folder / p.file,
                                   "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + text + "\n");
    svgs.emplace_back(&p, std::move(text));
  }
  // Tables shared by both reports.
  const std::vector<std::string> cell_head = {"variant",  "scenario",      "metric",         "unit",
                                              "paper",    "ours (median)", "spread min-max", "IQR",
                                              "seeds ok", "verdict",       "paper source"};
  std::vector<std::vector<std::string>> cell_rows;
  for (const auto& c : r["cells"]) {
    const json& o = c["ours"];
    const int n = static_cast<int>(o["values"].size()), failed = o["failed"].get<int>();
    cell_rows.push_back(
        {c["variant"], c["scenario"], c["metric"], c["unit"],
         c["paper"].is_number() ? h(c["paper"].get<double>()) : "not reported", h(val(o["median"])),
         h(val(o["min"])) + " - " + h(val(o["max"])), h(val(o["q1"])) + " - " + h(val(o["q3"])),
         std::to_string(n - failed) + "/" + std::to_string(n), c["verdict"],
         c["source"].get<std::string>() + (c["note"].get<std::string>().empty()
                                               ? ""
                                               : " (" + c["note"].get<std::string>() + ")")});
  }
  const std::vector<std::string> ord_head = {"scenario", "metric", "ours, ascending (median)",
                                             "paper, ascending", "verdict"};
  std::vector<std::vector<std::string>> ord_rows;
  for (const auto& o : r["orderings"]) {
    std::string paper = o.contains("paper_text") ? o["paper_text"].get<std::string>() : "";
    if (o.contains("claim"))
      paper += (paper.empty() ? "" : "; ") + std::string("claims ") +
               o["claim"]["best"].get<std::string>() + " " +
               o["claim"]["direction"].get<std::string>() + " (" +
               o["claim"]["source"].get<std::string>() + ")";
    ord_rows.push_back({o["scenario"], o["metric"], o["ours_text"],
                        paper.empty() ? "not reported" : paper, o["verdict"]});
  }
  // The paper's ordering claims, tested (up front in both reports).
  const std::vector<std::string> test_head = {"scenario", "metric",        "claim",    "medians",
                                              "seeds",    "p (two-sided)", "p (Holm)", "verdict"};
  std::vector<std::vector<std::string>> test_rows;
  const int reproduced = r["claims"]["reproduced"], reversed = r["claims"]["reversed"],
            undecided = r["claims"]["not_decided"],
            round_off_groups = r["claims"]["round_off_groups"];
  for (const auto& o : r["orderings"]) {
    for (const auto& t : o["tests"]) {
      const std::string v = t["verdict"];
      test_rows.push_back(
          {o["scenario"], o["metric"], t["claim"],
           t.contains("median_lower")
               ? median_text(t["median_lower"]) + " vs " + median_text(t["median_higher"])
               : "-",
           seeds_text(t), t["p"].is_number() ? results::human(t["p"].get<double>(), 3) : "-",
           t.contains("p_holm") ? results::human(val(t["p_holm"]), 3) : "-", v});
    }
  }
  std::ostringstream claims_text;
  const int tests = reproduced + reversed + undecided;
  int ranked_last = 0;  // seeds without a value, ranked as the worst, in all tests
  for (const auto& o : r["orderings"])
    for (const auto& t : o["tests"])
      ranked_last += t["ranked_last"][0].get<int>() + t["ranked_last"][1].get<int>();
  int tested = 0;  // claims with a p-value: the Holm family
  for (const auto& o : r["orderings"])
    for (const auto& t : o["tests"]) tested += t["p"].is_number() ? 1 : 0;
  const size_t n_seeds = run.seeds.size();
  claims_text << "Of the paper's " << tests << " ordering claims (pairs of variants it orders on "
              << "one scenario and metric), our numbers support " << reproduced << ", contradict "
              << reversed << " and cannot decide " << undecided
              << " (two-sided Mann-Whitney U on the per-seed values, Holm-corrected over the "
              << tested << " claims with values, p < 0.05).";
  if (ranked_last > 0)
    claims_text << " A seed without a value of an error, time or overshoot (its rollout stopped "
                   "early, its error never settled, its speed step never rose or settled) "
                   "ranks last, as worse than any value: "
                << ranked_last << " in these tests.";
  if (tested > 0 && n_seeds > 0) {
    // The smallest p the test gives two fully separated samples of this size without ties.
    std::vector<double> low, high;
    for (size_t k = 0; k < n_seeds; ++k) {
      low.push_back(static_cast<double>(k));
      high.push_back(static_cast<double>(n_seeds + k));
    }
    const double best_p = results::mann_whitney_u(low, high).p_value, needed = kAlpha / tested;
    claims_text << " With " << n_seeds
                << " seeds a side the test reaches at best p = " << results::human(best_p, 3)
                << " without ties, when every seed of one variant beats every seed of the other; "
                   "Holm over "
                << tested << " claims asks p < " << results::human(needed, 3) << " of the strongest"
                << (best_p >= needed ? ": more seeds (--seeds) are needed to decide a claim "
                                       "between two tuned variants"
                                     : "")
                << ". An untuned variant's values can be identical on every seed; such ties "
                   "use the normal approximation, whose p can be lower.";
  }
  if (round_off_groups > 0)
    claims_text << " " << round_off_groups
                << " scenario-metric groups cannot be decided at all: every value of ours is "
                   "round-off (< 1e-12), the scenario does not excite the metric.";
  claims_text << " Untested orderings (the paper gives no order) are in the Orderings table.";
  std::vector<std::vector<std::string>> run_rows;
  for (const auto& v : r["variants"]) {
    double wall = 0.0;
    std::vector<double> costs, untuned;
    std::set<std::string> failures;
    std::map<std::string, int> flags;  // warning code -> seeds
    int passed = 0, diagnosed = 0;
    for (const auto& s : v["seeds"]) {
      wall += s["wall_time_s"].get<double>();
      if (s["tuning_cost"].is_number()) costs.push_back(s["tuning_cost"].get<double>());
      if (s["untuned_cost"].is_number()) untuned.push_back(s["untuned_cost"].get<double>());
      if (s["diagnostics"].is_object()) {
        ++diagnosed;
        passed += s["diagnostics"].value("pass", false) ? 1 : 0;
        std::set<std::string> codes;
        for (const auto& f : s["diagnostics"]["flags"])
          if (f["severity"] == "warning") codes.insert(f["code"].get<std::string>());
        for (const auto& c : codes) ++flags[c];
      }
      for (const auto& [name, sc] : s["scenarios"].items())
        if (sc["stop_reason"] != "completed")
          failures.insert(name + ": " + sc["stop_reason"].get<std::string>());
    }
    std::string fail_text;
    for (const auto& f : failures) fail_text += (fail_text.empty() ? "" : "; ") + f;
    std::string deploy = "-";
    if (diagnosed > 0) {
      deploy = std::to_string(passed) + "/" + std::to_string(diagnosed) + " seeds pass";
      for (const auto& [code, n] : flags)
        deploy += "; " + code + " (" + std::to_string(n) + " seeds)";
    }
    run_rows.push_back(
        {v["name"], v["tuned"].get<bool>() ? v["optimizer"].dump() : "not tuned (its values)",
         v["tuned"].get<bool>() ? std::to_string(v["budget"].get<std::int64_t>()) : "-",
         untuned.empty() ? "-" : h(results::median(untuned)),
         costs.empty() ? "-" : h(results::median(costs)), deploy, h(wall),
         fail_text.empty() ? "none" : fail_text});
  }
  const std::vector<std::string> run_head = {"variant",
                                             "optimizer (as run)",
                                             "evaluations per seed",
                                             "untuned cost (median)",
                                             "tuned cost (median)",
                                             "deployability of the tuned gains",
                                             "wall time, all seeds (s)",
                                             "rollouts stopped early"};
  std::vector<std::vector<std::string>> choice_rows;
  for (const auto& c : spec.choices) choice_rows.push_back({c.what, c.choice, c.reason});
  // Where ours differ.
  std::vector<std::string> differ;
  for (const auto& c : r["cells"]) {
    const std::string v = c["verdict"];
    if (v.rfind("ours", 0) == 0 || v.rfind("no value", 0) == 0)
      differ.push_back(c["variant"].get<std::string>() + ", " + c["scenario"].get<std::string>() +
                       ", " + c["metric"].get<std::string>() + ": paper " + h(val(c["paper"])) +
                       ", ours " + h(val(c["ours"]["median"])) + " " +
                       c["unit"].get<std::string>() + " - " + v);
  }
  for (const auto& o : r["orderings"]) {
    const std::string v = o["verdict"];
    if (v.find("differs") != std::string::npos || v.find(", ours is") != std::string::npos)
      differ.push_back("ordering of " + o["metric"].get<std::string>() + " on " +
                       o["scenario"].get<std::string>() + ": " + v);
  }
  std::ostringstream intro;
  intro << "Paper: " << spec.paper << ". Seeds: ";
  for (size_t k = 0; k < run.seeds.size(); ++k) intro << (k ? ", " : "") << run.seeds[k];
  intro << ". Budget scale " << results::human(run.budget_scale) << " of " << run.full_budget
        << " evaluations per tuned variant and seed. Wall time " << h(run.wall_time_s)
        << " s. Command: `" << run.command << "`. Started " << run.started_utc << ".";
  const std::string why_intro =
      "Every difference below is measured, not explained away: the paper does not publish its "
      "model, reference, disturbance levels or objective, so the choices listed under "
      "\"Choices\" (what the paper leaves unspecified and what we took instead) are the likely "
      "causes; none of them was adjusted to move a number towards the paper's.";
  const std::string plot_note =
      "Curves are the first seed's rollouts under the final-scoring draws; bars are medians over "
      "the seeds with min-max whiskers; the paper's values are dashed.";

  // report.md
  auto md_table = [](const std::vector<std::string>& head,
                     const std::vector<std::vector<std::string>>& rows) {
    std::ostringstream os;
    os << "|";
    for (const auto& c : head) os << " " << md_escape(c) << " |";
    os << "\n|";
    for (size_t i = 0; i < head.size(); ++i) os << " --- |";
    os << "\n";
    for (const auto& row : rows) {
      os << "|";
      for (const auto& c : row) os << " " << md_escape(c) << " |";
      os << "\n";
    }
    return os.str();
  };
  std::ostringstream md;
  md << "# " << spec.title << "\n\n" << intro.str() << "\n\n";
  md << "## The paper's claims, tested\n\n" << claims_text.str() << "\n\n";
  if (!test_rows.empty()) md << md_table(test_head, test_rows) << "\n";
  md << "## Cells: the paper's number beside ours\n\n" << md_table(cell_head, cell_rows) << "\n";
  md << "## Orderings (computed from our medians)\n\n" << md_table(ord_head, ord_rows) << "\n";
  md << "## Plots\n\n" << plot_note << "\n\n";
  for (const auto& p : spec.plots)
    md << "- " << p.figure << ": " << p.title << "\n\n  ![" << p.figure << "](" << p.file
       << ")\n\n";
  md << "## Runs\n\n" << md_table(run_head, run_rows) << "\n";
  md << "## Where and why ours differ\n\n" << why_intro << "\n\n";
  if (differ.empty()) md << "No cell differs by more than 10 % and every ordering agrees.\n\n";
  for (const auto& d : differ) md << "- " << d << "\n";
  md << "\n## Choices (what the paper leaves unspecified)\n\n"
     << md_table({"what", "our choice", "why"}, choice_rows);
  results::write_file_atomically(folder / "report.md", md.str());

  // report.html
  std::ostringstream body;
  body << "<h1>" << results::svg::escape(spec.title) << "</h1>\n<p>"
       << results::svg::escape(intro.str()) << "</p>\n";
  body << "<h2>The paper's claims, tested</h2>\n<p>" << results::svg::escape(claims_text.str())
       << "</p>\n";
  if (!test_rows.empty()) body << results::html_table(test_head, test_rows);
  body << "<h2>Cells: the paper's number beside ours</h2>\n"
       << results::html_table(cell_head, cell_rows);
  body << "<h2>Orderings (computed from our medians)</h2>\n"
       << results::html_table(ord_head, ord_rows);
  body << "<h2>Plots</h2>\n<p class=\"note\">" << results::svg::escape(plot_note)
       << "</p>\n<div class=\"plots\">\n";
  for (const auto& [p, text] : svgs)
    body << "<figure><figcaption>" << results::svg::escape(p->figure + ": " + p->title)
         << "</figcaption>\n"
         << text << "</figure>\n";
  body << "</div>\n<h2>Runs</h2>\n" << results::html_table(run_head, run_rows);
  body << "<h2>Where and why ours differ</h2>\n<p>" << results::svg::escape(why_intro)
       << "</p>\n<ul>\n";
  if (differ.empty())
    body << "<li>No cell differs by more than 10 % and every ordering agrees.</li>\n";
  for (const auto& d : differ) body << "<li>" << results::svg::escape(d) << "</li>\n";
  body << "</ul>\n<h2>Choices (what the paper leaves unspecified)</h2>\n"
       << results::html_table({"what", "our choice", "why"}, choice_rows);
  results::write_file_atomically(folder / "report.html",
                                 results::html_page(spec.title, body.str()));
  results::write_file_atomically(folder / "results.json", r.dump(2) + "\n");
  return r;
}

}  // namespace tuner_cli
