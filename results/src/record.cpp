#include "results/record.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "controllers/gain_file.hpp"
#include "results/files.hpp"
#include "results/number_format.hpp"

namespace results {
using nlohmann::json;

namespace {

template <typename T>
void read_field(const json& j, const char* key, T* out) {
  if (!j.contains(key)) return;
  try {
    *out = j.at(key).get<T>();
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("provenance.") + key + ": wrong type (" +
                                j.at(key).type_name() + ")");
  }
}

}  // namespace

json Provenance::to_json() const {
  return {{"tool_version", tool_version}, {"job_hash", job_hash},   {"host", host},
          {"threads", threads},           {"processes", processes}, {"started_utc", started_utc},
          {"finished_utc", finished_utc}, {"command", command}};
}

Provenance Provenance::from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("provenance: must be an object");
  Provenance p;
  read_field(j, "tool_version", &p.tool_version);
  read_field(j, "job_hash", &p.job_hash);
  read_field(j, "host", &p.host);
  read_field(j, "threads", &p.threads);
  read_field(j, "processes", &p.processes);
  read_field(j, "started_utc", &p.started_utc);
  read_field(j, "finished_utc", &p.finished_utc);
  read_field(j, "command", &p.command);
  return p;
}

std::vector<std::string> channel_names(const controllers::Controller& controller) {
  return controllers::channel_names(controller.nominal_model());
}

json param_info_json(const controllers::ParamInfo& p) {
  return {{"name", p.name},
          {"unit", p.unit},
          {"description", p.description},
          {"default", p.default_value},
          {"lower", p.lower},
          {"upper", p.upper},
          {"log_scale", p.log_scale}};
}

json rbf_params_json(const controllers::RbfParams& rbf) {
  json centres = json::array();
  for (Eigen::Index i = 0; i < rbf.centres.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < rbf.centres.cols(); ++j) row.push_back(rbf.centres(i, j));
    centres.push_back(row);
  }
  json widths = json::array(), weights = json::array();
  for (Eigen::Index j = 0; j < rbf.widths.size(); ++j) widths.push_back(rbf.widths[j]);
  for (Eigen::Index j = 0; j < rbf.initial_weights.size(); ++j)
    weights.push_back(rbf.initial_weights[j]);
  return {{"inputs", rbf.centres.rows()},
          {"hidden", rbf.centres.cols()},
          {"centres", centres},
          {"widths", widths},
          {"weights", weights}};
}

json controller_json(const controllers::Controller& controller) {
  const auto& s = controller.settings();
  json params = json::array();
  for (const auto& p : controller.parameters()) params.push_back(param_info_json(p));
  const json fractional = controllers::fractional_settings_json(s.fractional);
  const json settings = controllers::controller_settings_json(s);
  json rbf = settings["rbf"];
  rbf["inputs"] = s.rbf.input == controllers::RbfInput::kErrorAndRate ? 2 : 1;
  return {{"type", controller.type()},
          {"parameters", params},
          {"channels", channel_names(controller)},
          {"control_period", s.control_period},
          {"fractional", fractional},
          {"rbf_options", rbf},
          {"switching", controllers::to_string(s.switching)},
          {"settings", settings}};
}

json campaign_record(const json& job_as_given, const json& job_resolved,
                     const Provenance& provenance, const std::vector<tuner::RunResult>& runs,
                     const json& extra) {
  if (!extra.is_object())
    throw std::invalid_argument(std::string("campaign_record: extra: must be an object, got ") +
                                extra.type_name());
  json record = {{"format", kRecordFormat},
                 {"schema_version", kRecordSchemaVersion},
                 {"provenance", provenance.to_json()},
                 {"job", job_as_given},
                 {"job_resolved", job_resolved}};
  for (const auto& [key, value] : extra.items()) {
    if (record.contains(key) || key == "runs")
      throw std::invalid_argument("campaign_record: extra: key '" + key + "' is reserved");
    record[key] = value;
  }
  json out_runs = json::array();
  for (const auto& run : runs) {
    json r = run.to_json();
    json rbf = json::array();
    for (const auto& channel : run.best_params.rbf) rbf.push_back(rbf_params_json(channel));
    r["best_rbf"] = rbf;
    out_runs.push_back(std::move(r));
  }
  record["runs"] = std::move(out_runs);
  return record;
}

std::string history_csv(const std::vector<tuner::RunResult>& runs) {
  std::string out = "optimizer,seed,evaluations,best_cost\n";
  for (const auto& run : runs) {
    std::string label = run.optimizer;
    if (label.find_first_of(",\"\n") != std::string::npos) {
      std::string q = "\"";
      for (char c : label) q += c == '"' ? std::string("\"\"") : std::string(1, c);
      label = q + "\"";
    }
    for (const auto& [evals, cost] : run.summary.history)
      out += label + "," + std::to_string(run.seed) + "," + std::to_string(evals) + "," +
             shortest(cost) + "\n";
  }
  return out;
}

json load_campaign(const std::filesystem::path& path) {
  std::filesystem::path file = path;
  if (std::filesystem::is_directory(file)) file /= "result.json";
  const std::string text = read_file(file);
  json record;
  try {
    record = json::parse(text);
  } catch (const json::parse_error& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
  if (!record.is_object() || record.value("format", std::string()) != kRecordFormat)
    throw std::runtime_error(file.string() + ": /format: expected \"" + kRecordFormat +
                             "\" (not a campaign record)");
  if (!record.contains("schema_version") || !record["schema_version"].is_number_integer() ||
      (record["schema_version"].get<int>() != kRecordSchemaVersion &&
       record["schema_version"].get<int>() != 1))
    throw std::runtime_error(file.string() + ": /schema_version: expected 1 or " +
                             std::to_string(kRecordSchemaVersion));
  if (!record.contains("runs") || !record["runs"].is_array())
    throw std::runtime_error(file.string() + ": /runs: must be an array");
  return record;
}

double record_number(const json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  throw std::invalid_argument("expected a number, \"inf\", \"-inf\", \"nan\" or null, got " +
                              j.dump());
}

size_t best_run_index(const json& record) {
  const json& runs = record.at("runs");
  if (runs.empty()) throw std::invalid_argument("record: /runs: has no runs");
  auto best_of = [&](auto cost_of) {
    size_t best = runs.size();
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < runs.size(); ++i) {
      const double c = cost_of(runs[i]);
      if (std::isfinite(c) && c < best_cost) {
        best_cost = c;
        best = i;
      }
    }
    return best;
  };
  size_t i = best_of([](const json& r) { return record_number(r.value("tuning_cost", json())); });
  if (i < runs.size()) return i;
  i = best_of([](const json& r) {
    return r.contains("summary") ? record_number(r["summary"].value("best_cost", json()))
                                 : std::numeric_limits<double>::quiet_NaN();
  });
  return i < runs.size() ? i : 0;
}

size_t find_run(const json& record, const std::string& optimizer, std::uint64_t seed) {
  const json& runs = record.at("runs");
  std::string present;
  for (size_t i = 0; i < runs.size(); ++i) {
    const std::string label = runs[i].value("optimizer", std::string());
    const std::uint64_t s = runs[i].value("seed", std::uint64_t{0});
    if (label == optimizer && s == seed) return i;
    present += (present.empty() ? "" : ", ") + label + "/" + std::to_string(s);
  }
  throw std::invalid_argument("no run with optimizer '" + optimizer + "' and seed " +
                              std::to_string(seed) +
                              " (runs: " + (present.empty() ? std::string("none") : present) + ")");
}

double record_failure_penalty(const json& record) {
  if (record.contains("failure_penalty")) return record_number(record["failure_penalty"]);
  const json::json_pointer ptr("/job_resolved/objective/failure_penalty");
  if (record.contains(ptr)) return record_number(record[ptr]);
  return 100.0;
}

}  // namespace results
