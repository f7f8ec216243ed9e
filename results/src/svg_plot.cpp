#include "results/svg_plot.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>

#include "results/number_format.hpp"

namespace results::svg {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", std::isfinite(v) ? v : 0.0);
  return buf;
}

// Exponent and mantissa of a positive tick value (m in [1, 10)).
int exponent_of(double v) {
  return static_cast<int>(std::floor(std::log10(v) + 1e-9));
}

/// The labels of one axis's ticks, in one style per axis: on a log axis plain numbers when
/// every tick lies in [0.01, 1000), else all as "1e-3", "2e-3" (mantissa e exponent).
std::vector<std::string> tick_labels(const std::vector<double>& ticks, bool log) {
  std::vector<std::string> out;
  bool plain = true;
  if (log)
    for (double v : ticks) plain = plain && exponent_of(v) >= -2 && exponent_of(v) <= 2;
  for (double v : ticks) {
    if (!log) {
      out.push_back(std::abs(v) < 1e-12 ? "0" : human(v, 4));
    } else if (plain) {
      out.push_back(human(v, 3));
    } else {
      const int e = exponent_of(v);
      const double m = v / std::pow(10.0, e);
      out.push_back(human(m, 2) + "e" + std::to_string(e));
    }
  }
  return out;
}

struct Scale {
  double lo = 0, hi = 1;  // in axis units (log10 applied for log axes)
  bool log = false;
  double p0 = 0, p1 = 1;  // pixel range
  double to_axis(double v) const { return log ? std::log10(v) : v; }
  bool drawable(double v) const { return std::isfinite(v) && (!log || v > 0); }
  double map(double v) const {
    const double a = to_axis(v);
    return p0 + (a - lo) / (hi - lo) * (p1 - p0);
  }
};

/// Data range of one axis over the values that can be drawn.
void extend(const Scale& s, const std::vector<double>& v, double* lo, double* hi) {
  for (double x : v)
    if (s.drawable(x)) {
      *lo = std::min(*lo, s.to_axis(x));
      *hi = std::max(*hi, s.to_axis(x));
    }
}

void finish_range(const Axis& axis, Scale* s, double lo, double hi) {
  if (axis.min && s->drawable(*axis.min)) lo = s->to_axis(*axis.min);
  if (axis.max && s->drawable(*axis.max)) hi = s->to_axis(*axis.max);
  if (!(lo <= hi)) lo = 0, hi = 1;  // no data
  if (hi - lo < 1e-12 * std::max(1.0, std::abs(hi))) {
    const double pad = s->log ? 0.5 : std::max(std::abs(hi) * 0.1, 1e-9);
    lo -= pad;
    hi += pad;
  }
  if (!axis.min && !axis.max && s->log) {
    if (hi - lo >= 1.0) {
      // A decade or more: pad to whole decades, so the extremes sit inside labelled ticks.
      lo = std::floor(lo + 1e-9);
      hi = std::ceil(hi - 1e-9);
    } else {
      // Less: pad to the enclosing 1-2-5 values, so a small change still fills the plot.
      const double steps[] = {1.0, 2.0, 5.0, 10.0};
      const double e0 = std::floor(lo + 1e-9), e1 = std::floor(hi - 1e-9);
      double l = e0, h = e1 + 1.0;
      for (double m : steps)
        if (e0 + std::log10(m) <= lo + 1e-9) l = e0 + std::log10(m);
      for (double m : steps)
        if (e1 + std::log10(m) >= hi - 1e-9) {
          h = e1 + std::log10(m);
          break;
        }
      lo = l;
      hi = h;
    }
  }
  if (!axis.min && !axis.max && !s->log) {
    // Snap to the outer ticks so lines do not touch the frame.
    const auto t = nice_ticks(lo, hi);
    if (t.size() >= 2) {
      const double step = t[1] - t[0];
      lo = std::min(lo, std::floor(lo / step + 1e-9) * step);
      hi = std::max(hi, std::ceil(hi / step - 1e-9) * step);
    }
  }
  s->lo = lo;
  s->hi = hi;
}

/// Polyline segments (split at undrawable points) of decimated data.
std::vector<std::string> segments(const Line& line, const Scale& sx, const Scale& sy,
                                  std::size_t max_points) {
  std::vector<std::string> out;
  const std::size_t n = std::min(line.x.size(), line.y.size());
  std::vector<double> y(line.y.begin(), line.y.begin() + static_cast<std::ptrdiff_t>(n));
  std::string current;
  int count = 0;
  for (std::size_t i : decimate(y, std::max<std::size_t>(max_points, 4))) {
    if (!sx.drawable(line.x[i]) || !sy.drawable(line.y[i])) {
      if (count > 0) out.push_back(current);
      current.clear();
      count = 0;
      continue;
    }
    current += (count ? " " : "") + px(sx.map(line.x[i])) + "," + px(sy.map(line.y[i]));
    ++count;
  }
  if (count > 0) out.push_back(current);
  return out;
}

}  // namespace

const std::vector<std::string>& palette() {
  static const std::vector<std::string> p = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                             "#E69F00", "#56B4E9", "#000000", "#F0E442"};
  return p;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> t;
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi) || target < 1) return t;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  // The 1-2-2.5-5 step whose interval count is closest to the target.
  double step = mag, best = kInf;
  for (double m : {0.5, 1.0, 2.0, 2.5, 5.0, 10.0}) {
    const double miss = std::abs((hi - lo) / (m * mag) - target);
    if (miss < best) {
      best = miss;
      step = m * mag;
    }
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int k = 0; k <= 100; ++k) {
    const double v = first + k * step;
    if (v > hi + 1e-9 * step) break;
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  }
  return t;
}

std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> t;
  if (!(lo > 0 && hi > lo && std::isfinite(hi))) return t;
  const int e0 = static_cast<int>(std::ceil(std::log10(lo) - 1e-9));
  const int e1 = static_cast<int>(std::floor(std::log10(hi) + 1e-9));
  if (e1 - e0 < 2) {  // up to two decades: 1-2-5 ticks
    for (int e = e0 - 1; e <= e1; ++e)
      for (double m : {1.0, 2.0, 5.0}) {
        const double v = m * std::pow(10.0, e);
        if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
      }
    return t;
  }
  const int stride = std::max(1, (e1 - e0 + 1 + 7) / 8);
  for (int e = e0; e <= e1; e += stride) t.push_back(std::pow(10.0, e));
  return t;
}

std::vector<std::size_t> decimate(const std::vector<double>& y, std::size_t max_points) {
  const std::size_t n = y.size();
  std::vector<std::size_t> idx;
  if (n <= max_points || max_points < 4) {
    for (std::size_t i = 0; i < n; ++i) idx.push_back(i);
    return idx;
  }
  const std::size_t buckets = (max_points - 2) / 2;
  idx.push_back(0);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t a = 1 + b * (n - 2) / buckets, e = 1 + (b + 1) * (n - 2) / buckets;
    if (a >= e) continue;
    std::size_t imin = a, imax = a;
    for (std::size_t i = a; i < e; ++i) {
      // NaN never wins a comparison; keep a NaN point so the line breaks there.
      if (std::isnan(y[i])) {
        imin = i;
        break;
      }
      if (y[i] < y[imin]) imin = i;
      if (y[i] > y[imax]) imax = i;
    }
    idx.push_back(std::min(imin, imax));
    if (imin != imax) idx.push_back(std::max(imin, imax));
  }
  idx.push_back(n - 1);
  return idx;
}

std::string render(const Plot& plot) {
  const double W = plot.width, H = plot.height;
  const double left = 64, right = 14, top = plot.title.empty() ? 14 : 30;
  // Legend rows below the plot area.
  std::vector<std::pair<std::string, std::string>> legend;  // label, colour
  std::vector<bool> legend_dashed, legend_band;
  auto colour_of = [&](const std::string& c, std::size_t i) {
    return c.empty() ? palette()[i % palette().size()] : c;
  };
  for (std::size_t i = 0; i < plot.lines.size(); ++i)
    if (!plot.lines[i].label.empty()) {
      legend.emplace_back(plot.lines[i].label, colour_of(plot.lines[i].color, i));
      legend_dashed.push_back(plot.lines[i].dashed);
      legend_band.push_back(false);
    }
  for (std::size_t i = 0; i < plot.bands.size(); ++i)
    if (!plot.bands[i].label.empty()) {
      legend.emplace_back(plot.bands[i].label, colour_of(plot.bands[i].color, i));
      legend_dashed.push_back(false);
      legend_band.push_back(true);
    }
  const int per_row = std::max(1, static_cast<int>((W - left) / 170));
  const int legend_rows = static_cast<int>((legend.size() + per_row - 1) / per_row);
  const double bottom = 44 + 18.0 * legend_rows;

  Scale sx, sy;
  sx.log = plot.x.log;
  sy.log = plot.y.log;
  double xlo = kInf, xhi = -kInf, ylo = kInf, yhi = -kInf;
  for (const auto& l : plot.lines) {
    extend(sx, l.x, &xlo, &xhi);
    extend(sy, l.y, &ylo, &yhi);
  }
  for (const auto& b : plot.bands) {
    extend(sx, b.x, &xlo, &xhi);
    extend(sy, b.lower, &ylo, &yhi);
    extend(sy, b.upper, &ylo, &yhi);
  }
  finish_range(plot.x, &sx, xlo, xhi);
  finish_range(plot.y, &sy, ylo, yhi);
  sx.p0 = left;
  sx.p1 = W - right;
  sy.p0 = H - bottom;
  sy.p1 = top;
  if (plot.equal_aspect && !sx.log && !sy.log) {
    // Widen the range of the axis with the larger scale so both have the same m per px.
    const double kx = (sx.hi - sx.lo) / (sx.p1 - sx.p0), ky = (sy.hi - sy.lo) / (sy.p0 - sy.p1);
    if (kx > ky) {
      const double c = 0.5 * (sy.lo + sy.hi), half = 0.5 * kx * (sy.p0 - sy.p1);
      sy.lo = c - half;
      sy.hi = c + half;
    } else {
      const double c = 0.5 * (sx.lo + sx.hi), half = 0.5 * ky * (sx.p1 - sx.p0);
      sx.lo = c - half;
      sx.hi = c + half;
    }
  }

  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + px(W) + "\" height=\"" +
                  px(H) + "\" viewBox=\"0 0 " + px(W) + " " + px(H) +
                  "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s +=
      "<rect x=\"0\" y=\"0\" width=\"" + px(W) + "\" height=\"" + px(H) + "\" fill=\"#ffffff\"/>\n";
  if (!plot.title.empty())
    s += "<text x=\"" + px(W / 2) + "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\" " +
         "font-weight=\"bold\">" + escape(plot.title) + "</text>\n";
  // Grid and ticks.
  auto xt = sx.log ? log_ticks(std::pow(10, sx.lo), std::pow(10, sx.hi)) : nice_ticks(sx.lo, sx.hi);
  if (!plot.x.categories.empty()) {
    xt.clear();
    for (const auto& c : plot.x.categories) xt.push_back(c.first);
  }
  auto yt = sy.log ? log_ticks(std::pow(10, sy.lo), std::pow(10, sy.hi)) : nice_ticks(sy.lo, sy.hi);
  if (sy.log && yt.size() < 2) {  // less than a decade: linear ticks on the log axis
    yt.clear();
    for (double v : nice_ticks(std::pow(10, sy.lo), std::pow(10, sy.hi), 4))
      if (v > 0) yt.push_back(v);
  }
  s += "<g stroke=\"#e3e3e3\" stroke-width=\"1\">\n";
  for (double v : xt) {
    const double x = sx.map(v);
    if (x < sx.p0 - 0.5 || x > sx.p1 + 0.5) continue;
    s += "<line x1=\"" + px(x) + "\" y1=\"" + px(sy.p1) + "\" x2=\"" + px(x) + "\" y2=\"" +
         px(sy.p0) + "\"/>\n";
  }
  for (double v : yt) {
    const double y = sy.map(v);
    if (y > sy.p0 + 0.5 || y < sy.p1 - 0.5) continue;
    s += "<line x1=\"" + px(sx.p0) + "\" y1=\"" + px(y) + "\" x2=\"" + px(sx.p1) + "\" y2=\"" +
         px(y) + "\"/>\n";
  }
  s += "</g>\n<g fill=\"#333333\">\n";
  // Only the ticks inside the frame, labelled in one style per axis.
  auto inside = [](const std::vector<double>& t, const Scale& sc, bool vertical) {
    std::vector<double> in;
    for (double v : t) {
      const double p = sc.map(v);
      if (vertical ? !(p > sc.p0 + 0.5 || p < sc.p1 - 0.5) : !(p < sc.p0 - 0.5 || p > sc.p1 + 0.5))
        in.push_back(v);
    }
    return in;
  };
  std::vector<double> xin = inside(xt, sx, false), yin = inside(yt, sy, true);
  std::vector<std::string> xl = tick_labels(xin, sx.log), yl = tick_labels(yin, sy.log);
  if (!plot.x.categories.empty()) {  // named ticks, those inside the frame
    xin.clear();
    xl.clear();
    for (const auto& [x, name] : plot.x.categories) {
      const double p = sx.map(x);
      if (p < sx.p0 - 0.5 || p > sx.p1 + 0.5) continue;
      xin.push_back(x);
      xl.push_back(name);
    }
  }
  for (std::size_t i = 0; i < xin.size(); ++i)
    s += "<text x=\"" + px(sx.map(xin[i])) + "\" y=\"" + px(sy.p0 + 14) +
         "\" text-anchor=\"middle\">" + escape(xl[i]) + "</text>\n";
  for (std::size_t i = 0; i < yin.size(); ++i)
    s += "<text x=\"" + px(sx.p0 - 5) + "\" y=\"" + px(sy.map(yin[i]) + 4) +
         "\" text-anchor=\"end\">" + escape(yl[i]) + "</text>\n";
  s += "</g>\n";
  if (!plot.x.label.empty())
    s += "<text x=\"" + px(0.5 * (sx.p0 + sx.p1)) + "\" y=\"" + px(sy.p0 + 30) +
         "\" text-anchor=\"middle\">" + escape(plot.x.label) + "</text>\n";
  if (!plot.y.label.empty())
    s += "<text transform=\"translate(14," + px(0.5 * (sy.p0 + sy.p1)) +
         ") rotate(-90)\" text-anchor=\"middle\">" + escape(plot.y.label) + "</text>\n";

  // Data, clipped to the plot area.
  static std::atomic<long> clip_counter{0};  // ids unique within a page
  const std::string clip = "clip" + std::to_string(++clip_counter);
  s += "<clipPath id=\"" + clip + "\"><rect x=\"" + px(sx.p0) + "\" y=\"" + px(sy.p1) +
       "\" width=\"" + px(sx.p1 - sx.p0) + "\" height=\"" + px(sy.p0 - sy.p1) +
       "\"/></clipPath>\n<g clip-path=\"url(#" + clip + ")\">\n";
  for (std::size_t i = 0; i < plot.bands.size(); ++i) {
    const Band& b = plot.bands[i];
    const std::size_t n = std::min({b.x.size(), b.lower.size(), b.upper.size()});
    std::vector<std::size_t> keep;
    for (std::size_t k = 0; k < n; ++k)
      if (sx.drawable(b.x[k]) && sy.drawable(b.lower[k]) && sy.drawable(b.upper[k]))
        keep.push_back(k);
    if (keep.size() > plot.max_points) {
      std::vector<std::size_t> thin;
      for (std::size_t j = 0; j < plot.max_points; ++j)
        thin.push_back(keep[j * (keep.size() - 1) / (plot.max_points - 1)]);
      keep = thin;
    }
    if (keep.size() < 2) continue;
    std::string pts;
    for (std::size_t k : keep) pts += px(sx.map(b.x[k])) + "," + px(sy.map(b.upper[k])) + " ";
    for (auto it = keep.rbegin(); it != keep.rend(); ++it)
      pts += px(sx.map(b.x[*it])) + "," + px(sy.map(b.lower[*it])) + " ";
    pts.pop_back();
    s += "<polygon points=\"" + pts + "\" fill=\"" + escape(colour_of(b.color, i)) +
         "\" fill-opacity=\"" + human(b.opacity, 3) + "\" stroke=\"none\"/>\n";
  }
  for (std::size_t i = 0; i < plot.lines.size(); ++i) {
    const Line& l = plot.lines[i];
    for (const auto& seg : segments(l, sx, sy, plot.max_points))
      s += "<polyline points=\"" + seg + "\" fill=\"none\" stroke=\"" +
           escape(colour_of(l.color, i)) + "\" stroke-width=\"" + human(l.width, 3) + "\"" +
           (l.dashed ? " stroke-dasharray=\"6,4\"" : "") + " stroke-linejoin=\"round\"/>\n";
  }
  s += "</g>\n";
  s += "<rect x=\"" + px(sx.p0) + "\" y=\"" + px(sy.p1) + "\" width=\"" + px(sx.p1 - sx.p0) +
       "\" height=\"" + px(sy.p0 - sy.p1) + "\" fill=\"none\" stroke=\"#888888\"/>\n";
  // Legend.
  for (std::size_t i = 0; i < legend.size(); ++i) {
    const double x = left + 170.0 * static_cast<double>(i % per_row);
    const double y = H - bottom + 44 + 18.0 * static_cast<double>(i / per_row);
    if (legend_band[i])
      s += "<rect x=\"" + px(x) + "\" y=\"" + px(y - 6) + "\" width=\"22\" height=\"10\" fill=\"" +
           escape(legend[i].second) + "\" fill-opacity=\"0.3\"/>\n";
    else
      s += "<line x1=\"" + px(x) + "\" y1=\"" + px(y) + "\" x2=\"" + px(x + 22) + "\" y2=\"" +
           px(y) + "\" stroke=\"" + escape(legend[i].second) + "\" stroke-width=\"2\"" +
           (legend_dashed[i] ? " stroke-dasharray=\"6,4\"" : "") + "/>\n";
    s += "<text x=\"" + px(x + 28) + "\" y=\"" + px(y + 4) + "\">" + escape(legend[i].first) +
         "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace results::svg
