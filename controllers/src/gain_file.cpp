#include "controllers/gain_file.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <set>
#include <stdexcept>

#include "common/hash.hpp"
#include "plant/model_json.hpp"

namespace controllers {
using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& pointer, const std::string& rule) {
  throw std::invalid_argument(pointer + ": " + rule);
}

std::string got(const json& v) {
  return ", got " + v.dump();
}

const json& at(const json& j, const std::string& key, const std::string& pointer) {
  if (!j.is_object() || !j.contains(key)) bad(pointer + "/" + key, "missing");
  return j.at(key);
}

double finite_number(const json& v, const std::string& pointer) {
  if (!v.is_number()) bad(pointer, "must be a finite number" + got(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) bad(pointer, "must be a finite number, got " + std::to_string(d));
  return d;
}

double number_at(const json& j, const std::string& key, const std::string& pointer) {
  return finite_number(at(j, key, pointer), pointer + "/" + key);
}

std::string string_at(const json& j, const std::string& key, const std::string& pointer) {
  const json& v = at(j, key, pointer);
  if (!v.is_string()) bad(pointer + "/" + key, "must be a string" + got(v));
  return v.get<std::string>();
}

int integer_at(const json& j, const std::string& key, const std::string& pointer) {
  const json& v = at(j, key, pointer);
  if (!v.is_number_integer()) bad(pointer + "/" + key, "must be an integer" + got(v));
  return v.get<int>();
}

bool boolean_at(const json& j, const std::string& key, const std::string& pointer) {
  const json& v = at(j, key, pointer);
  if (!v.is_boolean()) bad(pointer + "/" + key, "must be true or false" + got(v));
  return v.get<bool>();
}

std::vector<double> finite_numbers(const json& a, const std::string& pointer) {
  if (!a.is_array()) bad(pointer, "must be an array of numbers" + got(a));
  std::vector<double> v;
  v.reserve(a.size());
  for (size_t i = 0; i < a.size(); ++i)
    v.push_back(finite_number(a[i], pointer + "/" + std::to_string(i)));
  return v;
}

/// Rejects keys of `j` outside `allowed`, listing them.
void only_keys(const json& j, std::initializer_list<const char*> allowed,
               const std::string& pointer) {
  for (const auto& [key, value] : j.items()) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || key == a;
    if (ok) continue;
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    bad(pointer + "/" + key, "unknown field; allowed: " + list);
  }
}

/// The value of an enumerated string field, by position in `names` (first name = index 0).
int choice_at(const json& j, const std::string& key, std::initializer_list<const char*> names,
              const std::string& pointer) {
  const std::string s = string_at(j, key, pointer);
  int i = 0;
  std::string list;
  for (const char* n : names) {
    if (s == n) return i;
    list += (list.empty() ? "" : ", ") + std::string(n);
    ++i;
  }
  bad(pointer + "/" + key, "\"" + s + "\" is not one of " + list);
}

std::vector<int> rule_table(const json& t, const std::string& pointer) {
  if (!t.is_array()) bad(pointer, "must be an array of integers" + got(t));
  std::vector<int> out;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!t[i].is_number_integer())
      bad(pointer + "/" + std::to_string(i), "must be an integer" + got(t[i]));
    out.push_back(t[i].get<int>());
  }
  return out;
}

const char* method_name(FractionalSettings::Method m) {
  switch (m) {
    case FractionalSettings::Oustaloup:
      return "oustaloup";
    case FractionalSettings::SumOfExponentials:
      return "sum_of_exponentials";
    case FractionalSettings::GrunwaldLetnikov:
      break;
  }
  return "grunwald_letnikov";
}

}  // namespace

GainRbfChannel parse_gain_rbf_channel(const json& j, const std::string& channel,
                                      const std::string& pointer) {
  GainRbfChannel c;
  c.channel = channel;
  const json& centres = at(j, "centres", pointer);
  if (!centres.is_array() || centres.empty())
    bad(pointer + "/centres", "must be a non-empty array of rows (inputs x hidden)" + got(centres));
  for (size_t i = 0; i < centres.size(); ++i)
    c.centres.push_back(finite_numbers(centres[i], pointer + "/centres/" + std::to_string(i)));
  c.widths = finite_numbers(at(j, "widths", pointer), pointer + "/widths");
  c.weights = finite_numbers(at(j, "weights", pointer), pointer + "/weights");
  if (c.widths.empty()) bad(pointer + "/widths", "must have at least one entry (hidden >= 1)");
  for (size_t k = 0; k < c.widths.size(); ++k)
    if (!(c.widths[k] > 0))
      bad(pointer + "/widths/" + std::to_string(k),
          "must be > 0, got " + std::to_string(c.widths[k]));
  for (size_t i = 0; i < c.centres.size(); ++i)
    if (c.centres[i].size() != c.widths.size())
      bad(pointer + "/centres/" + std::to_string(i), "expected " + std::to_string(c.widths.size()) +
                                                         " entries (hidden), got " +
                                                         std::to_string(c.centres[i].size()));
  if (c.weights.size() != c.widths.size())
    bad(pointer + "/weights", "expected " + std::to_string(c.widths.size()) +
                                  " entries (hidden), got " + std::to_string(c.weights.size()));
  return c;
}

GainFile parse_gain_file(const json& f) {
  if (!f.is_object()) bad("", "a gain file must be a JSON object" + got(f));
  const json& version = at(f, "schema_version", "");
  if (!version.is_number_integer() || version.get<int>() < 1 ||
      version.get<int>() > kGainFileSchemaVersion)
    bad("/schema_version",
        "expected 1 to " + std::to_string(kGainFileSchemaVersion) + ", got " + version.dump());
  GainFile g;
  g.controller_type = string_at(f, "controller_type", "");
  g.control_period = number_at(f, "control_period", "");
  if (!(g.control_period > 0)) bad("/control_period", "must be > 0" + got(f["control_period"]));
  const json& params = at(f, "parameters", "");
  if (!params.is_array()) bad("/parameters", "must be an array of {name, value}" + got(params));
  std::set<std::string> names;
  for (size_t i = 0; i < params.size(); ++i) {
    const std::string p = "/parameters/" + std::to_string(i);
    GainParameter e;
    e.name = string_at(params[i], "name", p);
    if (!names.insert(e.name).second) bad(p + "/name", "\"" + e.name + "\" is given twice");
    e.value = number_at(params[i], "value", p);
    e.unit = params[i].value("unit", std::string());
    e.description = params[i].value("description", std::string());
    e.tuned = params[i].value("tuned", false);
    g.parameters.push_back(e);
  }
  if (f.contains("rbf")) {
    const json& rbf = f["rbf"];
    if (!rbf.is_array()) bad("/rbf", "must be an array of channels" + got(rbf));
    for (size_t c = 0; c < rbf.size(); ++c) {
      const std::string p = "/rbf/" + std::to_string(c);
      g.rbf.push_back(parse_gain_rbf_channel(rbf[c], string_at(rbf[c], "channel", p), p));
    }
  }
  g.fractional = f.value("fractional", json());
  if (!g.fractional.is_null() && !g.fractional.is_object())
    bad("/fractional", "must be an object or null" + got(g.fractional));
  g.settings = f.value("settings", json::object());
  if (!g.settings.is_object()) bad("/settings", "must be an object" + got(g.settings));
  if (version.get<int>() == 1) g.settings = settings_of_version_1(g.settings);
  g.provenance = f.value("provenance", json::object());
  if (version.get<int>() >= 3) {
    g.plant = at(f, "plant", "");
    g.plant_hash = string_at(f, "plant_hash", "");
    gain_file_plant(g);  // a valid description
    // The hash of the plant as written (nlohmann's dump: sorted keys, shortest round-trip
    // numbers), so that it does not depend on this machine recomputing derived fields.
    const std::string computed = common::fnv1a64_hex(g.plant.dump());
    if (computed != g.plant_hash)
      bad("/plant_hash", "\"" + g.plant_hash + "\" does not match /plant (its hash is \"" +
                             computed + "\"): the file was edited in one place only");
  }
  return g;
}

plant::ModelDescription gain_file_plant(const GainFile& file) {
  if (file.plant.is_null())
    bad("/plant",
        "missing: the gain file (schema_version 1 or 2) does not say which plant it was "
        "tuned on; give the nominal model");
  if (!file.plant.is_object())
    bad("/plant", "must be a plant description object" + got(file.plant));
  std::vector<plant::ModelIssue> issues;
  plant::ModelDescription d = plant::description_from_json(file.plant, "/plant", &issues);
  if (!issues.empty()) bad(issues.front().path, issues.front().message);
  return d;
}

void check_gain_file_plant(const GainFile& file, const plant::Model& nominal, PlantCheck check) {
  if (file.plant.is_null() || check == PlantCheck::kAllowOther) return;
  const std::string given = plant::description_hash(nominal.description());
  if (given == file.plant_hash) return;
  // Not the same text: the same plant all the same when every difference is a number equal
  // to round-off (1e-12 relative; e.g. rpy angles that another Eigen derives from the same
  // rotation in the last bit, or a record of a version that stored no rotation).
  const json tuned = plant::description_to_json(gain_file_plant(file));
  const json other = plant::description_to_json(nominal.description());
  for (const json& op : json::diff(tuned, other)) {
    const std::string path = op.value("path", std::string());
    const json::json_pointer ptr(path);
    const json a = tuned.contains(ptr) ? tuned[ptr] : json();
    const json b = other.contains(ptr) ? other[ptr] : json();
    if (a.is_number() && b.is_number()) {
      const double x = a.get<double>(), y = b.get<double>();
      if (std::abs(x - y) <= 1e-12 * std::max({1.0, std::abs(x), std::abs(y)})) continue;
    }
    bad("/plant", "the gains were tuned on plant " + file.plant_hash +
                      ", the nominal model given is " + given + ": first difference at /plant" +
                      path + " (" + (a.is_null() ? std::string("absent") : a.dump()) +
                      " in the file, " + (b.is_null() ? std::string("absent") : b.dump()) +
                      " given); allow another plant explicitly to use them on it");
  }
}

std::vector<std::string> channel_names(const plant::Model& nominal) {
  std::vector<std::string> names;
  const bool mobile = !nominal.fixed_base();
  for (int c = 0; c < nominal.nv(); ++c) {
    if (mobile && c < 2)
      names.push_back(c == 0 ? "wheel_r" : "wheel_l");
    else
      names.push_back("joint_" + std::to_string(mobile ? c - 1 : c + 1));
  }
  return names;
}

json fractional_settings_json(const FractionalSettings& f) {
  return {{"method", method_name(f.method)},
          {"alpha", f.alpha},
          {"h", f.h},
          {"memory_length", f.memory_length},
          {"max_samples", f.max_samples},
          {"caputo", f.caputo},
          {"omega_low", f.omega_low},
          {"omega_high", f.omega_high},
          {"oustaloup_order", f.oustaloup_order},
          {"prewarp_frequency", f.prewarp_frequency},
          {"soe_tolerance", f.soe_tolerance}};
}

FractionalSettings parse_fractional_settings(const json& f, const std::string& pointer) {
  if (!f.is_object()) bad(pointer, "must be an object" + got(f));
  only_keys(f,
            {"method", "alpha", "h", "memory_length", "max_samples", "caputo", "omega_low",
             "omega_high", "oustaloup_order", "prewarp_frequency", "soe_tolerance"},
            pointer);
  FractionalSettings s;
  s.method = static_cast<FractionalSettings::Method>(
      choice_at(f, "method", {"grunwald_letnikov", "oustaloup", "sum_of_exponentials"}, pointer));
  s.alpha = number_at(f, "alpha", pointer);
  s.h = number_at(f, "h", pointer);
  s.memory_length = integer_at(f, "memory_length", pointer);
  s.max_samples = integer_at(f, "max_samples", pointer);
  s.caputo = boolean_at(f, "caputo", pointer);
  s.omega_low = number_at(f, "omega_low", pointer);
  s.omega_high = number_at(f, "omega_high", pointer);
  s.oustaloup_order = integer_at(f, "oustaloup_order", pointer);
  s.prewarp_frequency = number_at(f, "prewarp_frequency", pointer);
  // soe_tolerance is optional: a file without it does not use the SumOfExponentials method.
  if (f.contains("soe_tolerance")) s.soe_tolerance = number_at(f, "soe_tolerance", pointer);
  // alpha and caputo are templates that every fractional term replaces with its own order
  // and flag (FOSMC: alpha - 1 and 1 - alpha of its parameter alpha), so they are checked for
  // being numbers only (any value is valid there, the tuned alpha = 1.0 too).
  FractionalSettings check = s;
  check.alpha = -0.5;
  check.caputo = false;
  std::string why;
  if (!check.IsValid(&why)) bad(pointer, why);
  return s;
}

json settings_of_version_1(const json& settings) {
  json out = settings.is_object() ? settings : json::object();
  if (!out.contains("integral_action")) out["integral_action"] = false;
  if (out.contains("rbf") && (out["rbf"].is_boolean() || out["rbf"].is_object())) {
    json rbf = out["rbf"].is_boolean() ? json{{"enabled", out["rbf"].get<bool>()}} : out["rbf"];
    for (const auto& [key, value] : {std::pair<const char*, json>{"input", "sliding_variable"},
                                     {"leakage", 0.0},
                                     {"weight_norm_bound", 50.0},
                                     {"output_scale", 100.0}})
      if (!rbf.contains(key)) rbf[key] = value;
    out["rbf"] = rbf;
  }
  json& mpc = out["mpc"];
  if (!mpc.is_object()) mpc = json::object();
  if (!mpc.contains("max_base_acceleration")) mpc["max_base_acceleration"] = 3.0;
  if (!mpc.contains("max_base_angular_acceleration")) mpc["max_base_angular_acceleration"] = 20.0;
  return out;
}

json controller_settings_json(const ControllerSettings& s) {
  const RbfOptions& r = s.rbf;
  const FractionalSettings& f = s.fractional;
  const MpcSettings& m = s.mpc;
  const AukfSettings& k = s.aukf;
  static constexpr const char* kFeedforward[] = {"none", "gravity", "nominal"};
  json out = {
      {"rbf",
       {{"enabled", r.enabled},
        {"input", r.input == RbfInput::kErrorAndRate ? "error_and_rate" : "sliding_variable"},
        {"hidden", r.hidden},
        {"learning_rate", r.learning_rate},
        {"leakage", r.leakage},
        {"weight_norm_bound", r.weight_norm_bound},
        {"input_scale", r.input_scale},
        {"output_scale", r.output_scale},
        {"centre_span", r.centre_span},
        {"width", r.width},
        {"scales_switching_gain", r.scales_switching_gain}}},
      {"surface", s.surface == SlidingSurface::kSeed ? "seed" : "integral"},
      {"integral_action", s.integral_action},
      {"switching", to_string(s.switching) == "sign" ? "sgn" : to_string(s.switching)},
      {"fractional",
       {{"method", method_name(f.method)},
        {"memory_length", f.memory_length},
        {"omega_low", f.omega_low},
        {"omega_high", f.omega_high},
        {"order", f.oustaloup_order},
        {"soe_tolerance", f.soe_tolerance}}},
      {"friction_compensation", s.friction_compensation},
      {"wheel_acceleration", s.wheel_acceleration == WheelAccelerationReference::kFiniteDifference
                                 ? "finite_difference"
                                 : "feedforward"},
      {"feedforward", kFeedforward[static_cast<int>(s.pid_feedforward)]},
      {"pid_gains", s.pid_gains == PidGains::kInertia ? "inertia" : "torque"},
      {"mpc",
       {{"horizon", m.horizon},
        {"step", m.step},
        {"qp_max_iterations", m.qp_max_iterations},
        {"gauss_newton_iterations", m.gauss_newton_iterations},
        {"max_speed_correction", m.max_speed_correction},
        {"max_yaw_rate_correction", m.max_yaw_rate_correction},
        {"max_joint_acceleration", m.max_joint_acceleration},
        {"max_base_acceleration", m.max_base_acceleration},
        {"max_base_angular_acceleration", m.max_base_angular_acceleration}}},
      {"aukf",
       {{"adaptive", k.adaptive},
        {"forgetting", k.forgetting},
        {"position_noise", k.position_noise},
        {"heading_noise", k.heading_noise},
        {"wheel_rate_noise", k.wheel_rate_noise},
        {"joint_angle_noise", k.joint_angle_noise},
        {"joint_rate_noise", k.joint_rate_noise},
        {"noise_floor_ratio", k.noise_floor_ratio}}}};
  for (const auto& [key, table] :
       {std::pair<const char*, const std::vector<int>*>{"fuzzy_kp_rules", &s.fuzzy_kp_rules},
        {"fuzzy_ki_rules", &s.fuzzy_ki_rules},
        {"fuzzy_kd_rules", &s.fuzzy_kd_rules}})
    if (!table->empty()) out[key] = *table;
  if (!s.constant_torque.empty()) out["torque"] = s.constant_torque;
  return out;
}

ControllerSettings parse_controller_settings(const json& s, double control_period,
                                             const std::string& pointer) {
  ControllerSettings out;
  out.control_period = control_period;
  out.fractional.h = control_period;
  if (s.is_null()) return out;
  if (!s.is_object()) bad(pointer, "must be an object" + got(s));
  only_keys(s,
            {"rbf", "surface", "integral_action", "switching", "fractional",
             "friction_compensation", "wheel_acceleration", "feedforward", "pid_gains",
             "fuzzy_kp_rules", "fuzzy_ki_rules", "fuzzy_kd_rules", "torque", "mpc", "aukf"},
            pointer);
  if (s.contains("rbf")) {
    const json& rbf = s["rbf"];
    const std::string rp = pointer + "/rbf";
    RbfOptions& r = out.rbf;
    if (rbf.is_boolean()) {
      r.enabled = rbf.get<bool>();
    } else if (rbf.is_object()) {
      only_keys(rbf,
                {"enabled", "input", "hidden", "learning_rate", "leakage", "weight_norm_bound",
                 "input_scale", "output_scale", "centre_span", "width", "scales_switching_gain"},
                rp);
      r.enabled = rbf.contains("enabled") ? boolean_at(rbf, "enabled", rp) : true;
      if (rbf.contains("input"))
        r.input = choice_at(rbf, "input", {"sliding_variable", "error_and_rate"}, rp) == 1
                      ? RbfInput::kErrorAndRate
                      : RbfInput::kSlidingVariable;
      if (rbf.contains("hidden")) r.hidden = integer_at(rbf, "hidden", rp);
      for (const auto& [key, field] :
           {std::pair<const char*, double*>{"learning_rate", &r.learning_rate},
            {"leakage", &r.leakage},
            {"weight_norm_bound", &r.weight_norm_bound},
            {"input_scale", &r.input_scale},
            {"output_scale", &r.output_scale},
            {"centre_span", &r.centre_span},
            {"width", &r.width}})
        if (rbf.contains(key)) *field = number_at(rbf, key, rp);
      if (rbf.contains("scales_switching_gain"))
        r.scales_switching_gain = boolean_at(rbf, "scales_switching_gain", rp);
    } else {
      bad(rp, "must be true, false or an object of options" + got(rbf));
    }
  }
  if (s.contains("surface"))
    out.surface = choice_at(s, "surface", {"integral", "seed"}, pointer) == 1
                      ? SlidingSurface::kSeed
                      : SlidingSurface::kFractionalIntegral;
  if (s.contains("integral_action"))
    out.integral_action = boolean_at(s, "integral_action", pointer);
  if (s.contains("switching")) {
    static constexpr SwitchingFunction kByIndex[] = {
        SwitchingFunction::kSign, SwitchingFunction::kSign, SwitchingFunction::kSat,
        SwitchingFunction::kTanh};
    out.switching = kByIndex[choice_at(s, "switching", {"sgn", "sign", "sat", "tanh"}, pointer)];
  }
  if (s.contains("fractional")) {
    const json& f = s["fractional"];
    const std::string fp = pointer + "/fractional";
    if (!f.is_object()) bad(fp, "must be an object" + got(f));
    only_keys(f, {"method", "memory_length", "omega_low", "omega_high", "order", "soe_tolerance"},
              fp);
    FractionalSettings& fs = out.fractional;
    if (f.contains("method"))
      fs.method = static_cast<FractionalSettings::Method>(
          choice_at(f, "method", {"grunwald_letnikov", "oustaloup", "sum_of_exponentials"}, fp));
    if (f.contains("soe_tolerance")) fs.soe_tolerance = number_at(f, "soe_tolerance", fp);
    if (f.contains("memory_length")) fs.memory_length = integer_at(f, "memory_length", fp);
    if (f.contains("omega_low")) fs.omega_low = number_at(f, "omega_low", fp);
    if (f.contains("omega_high")) fs.omega_high = number_at(f, "omega_high", fp);
    if (f.contains("order")) fs.oustaloup_order = integer_at(f, "order", fp);
  }
  if (s.contains("friction_compensation"))
    out.friction_compensation = boolean_at(s, "friction_compensation", pointer);
  if (s.contains("wheel_acceleration"))
    out.wheel_acceleration =
        choice_at(s, "wheel_acceleration", {"feedforward", "finite_difference"}, pointer) == 1
            ? WheelAccelerationReference::kFiniteDifference
            : WheelAccelerationReference::kFeedforward;
  if (s.contains("feedforward")) {
    static constexpr Feedforward kByIndex[] = {Feedforward::kNone, Feedforward::kGravity,
                                               Feedforward::kNominal};
    out.pid_feedforward =
        kByIndex[choice_at(s, "feedforward", {"none", "gravity", "nominal"}, pointer)];
  }
  if (s.contains("pid_gains"))
    out.pid_gains = choice_at(s, "pid_gains", {"torque", "inertia"}, pointer) == 1
                        ? PidGains::kInertia
                        : PidGains::kTorque;
  for (const auto& [key, table] :
       {std::pair<const char*, std::vector<int>*>{"fuzzy_kp_rules", &out.fuzzy_kp_rules},
        {"fuzzy_ki_rules", &out.fuzzy_ki_rules},
        {"fuzzy_kd_rules", &out.fuzzy_kd_rules}})
    if (s.contains(key)) *table = rule_table(s[key], pointer + "/" + key);
  if (s.contains("torque")) out.constant_torque = finite_numbers(s["torque"], pointer + "/torque");
  // Predictive controllers (predictive.hpp): every field optional, defaults from the structs.
  auto section = [&](const char* key, std::initializer_list<const char*> allowed) -> const json* {
    if (!s.contains(key)) return nullptr;
    const json& o = s[key];
    if (!o.is_object()) bad(pointer + "/" + key, "must be an object" + got(o));
    only_keys(o, allowed, pointer + "/" + key);
    return &o;
  };
  auto num = [](const json& o, const char* k, const std::string& p, double* v) {
    if (o.contains(k)) *v = number_at(o, k, p);
  };
  auto integer = [](const json& o, const char* k, const std::string& p, int* v) {
    if (o.contains(k)) *v = integer_at(o, k, p);
  };
  if (const json* o = section(
          "mpc", {"horizon", "step", "qp_max_iterations", "gauss_newton_iterations",
                  "max_speed_correction", "max_yaw_rate_correction", "max_joint_acceleration",
                  "max_base_acceleration", "max_base_angular_acceleration"})) {
    const std::string p = pointer + "/mpc";
    MpcSettings& m = out.mpc;
    integer(*o, "horizon", p, &m.horizon);
    num(*o, "step", p, &m.step);
    integer(*o, "qp_max_iterations", p, &m.qp_max_iterations);
    integer(*o, "gauss_newton_iterations", p, &m.gauss_newton_iterations);
    num(*o, "max_speed_correction", p, &m.max_speed_correction);
    num(*o, "max_yaw_rate_correction", p, &m.max_yaw_rate_correction);
    num(*o, "max_joint_acceleration", p, &m.max_joint_acceleration);
    num(*o, "max_base_acceleration", p, &m.max_base_acceleration);
    num(*o, "max_base_angular_acceleration", p, &m.max_base_angular_acceleration);
  }
  if (const json* o = section(
          "aukf", {"adaptive", "forgetting", "position_noise", "heading_noise", "wheel_rate_noise",
                   "joint_angle_noise", "joint_rate_noise", "noise_floor_ratio"})) {
    const std::string p = pointer + "/aukf";
    AukfSettings& k = out.aukf;
    if (o->contains("adaptive")) k.adaptive = boolean_at(*o, "adaptive", p);
    num(*o, "forgetting", p, &k.forgetting);
    num(*o, "position_noise", p, &k.position_noise);
    num(*o, "heading_noise", p, &k.heading_noise);
    num(*o, "wheel_rate_noise", p, &k.wheel_rate_noise);
    num(*o, "joint_angle_noise", p, &k.joint_angle_noise);
    num(*o, "joint_rate_noise", p, &k.joint_rate_noise);
    num(*o, "noise_floor_ratio", p, &k.noise_floor_ratio);
  }
  return out;
}

}  // namespace controllers
