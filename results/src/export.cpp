#include "results/export.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <regex>
#include <stdexcept>

#include "controllers/rbf_network.hpp"
#include "controllers/runtime.hpp"
#include "plant/model_json.hpp"
#include "results/number_format.hpp"
#include "results/record.hpp"

namespace results {
using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& pointer, const std::string& rule) {
  throw std::invalid_argument(pointer + ": " + rule);
}

const json& at(const json& j, const std::string& key, const std::string& pointer) {
  if (!j.is_object() || !j.contains(key)) bad(pointer + "/" + key, "missing");
  return j.at(key);
}

double number_at(const json& j, const std::string& key, const std::string& pointer) {
  const json& v = at(j, key, pointer);
  if (!v.is_number()) bad(pointer + "/" + key, std::string("must be a number, got ") + v.dump());
  return v.get<double>();
}

std::string string_at(const json& j, const std::string& key, const std::string& pointer) {
  const json& v = at(j, key, pointer);
  if (!v.is_string()) bad(pointer + "/" + key, std::string("must be a string, got ") + v.dump());
  return v.get<std::string>();
}

RbfChannel rbf_channel(const json& j, const std::string& name, const std::string& pointer) {
  return controllers::parse_gain_rbf_channel(j, name, pointer);
}

json rbf_channel_json(const RbfChannel& c) {
  return {{"channel", c.channel}, {"inputs", c.inputs()}, {"hidden", c.hidden()},
          {"centres", c.centres}, {"widths", c.widths},   {"weights", c.weights}};
}

std::string identifier(const std::string& s) {
  std::string out;
  for (char ch : s) out += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  if (out.empty() || std::isdigit(static_cast<unsigned char>(out[0]))) out = "_" + out;
  return out;
}

std::string comment_safe(std::string s) {
  for (size_t p; (p = s.find("*/")) != std::string::npos;) s.replace(p, 2, "* /");
  for (char& ch : s)
    if (ch == '\n' || ch == '\r') ch = ' ';
  return s;
}

std::string provenance_line(const GainSet& g) {
  const json& p = g.provenance;
  auto str = [&](const char* k) {
    return p.contains(k) && p[k].is_string() ? p[k].get<std::string>() : std::string("?");
  };
  std::string line = "generated from " + str("run_folder") + " by tuner " + str("tool_version") +
                     ", job hash " + str("job_hash");
  if (p.contains("optimizer")) line += "; optimizer " + str("optimizer");
  if (p.contains("seed") && p["seed"].is_number()) line += ", seed " + p["seed"].dump();
  if (p.contains("tuning_cost") && p["tuning_cost"].is_number())
    line += ", tuning cost " + shortest(p["tuning_cost"].get<double>());
  return line;
}

/// YAML scalar of a JSON value (floats canonical, strings double-quoted JSON-style).
std::string yaml_scalar(const json& v, const std::string& what) {
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!std::isfinite(d)) bad(what, "must be finite");
    return canonical_float(d);
  }
  if (v.is_number_integer() || v.is_boolean() || v.is_string()) return v.dump();
  if (v.is_null()) bad(what, "has no value");
  bad(what, "unsupported value " + v.dump());
}

std::string yaml_float_array(const std::vector<double>& v, const std::string& what) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) bad(what + "/" + std::to_string(i), "must be finite");
    s += (i ? ", " : "") + canonical_float(v[i]);
  }
  return s + "]";
}

std::vector<double> flatten(const std::vector<std::vector<double>>& m) {
  std::vector<double> v;
  for (const auto& row : m) v.insert(v.end(), row.begin(), row.end());
  return v;
}

/// One leaf of a JSON value as the text formats write it. Objects nest by key; an array of
/// numbers (any nesting depth) is one leaf of its values in row-major order; the elements of
/// any other array are siblings named "<key>_<index>".
struct Leaf {
  std::vector<std::string> path;
  json value;         // a scalar (number, boolean, string, null) or a flat array of numbers
  std::string shape;  // "3 x 3" for a nested array of numbers, else empty
};

bool numeric_array(const json& v, std::vector<size_t>* dims, size_t depth, json* flat) {
  if (v.is_number()) {
    flat->push_back(v);
    return true;
  }
  if (!v.is_array() || v.empty()) return false;
  if (dims->size() <= depth) dims->push_back(v.size());
  if ((*dims)[depth] != v.size()) return false;  // ragged
  for (const auto& e : v)
    if (!numeric_array(e, dims, depth + 1, flat)) return false;
  return true;
}

void flatten_into(const json& v, std::vector<std::string>& path, std::vector<Leaf>& out) {
  if (v.is_object()) {
    for (const auto& [key, value] : v.items()) {
      path.push_back(key);
      flatten_into(value, path, out);
      path.pop_back();
    }
    return;
  }
  if (v.is_array()) {
    std::vector<size_t> dims;
    json flat = json::array();
    if (numeric_array(v, &dims, 0, &flat)) {
      std::string shape;
      if (dims.size() > 1)
        for (size_t d = 0; d < dims.size(); ++d)
          shape += (d ? " x " : "") + std::to_string(dims[d]);
      out.push_back({path, flat, shape});
      return;
    }
    if (v.empty()) {
      out.push_back({path, v, ""});
      return;
    }
    const std::string key = path.back();
    for (size_t i = 0; i < v.size(); ++i) {
      path.back() = key + "_" + std::to_string(i);
      flatten_into(v[i], path, out);
    }
    path.back() = key;
    return;
  }
  out.push_back({path, v, ""});
}

/// The leaves of every structured block of a gain file beyond its parameters and networks:
/// fractional, settings, plant_hash, plant (in that order; empty blocks left out).
std::vector<Leaf> structure_leaves(const GainSet& g) {
  std::vector<Leaf> out;
  std::vector<std::string> path;
  for (const auto& [key, block] : {std::pair<const char*, const json*>{"fractional", &g.fractional},
                                   {"settings", &g.settings}}) {
    if (!block->is_object()) continue;
    path = {key};
    flatten_into(*block, path, out);
  }
  if (!g.plant_hash.empty()) out.push_back({{"plant_hash"}, g.plant_hash, ""});
  if (g.plant.is_object()) {
    path = {"plant"};
    flatten_into(g.plant, path, out);
  }
  return out;
}

std::string joined(const std::vector<std::string>& path, const std::string& sep) {
  std::string s;
  for (const auto& p : path) s += (s.empty() ? "" : sep) + p;
  return s;
}

}  // namespace

GainSet gain_set_from_record(const json& record, const std::string& optimizer,
                             std::optional<std::uint64_t> seed, const std::string& run_folder) {
  const json& runs = at(record, "runs", "");
  if (!runs.is_array() || runs.empty()) bad("/runs", "has no runs");
  size_t index;
  if (optimizer.empty()) {
    if (seed) bad("seed", "given without an optimizer label");
    index = best_run_index(record);
  } else if (seed) {
    index = find_run(record, optimizer, *seed);
  } else {
    json subset = {{"runs", json::array()}};
    std::vector<size_t> map;
    for (size_t i = 0; i < runs.size(); ++i)
      if (runs[i].value("optimizer", std::string()) == optimizer) {
        subset["runs"].push_back(runs[i]);
        map.push_back(i);
      }
    if (map.empty()) find_run(record, optimizer, 0);  // throws listing the runs
    index = map[best_run_index(subset)];
  }
  const json& run = runs[index];
  const std::string rp = "/runs/" + std::to_string(index);
  const json& controller = at(record, "controller", "");

  GainSet g;
  g.controller_type = string_at(controller, "type", "/controller");
  g.control_period = number_at(controller, "control_period", "/controller");
  const json& infos = at(controller, "parameters", "/controller");
  const json& values = at(run, "best_values", rp);
  if (!infos.is_array()) bad("/controller/parameters", "must be an array");
  if (!values.is_array() || values.size() != infos.size())
    bad(rp + "/best_values",
        "expected " + std::to_string(infos.size()) +
            " values (one per /controller/parameters entry), got " +
            (values.is_array() ? std::to_string(values.size()) : values.dump()));
  const json tuned = run.value("best_tuned", json::object());
  for (size_t i = 0; i < infos.size(); ++i) {
    const std::string ip = "/controller/parameters/" + std::to_string(i);
    ParamEntry e;
    e.name = string_at(infos[i], "name", ip);
    e.unit = infos[i].value("unit", std::string());
    e.description = infos[i].value("description", std::string());
    if (!values[i].is_number()) bad(rp + "/best_values/" + std::to_string(i), "must be a number");
    e.value = values[i].get<double>();
    e.tuned = tuned.is_object() && tuned.contains(e.name);
    g.parameters.push_back(e);
  }

  std::vector<std::string> channels;
  if (controller.contains("channels"))
    for (const auto& c : controller["channels"]) channels.push_back(c.get<std::string>());
  auto channel_name = [&](size_t c) {
    return c < channels.size() ? channels[c] : "channel_" + std::to_string(c + 1);
  };
  const json best_rbf = run.value("best_rbf", json::array());
  if (!best_rbf.empty()) {
    for (size_t c = 0; c < best_rbf.size(); ++c)
      g.rbf.push_back(
          rbf_channel(best_rbf[c], channel_name(c), rp + "/best_rbf/" + std::to_string(c)));
  } else if (controller.contains("rbf_options") &&
             controller["rbf_options"].value("enabled", false)) {
    const json& o = controller["rbf_options"];
    const std::string op = "/controller/rbf_options";
    const double span = number_at(o, "centre_span", op);
    const auto net = controllers::RbfParams::uniform(static_cast<int>(number_at(o, "inputs", op)),
                                                     static_cast<int>(number_at(o, "hidden", op)),
                                                     -span, span, number_at(o, "width", op));
    const json nj = rbf_params_json(net);
    for (size_t c = 0; c < channels.size(); ++c)
      g.rbf.push_back(rbf_channel(nj, channel_name(c), op));
  }

  const auto alpha = std::find_if(g.parameters.begin(), g.parameters.end(),
                                  [](const ParamEntry& e) { return e.name == "alpha"; });
  if (alpha != g.parameters.end()) {
    // The operator's settings as the controller was built with them. Their alpha is a template
    // (each fractional term runs at its own order, alpha - 1 or 1 - alpha of the parameter
    // alpha), so the parameter alpha is not written there.
    g.fractional = at(controller, "fractional", "/controller");
    g.fractional["h"] = g.control_period;
  }

  if (controller.contains("settings") && !controller["settings"].is_null()) {
    g.settings = controller["settings"];
    if (!g.settings.is_object()) bad("/controller/settings", "must be an object");
  }
  if (record.value("schema_version", kRecordSchemaVersion) == 1)
    g.settings = controllers::settings_of_version_1(g.settings);

  // The nominal plant: the job's plant section as resolved (every field explicit).
  const json::json_pointer plant_ptr("/job_resolved/plant");
  if (!record.contains(plant_ptr)) bad("/job_resolved/plant", "missing: the record names no plant");
  g.plant = record[plant_ptr];
  const plant::ModelDescription nominal_plant = controllers::gain_file_plant(g);  // parsed once
  g.plant = plant::description_to_json(nominal_plant);
  g.plant_hash = plant::description_hash(nominal_plant);

  const json prov = record.value("provenance", json::object());
  g.provenance = {{"tool_version", prov.value("tool_version", std::string())},
                  {"job_hash", prov.value("job_hash", std::string())},
                  {"run_folder", run_folder},
                  {"optimizer", run.value("optimizer", std::string())},
                  {"seed", run.value("seed", std::uint64_t{0})},
                  {"tuning_cost", run.value("tuning_cost", json())},
                  {"validation_cost", run.value("validation_cost", json())},
                  {"host", prov.value("host", std::string())},
                  {"finished_utc", prov.value("finished_utc", std::string())},
                  {"command", prov.value("command", std::string())}};
  // The gain set must load as the runtime library loads it (known controller type, control
  // period > 0, settings, values within their bounds, network sizes): a corrupted record gives
  // no gain file.
  try {
    const plant::Model nominal(nominal_plant);
    const auto c = controllers::controller_from_gain_file(g, nominal);
    controllers::params_from_gain_file(g, *c);
  } catch (const std::invalid_argument& e) {
    bad(rp, std::string("its gains do not load as a gain file: ") + e.what());
  }
  return g;
}

json gain_json(const GainSet& g) {
  if (g.plant.is_null() || g.plant_hash.empty())
    bad("plant", "missing: a gain file names the nominal plant it was tuned on");
  json params = json::array();
  for (const auto& p : g.parameters)
    params.push_back({{"name", p.name},
                      {"value", p.value},
                      {"unit", p.unit},
                      {"description", p.description},
                      {"tuned", p.tuned}});
  json rbf = json::array();
  for (const auto& c : g.rbf) rbf.push_back(rbf_channel_json(c));
  return {{"schema_version", kGainFileSchemaVersion},
          {"controller_type", g.controller_type},
          {"control_period", g.control_period},
          {"parameters", params},
          {"rbf", rbf},
          {"fractional", g.fractional},
          {"settings", g.settings},
          {"plant", g.plant},
          {"plant_hash", g.plant_hash},
          {"provenance", g.provenance}};
}

GainSet parse_gain_json(const json& f) {
  return controllers::parse_gain_file(f);
}

std::string ros2_yaml(const GainSet& g, const std::string& node_name) {
  const std::string node = node_name.empty() ? g.controller_type : node_name;
  static const std::regex ros_name("^(/?[A-Za-z_][A-Za-z0-9_/]*|/\\*\\*)$");
  if (!std::regex_match(node, ros_name))
    bad("node_name '" + node + "'", "must be a ROS name ([A-Za-z_][A-Za-z0-9_/]*) or /**");
  std::string y = "# " + comment_safe(provenance_line(g)) + "\n";
  y += node + ":\n  ros__parameters:\n";
  const std::string in = "    ";
  y += in + "controller_type: " + json(g.controller_type).dump() + "\n";
  y += in + "control_period: " + yaml_scalar(json(g.control_period), "control_period") + "\n";
  for (const auto& p : g.parameters) {
    y += in + p.name + ": " + yaml_scalar(json(p.value), "parameter " + p.name);
    y += "  # " + comment_safe(p.unit) + (p.tuned ? ", tuned" : "") + "\n";
  }
  y += in + "schema_version: " + std::to_string(kGainFileSchemaVersion) + "\n";
  // Nested maps rebuilt from the leaves (depth first, so siblings are contiguous).
  std::vector<std::string> open;
  for (const Leaf& leaf : structure_leaves(g)) {
    size_t common = 0;
    while (common < open.size() && common + 1 < leaf.path.size() &&
           open[common] == leaf.path[common])
      ++common;
    open.resize(common);
    for (size_t d = common; d + 1 < leaf.path.size(); ++d) {
      y += in + std::string(2 * d, ' ') + leaf.path[d] + ":\n";
      open.push_back(leaf.path[d]);
    }
    const std::string pad = in + std::string(2 * (leaf.path.size() - 1), ' ');
    const std::string& key = leaf.path.back();
    const std::string what = joined(leaf.path, "/");
    if (leaf.value.is_null() || (leaf.value.is_array() && leaf.value.empty())) {
      // ROS 2 parameters have no null and no untyped empty array.
      y += pad + "# " + key + ": " + leaf.value.dump() + "\n";
    } else if (leaf.value.is_array()) {
      std::string a = "[";
      for (size_t i = 0; i < leaf.value.size(); ++i)
        a += (i ? ", " : "") + yaml_scalar(leaf.value[i], what + "/" + std::to_string(i));
      y += pad + key + ": " + a + "]" +
           (leaf.shape.empty() ? "" : "  # " + leaf.shape + ", row-major") + "\n";
    } else {
      y += pad + key + ": " + yaml_scalar(leaf.value, what) + "\n";
    }
  }
  if (!g.rbf.empty()) {
    y += in + "rbf:\n";
    y += in + "  channels: [";
    for (size_t c = 0; c < g.rbf.size(); ++c) y += (c ? ", " : "") + json(g.rbf[c].channel).dump();
    y += "]\n";
    for (const auto& c : g.rbf) {
      const std::string w = "rbf/" + c.channel;
      y += in + "  " + c.channel + ":\n";
      y += in + "    inputs: " + std::to_string(c.inputs()) + "\n";
      y += in + "    hidden: " + std::to_string(c.hidden()) + "\n";
      y += in + "    centres: " + yaml_float_array(flatten(c.centres), w + "/centres") +
           "  # row-major, inputs x hidden\n";
      y += in + "    widths: " + yaml_float_array(c.widths, w + "/widths") + "\n";
      y += in + "    weights: " + yaml_float_array(c.weights, w + "/weights") + "\n";
    }
  }
  return y;
}

std::string c_header(const GainSet& g, const HeaderOptions& options) {
  static const std::regex c_identifier("^[A-Za-z_][A-Za-z0-9_]*$");
  if (!options.prefix.empty() && !std::regex_match(options.prefix, c_identifier))
    bad("prefix '" + options.prefix + "'", "must be a C identifier ([A-Za-z_][A-Za-z0-9_]*)");
  const std::string prefix =
      options.prefix.empty() ? identifier(g.controller_type) : options.prefix;
  std::string upper;
  for (char ch : prefix) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  const std::string guard = "TUNER_GAINS_" + upper + "_H";
  const bool single = options.float_constants;
  const std::string real = single ? "float" : "double";
  const std::string unused = " TUNER_GAINS_UNUSED";
  auto dbl = [single](double v, const std::string& what) {
    if (!std::isfinite(v)) bad(what, "must be finite");
    if (!single) return canonical_float(v);
    if (std::abs(v) > static_cast<double>(std::numeric_limits<float>::max()))
      bad(what, "is outside the float range");
    const float f = static_cast<float>(v);
    if (v != 0.0 && f == 0.0f) bad(what, "is below the float range (it would read as 0)");
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(f));  // reads back as f
    std::string s = buf;
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s + "f";
  };
  auto array = [&](const std::string& name, const std::vector<double>& v, const std::string& c) {
    std::string s = "static const " + real + " " + name + "[" + std::to_string(v.size()) + "]" +
                    unused + " = {";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + dbl(v[i], name);
    return s + "};" + (c.empty() ? "" : " /* " + comment_safe(c) + " */") + "\n";
  };
  std::string h = "/* Gains of a " + comment_safe(g.controller_type) + " controller.\n * " +
                  comment_safe(provenance_line(g)) +
                  ".\n * Do not edit: re-export with `tuner export`. No dependencies. */\n";
  h += "#ifndef " + guard + "\n#define " + guard + "\n\n";
  // A consumer compiled with -Wall -Werror uses some constants only (C warns of the others).
  h += "#ifndef TUNER_GAINS_UNUSED\n#if defined(__GNUC__) || defined(__clang__)\n"
       "#define TUNER_GAINS_UNUSED __attribute__((unused))\n#else\n"
       "#define TUNER_GAINS_UNUSED\n#endif\n#endif\n\n";
  h += "static const " + real + " " + prefix + "_control_period" + unused + " = " +
       dbl(g.control_period, "control_period") + "; /* s */\n";
  for (const auto& p : g.parameters)
    h += "static const " + real + " " + prefix + "_" + identifier(p.name) + unused + " = " +
         dbl(p.value, p.name) + "; /* " + comment_safe(p.unit + ": " + p.description) + " */\n";
  h += "\n/* Structure: the fractional operator at the control period (its alpha is a template,\n"
       " * each term runs at its own order), every structure setting, and the nominal plant the\n"
       " * gains were tuned on (plant_hash identifies it). Booleans are 0 / 1. */\n";
  h += "static const int " + prefix + "_schema_version" + unused + " = " +
       std::to_string(kGainFileSchemaVersion) + ";\n";
  for (const Leaf& leaf : structure_leaves(g)) {
    const std::string name = prefix + "_" + identifier(joined(leaf.path, "_"));
    const json& v = leaf.value;
    if (v.is_null() || (v.is_array() && v.empty())) {
      h += "/* " + name + ": " + v.dump() + " */\n";
    } else if (v.is_array()) {
      bool integers = true;
      for (const auto& e : v) integers = integers && e.is_number_integer();
      std::string s = "static const " + std::string(integers ? "int" : real) + " " + name + "[" +
                      std::to_string(v.size()) + "]" + unused + " = {";
      for (size_t i = 0; i < v.size(); ++i)
        s += (i ? ", " : "") + (integers ? v[i].dump() : dbl(v[i].get<double>(), name));
      h += s + "};" + (leaf.shape.empty() ? "" : " /* " + leaf.shape + ", row-major */") + "\n";
    } else if (v.is_number_float()) {
      h +=
          "static const " + real + " " + name + unused + " = " + dbl(v.get<double>(), name) + ";\n";
    } else if (v.is_number_integer()) {
      h += "static const int " + name + unused + " = " + v.dump() + ";\n";
    } else if (v.is_boolean()) {
      h += "static const int " + name + unused + " = " + (v.get<bool>() ? "1" : "0") + ";\n";
    } else if (v.is_string()) {
      h += "static const char " + name + "[]" + unused + " = " + json(v).dump() + ";\n";
    }
  }
  if (!g.rbf.empty()) {
    h += "\n/* RBF networks per channel; centres row-major (inputs x hidden). */\n";
    h += "static const int " + prefix + "_rbf_channels" + unused + " = " +
         std::to_string(g.rbf.size()) + ";\n";
    for (const auto& c : g.rbf) {
      const std::string n = prefix + "_rbf_" + identifier(c.channel);
      h +=
          "static const int " + n + "_inputs" + unused + " = " + std::to_string(c.inputs()) + ";\n";
      h +=
          "static const int " + n + "_hidden" + unused + " = " + std::to_string(c.hidden()) + ";\n";
      h += array(n + "_centres", flatten(c.centres), "");
      h += array(n + "_widths", c.widths, "");
      h += array(n + "_weights", c.weights, "");
    }
  }
  h += "\n#endif /* " + guard + " */\n";
  return h;
}

std::string gain_csv(const GainSet& g) {
  auto field = [](const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  };
  auto cell = [&](const json& v) {
    if (v.is_number_float()) return shortest(v.get<double>());
    if (v.is_string()) return field(v.get<std::string>());
    return v.dump();  // integers, booleans, null
  };
  std::string out = "name,value,unit\n";
  for (const auto& p : g.parameters)
    out += field(p.name) + "," + shortest(p.value) + "," + field(p.unit) + "\n";
  // Then everything else, one value per row: "block.key" names (a parameter name has no dot),
  // array elements as name[i] (row-major).
  auto row = [&](const std::string& name, const json& v, const std::string& unit) {
    out += field(name) + "," + cell(v) + "," + field(unit) + "\n";
  };
  auto rows = [&](const std::string& name, const json& v, const std::string& unit) {
    if (!v.is_array()) return row(name, v, unit);
    for (size_t i = 0; i < v.size(); ++i) row(name + "[" + std::to_string(i) + "]", v[i], unit);
  };
  row("schema_version", kGainFileSchemaVersion, "");
  row("controller_type", g.controller_type, "");
  row("control_period", g.control_period, "s");
  for (const Leaf& leaf : structure_leaves(g)) rows(joined(leaf.path, "."), leaf.value, "");
  for (const auto& c : g.rbf) {
    const std::string n = "rbf." + c.channel + ".";
    rows(n + "centres", flatten(c.centres), "");
    rows(n + "widths", c.widths, "");
    rows(n + "weights", c.weights, "");
  }
  return out;
}

GainFormat gain_format_from_string(const std::string& name) {
  if (name == "json") return GainFormat::kJson;
  if (name == "ros2" || name == "yaml") return GainFormat::kRos2;
  if (name == "header" || name == "c") return GainFormat::kHeader;
  if (name == "csv") return GainFormat::kCsv;
  throw std::invalid_argument("format '" + name + "': must be one of json, ros2, header, csv");
}

std::string gain_file_name(GainFormat f) {
  switch (f) {
    case GainFormat::kJson:
      return "gains.json";
    case GainFormat::kRos2:
      return "gains.yaml";
    case GainFormat::kHeader:
      return "gains.h";
    case GainFormat::kCsv:
      return "gains.csv";
  }
  return "gains";
}

std::string render_gains(const GainSet& g, GainFormat f, const std::string& node_name,
                         const HeaderOptions& header) {
  switch (f) {
    case GainFormat::kJson:
      return gain_json(g).dump(2) + "\n";
    case GainFormat::kRos2:
      return ros2_yaml(g, node_name);
    case GainFormat::kHeader:
      return c_header(g, header);
    case GainFormat::kCsv:
      return gain_csv(g);
  }
  return {};
}

}  // namespace results
