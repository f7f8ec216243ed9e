// Shared helpers of the results tests: synthetic runs and records (no simulation), and a
// small XML well-formedness check for the SVG/HTML output.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include "controllers/controller.hpp"
#include "plant/model.hpp"
#include "plant/model_json.hpp"
#include "results/record.hpp"
#include "tuner/campaign.hpp"

namespace results::test {

/// A fresh empty folder under the test binary's temp area.
inline std::filesystem::path temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("results_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// The FOSMC controller on the default mobile manipulator (for controller_json()).
inline const controllers::Controller& fosmc() {
  static const plant::Model model(plant::default_description());
  static const auto controller = [] {
    controllers::ControllerSettings s;
    s.rbf.enabled = true;
    s.rbf.input = controllers::RbfInput::kSlidingVariable;  // the one-input networks below
    return controllers::make_controller("fosmc", model, s);
  }();
  return *controller;
}

/// A run with a geometric convergence history: best cost = final * (1 + 9 r^k).
inline tuner::RunResult synthetic_run(const std::string& optimizer, std::uint64_t seed,
                                      double final_cost, int batches = 20, int batch = 10) {
  const auto& c = fosmc();
  tuner::RunResult r;
  r.optimizer = optimizer;
  r.seed = seed;
  r.run_index = seed;
  r.summary.algorithm = optimizer;
  r.summary.termination = tuner::Summary::Termination::kMaxEvaluations;
  r.summary.finished = true;
  r.summary.evaluations = static_cast<std::int64_t>(batches) * batch;
  r.summary.batches = batches;
  r.summary.wall_time_s = 0.01 * batches;
  for (int k = 1; k <= batches; ++k)
    r.summary.history.emplace_back(static_cast<std::int64_t>(k) * batch,
                                   final_cost * (1 + 9 * std::pow(0.7, k - 1)));
  r.summary.best_cost = r.summary.history.back().second;
  r.best_params = c.default_params();
  r.tuned_names = {"lambda_arm", "k_arm"};
  const int ia = c.parameter_index("lambda_arm"), ik = c.parameter_index("k_arm");
  r.best_params.values[static_cast<size_t>(ia)] = 12.5 + static_cast<double>(seed);
  r.best_params.values[static_cast<size_t>(ik)] = 150.0 / 3.0;
  r.best_x = Eigen::Vector2d(r.best_params.values[static_cast<size_t>(ia)],
                             r.best_params.values[static_cast<size_t>(ik)]);
  r.summary.best_x = r.best_x;
  r.tuning_cost = final_cost;
  r.validation_cost = final_cost * 1.3;
  for (const char* name : {"nominal", "wind"}) {
    tuner::ScenarioScore s;
    s.scenario = name;
    s.cost = final_cost;
    s.result.metrics.joint_rmse = 0.01 * final_cost;
    s.result.metrics.duration = 2.0;
    r.tuning.push_back(s);
  }
  tuner::ScenarioScore v;
  v.scenario = "payload";
  v.cost = final_cost * 1.3;
  v.result.metrics.joint_rmse = 0.013 * final_cost;
  r.validation.push_back(v);
  // One pre-fitted network per channel.
  for (int ch = 0; ch < c.num_channels(); ++ch) {
    auto net = controllers::RbfParams::uniform(1, 5, -2.0, 2.0, 1.0);
    for (int j = 0; j < 5; ++j) net.initial_weights[j] = 0.1 * (j - 2) + 0.01 * ch;
    r.best_params.rbf.push_back(net);
  }
  return r;
}

inline Provenance synthetic_provenance() {
  Provenance p;
  p.tool_version = "0.1.0";
  p.job_hash = "0123456789abcdef";
  p.host = "testhost";
  p.threads = 2;
  p.started_utc = "2025-03-14T09:26:53Z";
  p.finished_utc = "2025-03-14T09:30:00Z";
  p.command = "tuner run jobs/examples/fosmc-circle.json";
  return p;
}

/// Record of optimizers {"pso", "random"} x seeds {1, 2, 3}; pso better than random.
inline nlohmann::json synthetic_record(std::vector<tuner::RunResult>* runs_out = nullptr) {
  std::vector<tuner::RunResult> runs;
  const double pso[] = {0.8, 0.7, 0.9}, rnd[] = {1.5, 1.2, 1.9};
  for (int s = 0; s < 3; ++s) runs.push_back(synthetic_run("pso", s + 1, pso[s]));
  for (int s = 0; s < 3; ++s) runs.push_back(synthetic_run("random", s + 1, rnd[s]));
  const nlohmann::json job = {{"name", "fosmc-circle"}, {"controller", {{"type", "fosmc"}}}};
  nlohmann::json resolved = job;
  resolved["objective"] = {{"failure_penalty", 100.0}};
  resolved["plant"] = plant::description_to_json(plant::default_description());
  const nlohmann::json extra = {{"controller", controller_json(fosmc())},
                                {"failure_penalty", 100.0}};
  if (runs_out) *runs_out = runs;
  return campaign_record(job, resolved, synthetic_provenance(), runs, extra);
}

/// Checks that `text` is well-formed XML-ish markup: every tag closed in order (void HTML
/// elements and <!DOCTYPE> excepted), attributes quoted. Returns "" or the first problem.
inline std::string check_markup(const std::string& text) {
  static const std::vector<std::string> void_elements = {"meta", "br",   "hr",
                                                         "img",  "link", "input"};
  std::vector<std::string> stack;
  size_t i = 0;
  while ((i = text.find('<', i)) != std::string::npos) {
    const size_t end = text.find('>', i);
    if (end == std::string::npos) return "unterminated tag at " + std::to_string(i);
    std::string tag = text.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty()) return "empty tag";
    if (tag[0] == '!') continue;  // doctype / comment
    if (tag.find('<') != std::string::npos) return "'<' inside tag: " + tag;
    size_t quotes = 0;
    for (char c : tag) quotes += c == '"';
    if (quotes % 2) return "unbalanced quotes in <" + tag + ">";
    const bool closing = tag[0] == '/';
    const bool self_closing = tag.back() == '/';
    std::string name = tag.substr(closing ? 1 : 0);
    name = name.substr(0, name.find_first_of(" \t\n/"));
    if (closing) {
      if (stack.empty() || stack.back() != name)
        return "</" + name + "> does not close <" + (stack.empty() ? "" : stack.back()) + ">";
      stack.pop_back();
    } else if (!self_closing &&
               std::find(void_elements.begin(), void_elements.end(), name) == void_elements.end()) {
      stack.push_back(name);
    }
  }
  if (!stack.empty()) return "<" + stack.back() + "> never closed";
  return "";
}

/// No attribute value holds a non-finite number ("nan", "inf" as a word, any case).
inline bool attributes_finite(const std::string& text) {
  static const std::regex attribute("=\"([^\"]*)\"");
  static const std::regex non_finite("(^|[^A-Za-z])(nan|inf)([^A-Za-z]|$)", std::regex::icase);
  for (auto it = std::sregex_iterator(text.begin(), text.end(), attribute);
       it != std::sregex_iterator(); ++it)
    if (std::regex_search((*it)[1].str(), non_finite)) return false;
  return true;
}

}  // namespace results::test
