// A small SVG line plotter for the self-contained HTML reports (docs/results.md explains why
// it is in-tree: no Debian-packaged C++ plotting library writes standalone SVG without a GUI
// stack).
//
// Features: polylines (solid/dashed), shaded bands (lo..hi), linear or log10 axes with "nice"
// ticks, optional equal aspect (x-y paths), legend, title and axis labels. Non-finite points
// (and y <= 0 on a log axis) break a line instead of corrupting it. Long series are reduced
// to at most `max_points` per polyline by min/max decimation (keeps peaks: chattering torques
// stay visible).
//
// Thread safety: pure functions.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace results::svg {

struct Line {
  std::string label{};  ///< legend entry; empty = not in the legend
  std::vector<double> x{}, y{};
  std::string color{};  ///< CSS colour; empty = next of the palette
  bool dashed = false;
  double width = 1.6;  ///< px
};

struct Band {
  std::string label{};
  std::vector<double> x{}, lower{}, upper{};
  std::string color{};  ///< empty = palette colour of the same index as the band
  double opacity = 0.18;
};

struct Axis {
  std::string label;
  bool log = false;                ///< log10 scale (values <= 0 are not drawn)
  std::optional<double> min, max;  ///< fixed range; default from the data
  /// Named categories: ticks at these positions with these labels instead of numbers (a
  /// box plot's or bar chart's groups). Empty: numeric ticks.
  std::vector<std::pair<double, std::string>> categories;
};

struct Plot {
  std::string title;
  Axis x, y;
  std::vector<Line> lines;
  std::vector<Band> bands;
  int width = 560, height = 320;  ///< px
  bool equal_aspect = false;      ///< same scale on x and y (paths in the plane)
  std::size_t max_points = 1000;  ///< per polyline
};

/// The palette used for lines without a colour (colour-blind friendly, 8 entries).
const std::vector<std::string>& palette();

/// About `target` round tick values (1, 2, 5 x 10^k steps) covering [lo, hi]. lo < hi.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);
/// Powers of ten covering [lo, hi] (lo > 0), thinned to at most ~8 labels.
std::vector<double> log_ticks(double lo, double hi);

/// Indices of at most max_points samples of y (first and last kept; per bucket the min and
/// max in their original order). max_points >= 4; all indices if n <= max_points.
std::vector<std::size_t> decimate(const std::vector<double>& y, std::size_t max_points);

/// The <svg> element (with xmlns, width, height, viewBox). Never emits NaN or inf.
std::string render(const Plot& plot);

/// XML/HTML text escape (& < > " ').
std::string escape(const std::string& text);

}  // namespace results::svg
