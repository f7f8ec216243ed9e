// The in-tree SVG plotter: ticks, decimation, well-formed output without non-finite numbers.
#include "results/svg_plot.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "test_support.hpp"

namespace results::svg {
namespace {

TEST(NiceTicks, RoundSteps) {
  EXPECT_EQ(nice_ticks(0, 1, 5), (std::vector<double>{0, 0.2, 0.4, 0.6000000000000001, 0.8, 1}));
  const auto t = nice_ticks(-3.7, 12.2, 6);
  ASSERT_GE(t.size(), 4u);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 2.5);
  EXPECT_GE(t.front(), -3.7);
  EXPECT_LE(t.back(), 12.2);
  EXPECT_TRUE(nice_ticks(1, 1).empty());
  EXPECT_EQ(log_ticks(0.05, 2000), (std::vector<double>{0.1, 1, 10, 100, 1000}));
  EXPECT_EQ(log_ticks(0.7, 12), (std::vector<double>{1, 2, 5, 10}));
  EXPECT_LE(log_ticks(1e-20, 1e20).size(), 9u);
}

TEST(Decimate, KeepsPeaksEndsAndTheLimit) {
  std::vector<double> y(100000);
  for (size_t i = 0; i < y.size(); ++i) y[i] = std::sin(0.001 * static_cast<double>(i));
  y[54321] = 10.0;  // a spike
  const auto idx = decimate(y, 1000);
  EXPECT_LE(idx.size(), 1000u);
  EXPECT_EQ(idx.front(), 0u);
  EXPECT_EQ(idx.back(), y.size() - 1);
  EXPECT_NE(std::find(idx.begin(), idx.end(), 54321u), idx.end());
  EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
  EXPECT_EQ(decimate({1, 2, 3}, 1000).size(), 3u);
}

TEST(Render, WellFormedAndFiniteWithBadData) {
  Plot p;
  p.title = "A <title> & more";
  p.y.log = true;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  p.lines.push_back({"with gaps", {1, 2, 3, 4, 5}, {1, nan, 10, -1, inf}});
  p.bands.push_back({"band", {1, 2, 3}, {0.5, 1, 2}, {2, 4, 20}});
  std::vector<double> x(5000), y(5000);
  for (int i = 0; i < 5000; ++i) x[i] = i, y[i] = 1 + i;
  p.lines.push_back({"long", x, y, "#123456", true, 1.0});
  const std::string s = render(p);
  EXPECT_EQ(test::check_markup(s), "");
  EXPECT_TRUE(test::attributes_finite(s)) << s;
  EXPECT_NE(s.find("A &lt;title&gt; &amp; more"), std::string::npos);
  EXPECT_NE(s.find("stroke-dasharray"), std::string::npos);
  // The long line is decimated.
  const size_t at = s.find("stroke=\"#123456\"");
  ASSERT_NE(at, std::string::npos);
  const size_t start = s.rfind("points=\"", at);
  const std::string pts = s.substr(start, at - start);
  EXPECT_LE(static_cast<size_t>(std::count(pts.begin(), pts.end(), ',')), 1000u);
  // Empty plot and constant data do not break.
  EXPECT_EQ(test::check_markup(render(Plot{})), "");
  Plot flat;
  flat.lines.push_back({"flat", {0, 1}, {2, 2}});
  flat.equal_aspect = true;
  const std::string f = render(flat);
  EXPECT_EQ(test::check_markup(f), "");
  EXPECT_TRUE(test::attributes_finite(f));
}

}  // namespace
}  // namespace results::svg

namespace results::svg {
namespace {

// The <text> labels of a rendered plot, in order.
std::vector<std::string> texts(const std::string& svg) {
  std::vector<std::string> out;
  for (size_t i = 0; (i = svg.find("<text", i)) != std::string::npos; ++i) {
    const size_t b = svg.find('>', i) + 1, e = svg.find("</text>", b);
    out.push_back(svg.substr(b, e - b));
  }
  return out;
}

TEST(Render, LogAxesArePaddedToWholeDecadesWithOneLabelStyle) {
  Plot p;
  p.y.log = true;
  p.lines.push_back({"cost", {0, 1, 2, 3}, {3e-2, 4e-3, 6e-4, 2.5e-4}});
  const std::vector<std::string> t = texts(render(p));
  // Data 2.5e-4 .. 3e-2: the axis runs from 1e-4 to 1e-1, every decade labelled alike.
  for (const char* want : {"1e-4", "1e-3", "1e-2", "1e-1"})
    EXPECT_NE(std::find(t.begin(), t.end(), want), t.end()) << want;
  for (const char* mixed : {"0.01", "0.1", "0.001"})
    EXPECT_EQ(std::find(t.begin(), t.end(), mixed), t.end()) << mixed;
  // Within [0.01, 1000] plain numbers.
  Plot q;
  q.y.log = true;
  q.lines.push_back({"cost", {0, 1}, {0.3, 40}});
  const std::vector<std::string> u = texts(render(q));
  for (const char* want : {"0.1", "1", "10", "100"})
    EXPECT_NE(std::find(u.begin(), u.end(), want), u.end()) << want;
  // Less than a decade of data: the enclosing 1-2-5 values, not whole decades (0.1 .. 10
  // would flatten a 10 % change).
  Plot r;
  r.y.log = true;
  r.lines.push_back({"cost", {0, 1}, {0.95, 1.05}});
  const std::vector<std::string> w = texts(render(r));
  for (const char* want : {"0.5", "1", "2"})
    EXPECT_NE(std::find(w.begin(), w.end(), want), w.end()) << want;
  EXPECT_EQ(std::find(w.begin(), w.end(), "10"), w.end());
  // 1000 and up switch the whole axis to the exponent style.
  Plot big;
  big.y.log = true;
  big.lines.push_back({"cost", {0, 1}, {3.0, 4000.0}});
  const std::vector<std::string> v = texts(render(big));
  EXPECT_NE(std::find(v.begin(), v.end(), "1e3"), v.end());
  EXPECT_EQ(std::find(v.begin(), v.end(), "1e+03"), v.end());
}

}  // namespace
}  // namespace results::svg
