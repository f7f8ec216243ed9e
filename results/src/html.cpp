#include "results/html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "results/stats.hpp"
#include "results/svg_plot.hpp"

namespace results {

std::string html_page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
         svg::escape(title) +
         "</title>\n<style>\n"
         "body{font-family:sans-serif;margin:24px auto;max-width:1140px;color:#222;"
         "line-height:1.4;padding:0 12px}\n"
         "h1{font-size:22px;margin-bottom:4px}h2{font-size:18px;border-bottom:1px solid #ccc;"
         "padding-bottom:3px;margin-top:28px}h3{font-size:15px;margin:14px 0 4px}\n"
         "table{border-collapse:collapse;margin:8px 0 16px;font-size:13px}\n"
         "th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}\n"
         "th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}\n"
         "code{font-size:12px}\n"
         ".plots{display:flex;flex-wrap:wrap;gap:12px}.plots svg{border:1px solid #ddd}\n"
         ".note{color:#666;font-style:italic}\n"
         ".verdict{padding:6px 10px;border-radius:4px;font-weight:bold}"
         ".verdict.pass{background:#e6f4e6;color:#1a5e1a}.verdict.fail{background:#fbeaea;"
         "color:#8a1c1c}\n"
         "li.warning{color:#8a1c1c}li.info{color:#555}li span.advice{color:#333;display:block;"
         "font-size:13px}\n"
         ".range{display:inline-block;width:160px;height:10px;background:#eee;position:relative;"
         "border:1px solid #bbb;vertical-align:middle}.range "
         "i{position:absolute;top:-3px;width:3px;"
         "height:16px;background:#246}.range.edge i{background:#c22}\n"
         "</style>\n</head>\n<body>\n" +
         body + "</body>\n</html>\n";
}

std::string html_table(const std::vector<std::string>& head,
                       const std::vector<std::vector<std::string>>& rows) {
  std::string s = "<table>\n<tr>";
  for (const auto& h : head) s += "<th>" + svg::escape(h) + "</th>";
  s += "</tr>\n";
  for (const auto& r : rows) {
    s += "<tr>";
    for (const auto& c : r) {
      char* end = nullptr;
      std::strtod(c.c_str(), &end);
      const bool number = !c.empty() && end && *end == '\0';
      s += (number ? "<td class=\"num\">" : "<td>") + svg::escape(c) + "</td>";
    }
    s += "</tr>\n";
  }
  return s + "</table>\n";
}

std::string anytime_plot(const std::vector<std::pair<std::string, AnytimeCurve>>& curves,
                         const std::string& title, int width, int height) {
  svg::Plot p;
  p.title = title;
  p.width = width;
  p.height = height;
  p.x.label = "evaluations";
  p.y.label = "best cost";
  p.y.log = true;
  // A log axis needs positive costs; with any cost <= 0 fall back to linear.
  for (const auto& [label, c] : curves)
    for (double v : c.min)
      if (std::isfinite(v) && v <= 0) p.y.log = false;
  for (size_t i = 0; i < curves.size(); ++i) {
    const auto& [label, c] = curves[i];
    const std::string colour = svg::palette()[i % svg::palette().size()];
    p.lines.push_back({label + " (median)", c.evaluations, c.median, colour, false, 2.0});
    if (curves.size() <= 2) p.bands.push_back({"", c.evaluations, c.min, c.max, colour, 0.15});
  }
  return svg::render(p);
}

std::string box_plot(const std::vector<std::pair<std::string, std::vector<double>>>& groups,
                     const std::string& title, const std::string& ylabel, int width, int height) {
  svg::Plot p;
  p.title = title;
  p.width = width;
  p.height = height;
  p.y.label = ylabel;
  p.y.log = true;
  p.x.min = 0.4;
  p.x.max = static_cast<double>(groups.size()) + 0.6;
  for (const auto& [name, v] : groups)
    for (double x : v)
      if (std::isfinite(x) && x <= 0) p.y.log = false;
  for (size_t i = 0; i < groups.size(); ++i) {
    std::vector<double> v;
    for (double x : groups[i].second)
      if (std::isfinite(x)) v.push_back(x);
    const double c = static_cast<double>(i + 1);
    p.x.categories.emplace_back(c, groups[i].first);
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    const std::string colour = svg::palette()[i % svg::palette().size()];
    const double q1 = quantile(v, 0.25), q2 = median(v), q3 = quantile(v, 0.75);
    const double w = 0.25;
    p.lines.push_back({"", {c, c}, {v.front(), q1}, colour, false, 1.2});  // whiskers
    p.lines.push_back({"", {c, c}, {q3, v.back()}, colour, false, 1.2});
    p.lines.push_back(
        {"", {c - w, c + w, c + w, c - w, c - w}, {q1, q1, q3, q3, q1}, colour, false, 1.6});
    p.lines.push_back({"", {c - w, c + w}, {q2, q2}, colour, false, 3.0});  // median
    for (double x : v) p.lines.push_back({"", {c - 0.04, c + 0.04}, {x, x}, "#444444", false, 1.0});
  }
  return svg::render(p);
}

}  // namespace results
