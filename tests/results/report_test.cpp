// HTML report: structure, well-formed SVG, finite numbers; a headless-browser screenshot when
// chromium is available (required in CI: env CI=true).
#include "results/report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "plant/model_json.hpp"
#include "results/files.hpp"
#include "test_support.hpp"
#include "tuner/diagnostics.hpp"

namespace results {
namespace {
namespace fs = std::filesystem;

/// A plausible trace of a mobile manipulator (nq = 8: x, y, theta, 2 wheels, 3 joints;
/// nv = 5) following a circle of radius 1 m for 4 s at 1 kHz, with decaying errors and a
/// chattering torque.
tuner::Trace synthetic_trace() {
  tuner::Trace t;
  const int n = 4001, nq = 8, nv = 5;
  t.samples = n;
  t.nq = nq;
  t.nv = nv;
  t.t.resize(n);
  t.q.setZero(nq, n);
  t.eta.setZero(nv, n);
  t.base_ref.setZero(3, n);
  t.q_ref.setZero(nv, n);
  t.qd_ref.setZero(nv, n);
  t.error.setZero(nv, n);
  t.tau_cmd.setZero(nv, n);
  t.tau_applied.setZero(nv, n);
  t.ee_error.resize(n);
  t.lateral.resize(n);
  t.along_track.resize(n);
  for (int k = 0; k < n; ++k) {
    const double time = 1e-3 * k, th = 0.5 * time, decay = std::exp(-3 * time);
    t.t[k] = time;
    t.base_ref(0, k) = std::sin(th);
    t.base_ref(1, k) = 1 - std::cos(th);
    t.base_ref(2, k) = th;
    t.q(0, k) = (1 + 0.05 * decay) * std::sin(th);
    t.q(1, k) = 1 - (1 + 0.05 * decay) * std::cos(th) + 0.05 * decay;
    for (int c = 0; c < nv; ++c) {
      t.error(c, k) = 0.1 * (c + 1) * decay * std::cos(5 * time + c);
      t.tau_applied(c, k) = (c + 1) * (decay + 0.2 * std::sin(200 * time));
    }
    t.ee_error[k] = 0.02 * decay + 1e-4;
    t.lateral[k] = 0.05 * decay;
  }
  return t;
}

TEST(Report, VerdictComesFirstWithTheWarningsAndWhereEachGainSits) {
  nlohmann::json record = test::synthetic_record();
  tuner::Diagnostics d;
  d.parameters = tuner::parameter_positions(
      tuner::Bounds{Eigen::Vector2d(0.5, 0.1), Eigen::Vector2d(1.0, 500.0), {false, true}},
      {"alpha", "lambda_arm"}, Eigen::Vector2d(0.75, 499.0), d.thresholds);
  d.tuning_cost = 0.2;
  d.validation_cost = 0.9;
  d.heldout_ratio = 4.5;
  tuner::add_flags(&d);
  for (auto& run : record["runs"]) run["diagnostics"] = d.to_json();
  const std::string html = render_report_html(record, {});
  const size_t verdict = html.find("<section id=\"verdict\"");
  ASSERT_NE(verdict, std::string::npos);
  EXPECT_LT(verdict, html.find("<section id=\"gains\""));
  EXPECT_LT(html.find("<section id=\"metrics\""), html.find("<section id=\"provenance\""));
  EXPECT_NE(html.find("deployability warning(s)"), std::string::npos);
  EXPECT_NE(html.find("lambda_arm = 499 is within 1.0 % of its upper bound 500"),
            std::string::npos);
  EXPECT_NE(html.find("held-out cost 0.9 is 4.5 times the tuning cost 0.2"), std::string::npos);
  EXPECT_NE(html.find("class=\"range edge\""), std::string::npos);  // lambda_arm's bar
  EXPECT_NE(html.find("left:49.0%"), std::string::npos);            // alpha at the middle
  EXPECT_EQ(test::check_markup(html), "");
}

TEST(Report, EverySectionWellFormedAndFinite) {
  nlohmann::json record = test::synthetic_record();
  // The resolved plant gives the torque plots their limit lines.
  record["job_resolved"]["plant"] = plant::description_to_json(plant::default_description());
  const tuner::Trace trace = synthetic_trace();
  ReportInputs in;
  in.run_folder = "runs/fosmc-circle/20250314T092653Z-1-0";
  in.traces = {{"nominal", &trace, false}, {"payload", &trace, true}};
  const std::string html = render_report_html(record, in);
  for (const char* id : {"summary", "verdict", "provenance", "gains", "runs", "convergence",
                         "tracking", "errors", "torques", "metrics"})
    EXPECT_NE(html.find(std::string("<section id=\"") + id + "\""), std::string::npos) << id;
  EXPECT_EQ(test::check_markup(html), "");
  EXPECT_TRUE(test::attributes_finite(html));
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"))
      << "no external resources";
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  // 1 convergence + per trace: path, ee error, and the errors and torques of the wheels and of
  // the arm joints in panels of their own.
  size_t svgs = 0;
  for (size_t i = 0; (i = html.find("<svg", i)) != std::string::npos; ++i) ++svgs;
  EXPECT_EQ(svgs, 1u + 2u * 6u);
  EXPECT_NE(html.find("Wheel torques: nominal"), std::string::npos);
  EXPECT_NE(html.find("torque limits (dashed)"), std::string::npos);
  EXPECT_NE(html.find("Joint errors q_ref - q: payload (held out)"), std::string::npos);
  // Metric tables: grouped, with units.
  EXPECT_NE(html.find("<td>arm joints</td><td>joint_rmse</td><td>rad</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>actuators</td><td>chattering</td><td>N m/s</td>"), std::string::npos);
  EXPECT_NE(html.find("1/s^(2-alpha)"), std::string::npos) << "gain units";
  EXPECT_NE(html.find("0123456789abcdef"), std::string::npos) << "provenance";
  EXPECT_NE(html.find("Held-out scenarios"), std::string::npos);
  EXPECT_NE(html.find("joint_rmse"), std::string::npos);
  // No polyline longer than 1000 points.
  for (size_t i = 0; (i = html.find("<polyline points=\"", i)) != std::string::npos;) {
    const size_t end = html.find('"', i + 18);
    const std::string pts = html.substr(i, end - i);
    EXPECT_LE(static_cast<size_t>(std::count(pts.begin(), pts.end(), ',')), 1000u);
    i = end;
  }
  // Without traces the sections are still there.
  const std::string bare = render_report_html(record, {});
  EXPECT_NE(bare.find("<section id=\"torques\""), std::string::npos);
  EXPECT_NE(bare.find("No trace"), std::string::npos);
  EXPECT_EQ(test::check_markup(bare), "");

  const auto dir = test::temp_dir("report");
  write_file_atomically(dir / "report.html", html);

  const char* chromium = "/usr/bin/chromium";
  const char* ci = std::getenv("CI");
  const bool in_ci = ci && std::string(ci) == "true";
  if (!fs::exists(chromium)) {
    if (in_ci) FAIL() << "chromium is required in CI (scripts/setup.sh installs it)";
    GTEST_SKIP() << "chromium not installed: screenshot check skipped";
  }
  const fs::path png = dir / "report.png";
  const std::string profile = (dir / "profile").string();
  const std::string cmd = std::string(chromium) +
                          " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
                          " --disable-background-networking --disable-component-update"
                          " --disable-sync --user-data-dir=" +
                          profile + " --screenshot=" + png.string() +
                          " --window-size=1200,2400 file://" + (dir / "report.html").string() +
                          " > " + (dir / "chromium.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_file(dir / "chromium.log");
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 20000u);
  if (const char* keep = std::getenv("RESULTS_KEEP_SCREENSHOT"))
    fs::copy_file(png, keep, fs::copy_options::overwrite_existing);
}

}  // namespace
}  // namespace results
