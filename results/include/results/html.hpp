// Building blocks of the self-contained HTML pages (report, comparison): page shell with
// inline CSS, tables, and the anytime-curve plot. No external resources.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "results/stats.hpp"

namespace results {

/// <!DOCTYPE html> page with inline CSS; `body` is inserted as is (already escaped HTML).
std::string html_page(const std::string& title, const std::string& body);

/// <table> with a header row; cells are escaped.
std::string html_table(const std::vector<std::string>& head,
                       const std::vector<std::vector<std::string>>& rows);

/// Median best cost vs evaluations per (label, curve), log cost axis, as SVG; the min-max
/// bands only for up to two curves (more overlap into an unreadable smear: the box plot of
/// the final costs shows the spread then).
std::string anytime_plot(const std::vector<std::pair<std::string, AnytimeCurve>>& curves,
                         const std::string& title, int width = 900, int height = 380);

/// Box plot per named group of values (median, quartiles, whiskers to min and max, every value
/// as a dot), log axis when every value is > 0, as SVG. Non-finite values are left out.
std::string box_plot(const std::vector<std::pair<std::string, std::vector<double>>>& groups,
                     const std::string& title, const std::string& ylabel, int width = 900,
                     int height = 360);

}  // namespace results
