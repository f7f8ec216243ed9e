// Job validation: JSON Schema (valijson) with rewritten messages, the plant parser, and the
// semantic rules the schema cannot express. See jobs/validate.hpp.
#include "jobs/validate.hpp"
#include "common/read_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include "controllers/controller.hpp"
#include "jobs/job_spec.hpp"
#include "plant/model_json.hpp"
#include "plant/urdf.hpp"
#include "tuner/objective.hpp"

namespace jobs {

using json = nlohmann::json;

namespace {

// ---------------------------------------------------------------------------------------------
// Small helpers

std::string escape_token(const std::string& t) {
  std::string out;
  for (char c : t) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

std::string json_quoted(const std::string& s) {
  return json(s).dump();
}

/// Shortest text of a number: integers without ".0", others round-trip exact.
std::string number_text(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(static_cast<long long>(v));
  }
  return json(v).dump();
}

/// A short description of a value for "got ..." (never dumps containers).
std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array";
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return v.get<bool>() ? "true" : "false";
    case json::value_t::string: {
      std::string s = v.get<std::string>();
      if (s.size() > 80) s = s.substr(0, 77) + "...";
      return json(s).dump(128, ' ', false, json::error_handler_t::replace);
    }
    default:
      return v.dump();
  }
}

std::string type_phrase(const std::string& t) {
  if (t == "integer") return "an integer";
  if (t == "number") return "a number";
  if (t == "string") return "a string";
  if (t == "boolean") return "true or false";
  if (t == "object") return "an object";
  if (t == "array") return "an array";
  if (t == "null") return "null";
  return t;
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

const json* field(const json& obj, const char* key) {
  if (!obj.is_object()) return nullptr;
  auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

std::optional<double> number(const json* v) {
  if (v == nullptr || !v->is_number()) return std::nullopt;
  return v->get<double>();
}

std::optional<std::string> string_of(const json* v) {
  if (v == nullptr || !v->is_string()) return std::nullopt;
  return v->get<std::string>();
}

/// Collects issues once each and answers "is anything already reported under this pointer".
class Issues {
 public:
  void add(const std::string& pointer, const std::string& message) {
    if (!seen_.insert(pointer + '\n' + message).second) return;
    list_.push_back({pointer, message});
    // The pointer and each of its ancestors now hold an issue (for clean()).
    for (std::string p = pointer;; p.erase(p.rfind('/'))) {
      if (!flagged_.insert(p).second || p.empty() || p.rfind('/') == std::string::npos) break;
    }
    flagged_.insert("");
  }
  /// No issue at `prefix` or below it. O(log n).
  bool clean(const std::string& prefix) const { return flagged_.count(prefix) == 0; }
  /// The issues, at most kMaxIssues of them (then one more line says how many were left out).
  std::vector<JobIssue> take() {
    if (list_.size() > kMaxIssues) {
      const size_t more = list_.size() - kMaxIssues;
      list_.resize(kMaxIssues);
      list_.push_back({"", "... and " + std::to_string(more) + " more issues (fix these first)"});
    }
    return std::move(list_);
  }

 private:
  static constexpr size_t kMaxIssues = 200;
  std::vector<JobIssue> list_;
  std::set<std::string> seen_;
  std::set<std::string> flagged_;
};

// ---------------------------------------------------------------------------------------------
// Schema: compiled once; lookup of the schema node that governs an instance location.

// The schema without its "uniqueItems" keywords: valijson compares every pair of items
// (quadratic); unique_items_issues() checks the same arrays in linear time.
json schema_for_validation(json node) {
  if (node.is_object()) {
    node.erase("uniqueItems");
    for (auto& [key, value] : node.items()) value = schema_for_validation(value);
  } else if (node.is_array()) {
    for (auto& value : node) value = schema_for_validation(value);
  }
  return node;
}

const valijson::Schema& compiled_schema() {
  static const json without_unique_items = schema_for_validation(schema_json());
  static const std::unique_ptr<valijson::Schema> schema = [] {
    auto s = std::make_unique<valijson::Schema>();
    valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
    valijson::adapters::NlohmannJsonAdapter adapter(without_unique_items);
    parser.populateSchema(adapter, *s);
    return s;
  }();
  return *schema;
}

const json* resolve_ref(const json* node) {
  for (int guard = 0; guard < 16 && node && node->is_object(); ++guard) {
    const json* ref = field(*node, "$ref");
    if (!ref || !ref->is_string()) break;
    const std::string r = ref->get<std::string>();
    if (r.rfind("#", 0) != 0) break;
    const json::json_pointer p(r.substr(1));
    if (!schema_json().contains(p)) return nullptr;
    node = &schema_json().at(p);
  }
  return node;
}

const json* schema_child(const json* node, const std::string& token) {
  node = resolve_ref(node);
  if (!node || !node->is_object()) return nullptr;
  if (const json* props = field(*node, "properties"); props && props->contains(token)) {
    return resolve_ref(&props->at(token));
  }
  if (const json* ap = field(*node, "additionalProperties"); ap && ap->is_object()) {
    return resolve_ref(ap);
  }
  if (const json* items = field(*node, "items"); items && items->is_object()) {
    return resolve_ref(items);
  }
  return nullptr;
}

const json* schema_at(const std::vector<std::string>& tokens) {
  const json* node = resolve_ref(&schema_json());
  for (const auto& t : tokens) {
    node = schema_child(node, t);
    if (!node) return nullptr;
  }
  return node;
}

const json* instance_at(const json& root, const std::vector<std::string>& tokens) {
  const json* v = &root;
  for (const auto& t : tokens) {
    if (v->is_object()) {
      auto it = v->find(t);
      if (it == v->end()) return nullptr;
      v = &*it;
    } else if (v->is_array()) {
      if (t.empty() || t.size() > 9 || !std::all_of(t.begin(), t.end(), ::isdigit)) return nullptr;
      const size_t i = std::stoul(t);
      if (i >= v->size()) return nullptr;
      v = &(*v)[i];
    } else {
      return nullptr;
    }
  }
  return v;
}

std::string pointer_of(const std::vector<std::string>& tokens) {
  std::string p;
  for (const auto& t : tokens) p += "/" + escape_token(t);
  return p;
}

std::vector<std::string> known_properties(const json* node) {
  std::vector<std::string> out;
  node = resolve_ref(node);
  if (node && node->is_object()) {
    if (const json* props = field(*node, "properties"); props && props->is_object()) {
      for (auto it = props->begin(); it != props->end(); ++it) out.push_back(it.key());
    }
  }
  return out;
}

std::string unknown_field_message(const std::string& key, const std::vector<std::string>& known) {
  std::string msg = "unknown field " + json_quoted(key);
  const std::string best = closest_name(key, known);
  if (!best.empty()) msg += "; did you mean " + json_quoted(best) + "?";
  if (!known.empty()) msg += " (allowed: " + join(known, ", ") + ")";
  return msg;
}

std::string enum_message(const json& allowed, const json* value) {
  std::vector<std::string> names, strings;
  for (const auto& a : allowed) {
    names.push_back(a.dump());
    if (a.is_string()) strings.push_back(a.get<std::string>());
  }
  std::string msg = "must be one of " + join(names, ", ");
  if (value) msg += ", got " + describe(*value);
  if (value && value->is_string()) {
    const std::string best = closest_name(value->get<std::string>(), strings);
    if (!best.empty()) msg += "; did you mean " + json_quoted(best) + "?";
  }
  return msg;
}

/// Rewrites one leaf error of valijson into issues (an unknown-field error lists every unknown
/// field of the object).
void rewrite_error(const json& job, const valijson::ValidationResults::Error& e, Issues* out) {
  std::vector<std::string> tokens;
  for (size_t i = 0; i < e.context.size(); ++i) {
    const std::string& c = e.context[i];
    if (i == 0 && c == "<root>") continue;
    tokens.push_back(
        c.size() >= 2 && c.front() == '[' && c.back() == ']' ? c.substr(1, c.size() - 2) : c);
  }
  const std::string ptr = pointer_of(tokens);
  const std::string& d = e.description;
  const json* node = schema_at(tokens);
  const json* value = instance_at(job, tokens);
  auto has = [&](const char* prefix) { return d.rfind(prefix, 0) == 0; };
  auto schema_number = [&](const char* key) -> std::string {
    const json* n = node ? field(*node, key) : nullptr;
    return n ? (n->is_number() ? number_text(n->get<double>()) : n->dump()) : "?";
  };
  const std::string got = value ? ", got " + describe(*value) : "";

  if (has("Object contains a property that could not be validated")) {
    const std::vector<std::string> known = known_properties(node);
    if (value && value->is_object()) {
      for (auto it = value->begin(); it != value->end(); ++it) {
        if (std::find(known.begin(), known.end(), it.key()) == known.end()) {
          out->add(ptr + "/" + escape_token(it.key()), unknown_field_message(it.key(), known));
        }
      }
    }
    return;
  }
  if (has("Missing required property '")) {
    const size_t a = d.find('\''), b = d.rfind('\'');
    const std::string name = b > a ? d.substr(a + 1, b - a - 1) : d;
    std::string msg = "is required";
    if (node && node->contains("if") && node->contains("then")) {
      const json& cond = (*node)["if"];
      if (cond.is_object() && cond.contains("properties") && cond["properties"].is_object()) {
        for (auto it = cond["properties"].begin(); it != cond["properties"].end(); ++it) {
          if (it->is_object() && it->contains("const")) {
            const json* actual = value ? field(*value, it.key().c_str()) : nullptr;
            if (actual && *actual == (*it)["const"]) {
              msg += " when " + json_quoted(it.key()) + " is " + (*it)["const"].dump();
            }
          }
        }
      }
    }
    out->add(ptr + "/" + escape_token(name), msg);
    return;
  }
  if (has("Value type not permitted by 'type' constraint")) {
    std::vector<std::string> phrases;
    if (node && node->contains("type")) {
      const json& t = (*node)["type"];
      if (t.is_string()) phrases.push_back(type_phrase(t.get<std::string>()));
      if (t.is_array()) {
        for (const auto& x : t) {
          if (x.is_string()) phrases.push_back(type_phrase(x.get<std::string>()));
        }
      }
    }
    out->add(ptr, "must be " +
                      (phrases.empty() ? std::string("of another type") : join(phrases, " or ")) +
                      got);
    return;
  }
  if (has("Expected number greater than or equal to")) {
    out->add(ptr, "must be >= " + schema_number("minimum") + got);
    return;
  }
  if (has("Expected number greater than")) {
    out->add(ptr, "must be > " + schema_number("exclusiveMinimum") + got);
    return;
  }
  if (has("Expected number less than or equal to")) {
    out->add(ptr, "must be <= " + schema_number("maximum") + got);
    return;
  }
  if (has("Expected number less than")) {
    out->add(ptr, "must be < " + schema_number("exclusiveMaximum") + got);
    return;
  }
  if (has("Failed to match against any enum values")) {
    if (node && node->contains("enum")) {
      out->add(ptr, enum_message((*node)["enum"], value));
    } else {
      out->add(ptr, "is not an allowed value" + got);
    }
    return;
  }
  if (has("Failed to match expected value set by 'const'")) {
    const json* c = node ? field(*node, "const") : nullptr;
    if (!c && node && node->contains("then")) c = field((*node)["then"], "const");
    out->add(ptr, c ? "must be " + c->dump() + got : "is not the expected value" + got);
    return;
  }
  if (has("Failed to match regex specified by 'pattern'")) {
    const json* rule = node ? field(*node, "x-rule") : nullptr;
    out->add(ptr,
             (rule && rule->is_string() ? rule->get<std::string>()
                                        : "must match the pattern " + schema_number("pattern")) +
                 got);
    return;
  }
  if (has("Array should contain no fewer than")) {
    const std::string n = schema_number("minItems");
    out->add(ptr, "must have " +
                      (n == "1" ? std::string("at least one item") : "at least " + n + " items") +
                      (value && value->is_array() ? ", got " + std::to_string(value->size()) : ""));
    return;
  }
  if (has("Array should contain no more than")) {
    out->add(ptr, "must have at most " + schema_number("maxItems") + " items" +
                      (value && value->is_array() ? ", got " + std::to_string(value->size()) : ""));
    return;
  }
  if (has("String should be no fewer than")) {
    out->add(ptr, "must not be empty");
    return;
  }
  if (has("String should be no more than")) {
    out->add(ptr, "must be at most " + schema_number("maxLength") + " characters");
    return;
  }
  if (has("Elements at indexes #")) {
    // "Elements at indexes #i and #j violate uniqueness constraint."
    long i = -1, j = -1;
    if (std::sscanf(d.c_str(), "Elements at indexes #%ld and #%ld", &i, &j) == 2 && value &&
        value->is_array() && j >= 0 && static_cast<size_t>(j) < value->size()) {
      if (!out->clean(ptr + "/" + std::to_string(j))) return;
      out->add(ptr + "/" + std::to_string(j), "duplicate of item " + std::to_string(i) + " (" +
                                                  describe((*value)[j]) +
                                                  "); items must be unique");
    } else {
      out->add(ptr, "items must be unique");
    }
    return;
  }
  out->add(ptr, d);
}

bool is_wrapper_error(const std::string& d) {
  return d.rfind("Failed to validate against", 0) == 0 ||
         d.rfind("Failed to validate item #", 0) == 0 || d.rfind("Cannot validate item #", 0) == 0;
}

// The arrays whose schema says "uniqueItems" (seeds, outputs.gain_formats, controller.tune):
// the first repeat of an item is an issue at its index, in linear time.
void unique_items_issues(const json& job, Issues* out) {
  for (const char* path : {"/seeds", "/outputs/gain_formats", "/controller/tune"}) {
    const json::json_pointer ptr(path);
    if (!job.contains(ptr) || !job[ptr].is_array()) continue;
    const json& a = job[ptr];
    std::unordered_map<std::string, size_t> first;
    for (size_t j = 0; j < a.size(); ++j) {
      const auto [it, fresh] = first.emplace(a[j].dump(), j);
      if (fresh) continue;
      const std::string at = std::string(path) + "/" + std::to_string(j);
      if (out->clean(at))
        out->add(at, "duplicate of item " + std::to_string(it->second) + " (" + describe(a[j]) +
                         "); items must be unique");
      break;
    }
  }
}

void schema_issues(const json& job, Issues* out) {
  unique_items_issues(job, out);
  valijson::Validator validator(valijson::Validator::kStrongTypes);
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter target(job);
  if (validator.validate(compiled_schema(), target, &results)) return;
  valijson::ValidationResults::Error e;
  while (results.popError(e)) {
    if (!is_wrapper_error(e.description)) rewrite_error(job, e, out);
  }
}

// ---------------------------------------------------------------------------------------------
// Semantic checks. Every check looks only at values of the right type (wrong types were
// reported by the schema) so that nothing is reported twice.

/// Which optimizer types a field applies to.
const std::map<std::string, std::vector<std::string>>& optimizer_field_types() {
  static const std::map<std::string, std::vector<std::string>> m = {
      {"population", {"pso", "ssa", "cmaes", "xnes", "sade", "pagmo_pso"}},
      {"iterations", {"pso", "ssa", "cmaes", "xnes", "sade", "pagmo_pso"}},
      {"c1", {"pso"}},
      {"c2", {"pso"}},
      {"w_max", {"pso"}},
      {"w_min", {"pso"}},
      {"inertia_form", {"pso"}},
      {"velocity_clamp", {"pso"}},
      {"boundary", {"pso"}},
      {"prune", {"pso", "random"}},
      {"algorithm", {"nlopt"}},
      {"xtol_rel", {"nlopt"}},
      {"ftol_rel", {"nlopt"}},
      {"producer_fraction", {"ssa"}},
      {"scout_fraction", {"ssa"}},
      {"safety_threshold", {"ssa"}},
      {"batch", {"random"}},
      {"sigma0", {"cmaes", "xnes"}},
      {"omega", {"pagmo_pso"}},
      {"eta1", {"pagmo_pso"}},
      {"eta2", {"pagmo_pso"}},
      {"max_vel", {"pagmo_pso"}},
      {"variant", {"pagmo_pso"}},
      {"neighb_type", {"pagmo_pso"}},
      {"neighb_param", {"pagmo_pso"}},
  };
  return m;
}

/// Maps a ControllerSettings::IsValid() field path ("rbf.hidden", "fractional.omega_high",
/// "constant_torque/1") to a JSON pointer.
std::string settings_pointer(const std::string& settings_ptr, const std::string& why) {
  const size_t eq = why.find(" = ");
  std::string f = eq == std::string::npos ? "" : why.substr(0, eq);
  if (f == "control_period") return "/simulation/control_period";
  if (f.rfind("constant_torque", 0) == 0) f = "torque" + f.substr(15);
  if (f == "fractional.oustaloup_order") f = "fractional.order";
  std::replace(f.begin(), f.end(), '.', '/');
  return f.empty() ? settings_ptr : settings_ptr + "/" + f;
}

struct ControllerCheck {
  bool ok = false;  ///< the parameter description is known
  std::vector<controllers::ParamInfo> infos;
};

/// Checks a controller object (type, settings, parameters and, when `tuning`, tune) against
/// the controller's parameter description on `model` (null when the plant has problems).
ControllerCheck check_controller(const json* ctrl, const std::string& ptr,
                                 const std::string& default_type, const plant::Model* model,
                                 double control_period, bool tuning, Issues* out) {
  ControllerCheck result;
  const json empty = json::object();
  const json& c = ctrl && ctrl->is_object() ? *ctrl : empty;
  const std::string type = string_of(field(c, "type")).value_or(default_type);
  const auto& types = controllers::controller_types();
  if (std::find(types.begin(), types.end(), type) == types.end()) return result;
  if (!model || !out->clean(ptr + "/settings") || !out->clean(ptr + "/type")) return result;
  const json* settings = field(c, "settings");
  try {
    const controllers::ControllerSettings s =
        controller_settings(settings ? *settings : empty, control_period);
    std::string why;
    if (!s.IsValid(&why)) {
      out->add(settings_pointer(ptr + "/settings", why), why);
      return result;
    }
    result.infos = parameter_infos(type, *model, s);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    std::string p = ptr + "/settings";
    if (msg.find("constant_torque") != std::string::npos) p += "/torque";
    out->add(p, msg);
    return result;
  }
  result.ok = true;

  std::vector<std::string> names;
  for (const auto& i : result.infos) names.push_back(i.name);
  const std::string names_list = join(names, ", ");
  auto info_of = [&](const std::string& n) -> const controllers::ParamInfo* {
    for (const auto& i : result.infos) {
      if (i.name == n) return &i;
    }
    return nullptr;
  };

  std::set<std::string> fixed;  // fixed by a plain number
  if (const json* params = field(c, "parameters"); params && params->is_object()) {
    for (auto it = params->begin(); it != params->end(); ++it) {
      const std::string pp = ptr + "/parameters/" + escape_token(it.key());
      const controllers::ParamInfo* info = info_of(it.key());
      if (!info) {
        std::string msg =
            "unknown parameter " + json_quoted(it.key()) + " of controller " + json_quoted(type);
        const std::string best = closest_name(it.key(), names);
        if (!best.empty()) msg += "; did you mean " + json_quoted(best) + "?";
        msg += " (parameters: " + names_list + ")";
        out->add(pp, msg);
        continue;
      }
      if (!out->clean(pp)) continue;
      const json& v = *it;
      if (v.is_number()) fixed.insert(it.key());
      const double lo = number(field(v, "lower")).value_or(info->lower);
      const double hi = number(field(v, "upper")).value_or(info->upper);
      const bool log_scale = field(v, "log_scale") && v["log_scale"].is_boolean()
                                 ? v["log_scale"].get<bool>()
                                 : info->log_scale;
      const double val =
          v.is_number() ? v.get<double>() : number(field(v, "value")).value_or(info->default_value);
      const std::string admissible =
          " (" + type + " accepts " + info->name + " in " + info->admissible_range() + ")";
      // The rule a value outside the admissible range breaks, named by the limit it crosses.
      auto rule = [&](double x) {
        if (info->log_scale)
          return std::string(info->zero_allowed ? "must be finite and >= 0"
                                                : "must be finite and > 0");
        return x < info->lower ? "must be >= " + number_text(info->lower)
                               : "must be <= " + number_text(info->upper);
      };
      bool bounds_ok = true;
      for (const auto& [key, bound] :
           {std::pair<const char*, double>{"lower", lo}, {"upper", hi}}) {
        if (!field(v, key) || info->admissible(bound)) continue;
        out->add(pp + "/" + key, rule(bound) + admissible + ", got " + number_text(bound));
        bounds_ok = false;
      }
      if (bounds_ok && !(lo < hi)) {
        if (field(v, "upper")) {
          out->add(pp + "/upper",
                   "must be > lower (" + number_text(lo) + "), got " + number_text(hi));
        } else {
          out->add(pp + "/lower",
                   "must be < upper (" + number_text(hi) + "), got " + number_text(lo));
        }
        bounds_ok = false;
      }
      if (bounds_ok && log_scale && !(lo > 0)) {
        out->add(pp + (field(v, "lower") ? "/lower" : "/log_scale"),
                 "log_scale needs lower > 0, got lower " + number_text(lo) +
                     (info->zero_allowed
                          ? " (to switch " + info->name + " off, fix it at 0 with a plain number)"
                          : ""));
      }
      if (v.is_number()) {  // a fixed value: any the controller accepts
        if (!info->admissible(val))
          out->add(pp, rule(val) + admissible + ", got " + number_text(val));
      } else if (bounds_ok && (val < lo || val > hi)) {
        if (field(v, "value")) {
          out->add(pp + "/value",
                   "must be in [" + number_text(lo) + ", " + number_text(hi) + "], got " +
                       number_text(val) +
                       (info->zero_allowed && val == 0.0
                            ? " (to switch " + info->name + " off, fix it at 0 with a plain number)"
                            : ""));
        } else {
          out->add(pp, "the default value " + number_text(val) + " lies outside [" +
                           number_text(lo) + ", " + number_text(hi) +
                           "]; give \"value\" inside the bounds");
        }
      }
    }
  }

  if (!tuning) return result;
  const json* tune = field(c, "tune");
  if (tune && tune->is_array()) {
    for (size_t i = 0; i < tune->size(); ++i) {
      const json& t = (*tune)[i];
      if (!t.is_string()) continue;
      const std::string n = t.get<std::string>();
      const std::string tp = ptr + "/tune/" + std::to_string(i);
      if (!info_of(n)) {
        std::string msg =
            "unknown parameter " + json_quoted(n) + " of controller " + json_quoted(type);
        const std::string best = closest_name(n, names);
        if (!best.empty()) msg += "; did you mean " + json_quoted(best) + "?";
        msg += " (parameters: " + names_list + ")";
        out->add(tp, msg);
      } else if (fixed.count(n)) {
        out->add(tp, json_quoted(n) + " is fixed by a number at " + ptr + "/parameters/" +
                         escape_token(n) +
                         "; give an object {\"value\": ...} to tune it from that start value");
      }
    }
  } else if (!tune && !result.infos.empty() && fixed.size() == result.infos.size()) {
    out->add(ptr + "/parameters",
             "every parameter is fixed by a number: nothing is left to tune (add \"tune\" or "
             "give bounds objects)");
  }
  return result;
}

bool bool_setting(const json* settings, const char* key) {
  const json* v = settings ? field(*settings, key) : nullptr;
  if (!v) return false;
  if (v->is_boolean()) return v->get<bool>();
  if (v->is_object()) {
    const json* en = field(*v, "enabled");
    return !en || (en->is_boolean() && en->get<bool>());
  }
  return false;
}

// A scenario whose rollouts differ from one noise draw to the next: some sensor noise above
// 0, or a random wind.
bool is_random(const json& scenario) {
  if (const json* n = field(scenario, "sensor_noise"); n && n->is_object())
    for (const auto& [key, value] : n->items())
      if (value.is_number() && value.get<double>() > 0.0) return true;
  const json* w = field(scenario, "wind");
  const json* profile = w ? field(*w, "profile") : nullptr;
  return profile && profile->is_string() && profile->get<std::string>() == "random";
}

void check_scenarios(const json& job, Issues* out) {
  std::map<std::string, std::string> names;  // name -> pointer of first use
  for (const char* list : {"scenarios", "validation_scenarios"}) {
    const json* arr = field(job, list);
    if (!arr || !arr->is_array()) continue;
    for (size_t i = 0; i < arr->size(); ++i) {
      const json& s = (*arr)[i];
      const std::string sp = std::string("/") + list + "/" + std::to_string(i);
      if (const auto name = string_of(field(s, "name"))) {
        auto [it, inserted] = names.emplace(*name, sp + "/name");
        if (!inserted) {
          out->add(sp + "/name", "duplicate scenario name " + json_quoted(*name) + " (also " +
                                     it->second +
                                     "); names must be unique across scenarios and "
                                     "validation_scenarios");
        }
      }
      if (const json* draws = field(s, "draws");
          draws && draws->is_number_integer() && draws->get<long long>() > 1 && !is_random(s))
        out->add(sp + "/draws",
                 "more than one draw repeats the same rollout: the scenario has no sensor noise "
                 "and no random wind (give it sensor_noise or a \"random\" wind profile, or "
                 "leave draws at 1)");
      const json* surface = field(s, "surface");
      if (!surface || !surface->is_object()) continue;
      const std::string fp = sp + "/surface";
      if (const json* dir = field(*surface, "direction");
          dir && dir->is_array() && dir->size() == 2 && (*dir)[0].is_number() &&
          (*dir)[1].is_number()) {
        const double x = (*dir)[0].get<double>(), y = (*dir)[1].get<double>();
        if (!(std::hypot(x, y) > 1e-12)) out->add(fp + "/direction", "must be nonzero, got [0, 0]");
      }
      const json* segs = field(*surface, "segments");
      if (!segs || !segs->is_array()) continue;
      std::optional<double> previous_end;
      size_t previous = 0;
      for (size_t k = 0; k < segs->size(); ++k) {
        const json& g = (*segs)[k];
        const std::string gp = fp + "/segments/" + std::to_string(k);
        const auto start = number(field(g, "start"));
        const auto end = number(field(g, "end"));
        if (start && end && !(*end > *start)) {
          out->add(gp + "/end",
                   "must be > start (" + number_text(*start) + " m), got " + number_text(*end));
        }
        if (start && previous_end && *start < *previous_end) {
          out->add(gp + "/start", "segments must be ordered and non-overlapping: starts at " +
                                      number_text(*start) + " m, before segment " +
                                      std::to_string(previous) + " ends (" +
                                      number_text(*previous_end) + " m)");
        }
        if (end) {
          previous_end = end;
          previous = k;
        }
      }
    }
  }
}

void check_optimizers(const json& job, Issues* out) {
  const json* arr = field(job, "optimizers");
  if (!arr || !arr->is_array()) return;
  std::map<std::string, std::string> names;
  for (size_t i = 0; i < arr->size(); ++i) {
    const json& o = (*arr)[i];
    const std::string op = "/optimizers/" + std::to_string(i);
    const auto type = string_of(field(o, "type"));
    if (!type || !o.is_object()) continue;
    const auto& applies = optimizer_field_types();
    const std::vector<std::string> types = {"pso",   "nlopt", "ssa",  "random",
                                            "cmaes", "xnes",  "sade", "pagmo_pso"};
    if (std::find(types.begin(), types.end(), *type) == types.end()) continue;
    for (auto it = o.begin(); it != o.end(); ++it) {
      auto a = applies.find(it.key());
      if (a == applies.end()) continue;
      if (std::find(a->second.begin(), a->second.end(), *type) == a->second.end()) {
        // "pso only", "pso and random only", "pso, ssa, ... and pagmo_pso only".
        const std::vector<std::string>& t = a->second;
        const std::string list =
            t.size() < 2
                ? join(t, "")
                : join(std::vector<std::string>(t.begin(), t.end() - 1), ", ") + " and " + t.back();
        out->add(op + "/" + escape_token(it.key()), "applies to optimizer type" +
                                                        std::string(t.size() > 1 ? "s " : " ") +
                                                        list + " only, not " + json_quoted(*type));
      }
    }
    if (*type == "pso") {
      const auto w_max = number(field(o, "w_max")).value_or(0.9);
      const auto w_min = number(field(o, "w_min")).value_or(0.4);
      if (out->clean(op + "/w_min") && out->clean(op + "/w_max") && w_min > w_max) {
        out->add(field(o, "w_min") ? op + "/w_min" : op + "/w_max",
                 field(o, "w_min")
                     ? "must be <= w_max (" + number_text(w_max) + "), got " + number_text(w_min)
                     : "must be >= w_min (" + number_text(w_min) + "), got " + number_text(w_max));
      }
    }
    std::string name = *type;
    if (const auto a = string_of(field(o, "algorithm")); a && *type == "nlopt") name = *a;
    if (const auto n = string_of(field(o, "name"))) name = *n;
    auto [it, inserted] = names.emplace(name, op);
    if (!inserted) {
      out->add(field(o, "name") ? op + "/name" : op,
               "duplicate optimizer name " + json_quoted(name) + " (also " + it->second +
                   "); give each optimizer a distinct \"name\"");
    }
  }
}

void check_simulation(const json& job, Issues* out) {
  const json* sim = field(job, "simulation");
  if (!sim || !sim->is_object()) return;
  if (!out->clean("/simulation/dt") || !out->clean("/simulation/control_period")) return;
  const double dt = number(field(*sim, "dt")).value_or(1e-3);
  const double cp = number(field(*sim, "control_period")).value_or(1e-3);
  const std::string cp_ptr =
      field(*sim, "control_period") ? "/simulation/control_period" : "/simulation/dt";
  if (cp < dt) {
    out->add(cp_ptr, "control_period (" + number_text(cp) + " s) must be >= dt (" +
                         number_text(dt) + " s)");
  } else {
    const double k = std::round(cp / dt);
    if (std::abs(cp - k * dt) > 1e-9) {
      out->add(cp_ptr, "control_period (" + number_text(cp) +
                           " s) must be an integer multiple of dt (" + number_text(dt) +
                           " s) within 1e-9 s");
    }
  }
  if (out->clean("/simulation/duration")) {
    const json* given = field(*sim, "duration");
    const double duration = number(given).value_or(2.0);
    if (duration < cp) {
      if (given) {
        out->add("/simulation/duration", "must be >= control_period (" + number_text(cp) +
                                             " s), got " + number_text(duration));
      } else {
        out->add(cp_ptr,
                 "control_period (" + number_text(cp) + " s) must be <= duration (default 2 s)");
      }
    }
  }
  if (const auto f = number(field(*sim, "velocity_filter_hz"));
      f && out->clean("/simulation/velocity_filter_hz") && *f >= 0.5 / cp) {
    out->add("/simulation/velocity_filter_hz",
             "must be below the Nyquist rate 1 / (2 control_period) = " + number_text(0.5 / cp) +
                 " Hz, got " + number_text(*f));
  }
  if (const auto f = number(field(*sim, "pose_filter_hz"));
      f && out->clean("/simulation/pose_filter_hz") && *f >= 0.5 / cp) {
    out->add("/simulation/pose_filter_hz",
             "must be below the Nyquist rate 1 / (2 control_period) = " + number_text(0.5 / cp) +
                 " Hz, got " + number_text(*f));
  }
}

void check_objective(const json& job, Issues* out) {
  const json* obj = field(job, "objective");
  if (!obj) return;
  const json* terms_field = field(*obj, "terms");
  const json no_terms = json::array();
  const json* terms = terms_field && terms_field->is_array() ? terms_field : &no_terms;
  const std::vector<std::string> metric_names = tuner::metric_names();
  double total = 0.0;
  bool weights_ok = true;
  for (size_t i = 0; i < terms->size(); ++i) {
    const json& t = (*terms)[i];
    const std::string tp = "/objective/terms/" + std::to_string(i);
    if (const auto m = string_of(field(t, "metric"));
        m && std::find(metric_names.begin(), metric_names.end(), *m) == metric_names.end()) {
      std::string msg = "unknown metric " + json_quoted(*m);
      const std::string best = closest_name(*m, metric_names);
      if (!best.empty()) msg += "; did you mean " + json_quoted(best) + "?";
      msg += " (metrics: " + join(metric_names, ", ") + ")";
      out->add(tp + "/metric", msg);
    }
    if (!t.is_object()) {
      weights_ok = false;
      continue;
    }
    const json* w = field(t, "weight");
    if (w && !w->is_number()) weights_ok = false;
    total += number(w).value_or(1.0);
  }
  for (const char* name : {"chattering", "saturation", "reversal"}) {
    const json* pen = field(*obj, "penalties");
    const json* p = pen ? field(*pen, name) : nullptr;
    const std::string pp = std::string("/objective/penalties/") + name;
    if (!p || !out->clean(pp)) continue;
    const jobs::ObjectiveSpec defaults;  // saturation and reversal on, chattering off
    const jobs::Penalty& d = std::string(name) == "chattering"   ? defaults.chattering
                             : std::string(name) == "saturation" ? defaults.saturation
                                                                 : defaults.reversal;
    const double weight = number(field(*p, "weight")).value_or(d.weight);
    const double threshold = number(field(*p, "threshold")).value_or(d.threshold);
    if (weight > 0 && !(threshold > 0)) {
      out->add(pp + "/threshold",
               "must be > 0 when weight > 0 (the penalty is weight * max(0, "
               "value / threshold - 1)), got " +
                   number_text(threshold));
    }
  }
  if (weights_ok && !terms->empty() && !(total > 0) && out->clean("/objective/terms")) {
    out->add("/objective/terms", "weights sum to 0: at least one weight must be > 0");
  }
}

}  // namespace

bool is_path_below(const std::string& path) {
  bool bad = (!path.empty() && path.front() == '/') || path.find('\\') != std::string::npos ||
             path.find('\0') != std::string::npos;
  std::stringstream ss(path);
  for (std::string part; std::getline(ss, part, '/');) bad = bad || part == "..";
  return !bad;
}

namespace {

void check_outputs(const json& job, Issues* out) {
  const json* outputs = field(job, "outputs");
  const auto dir = string_of(outputs ? field(*outputs, "dir") : nullptr);
  if (!dir || dir->empty()) return;
  if (!is_path_below(*dir)) {
    out->add("/outputs/dir",
             "must be a relative path without \"..\" (and without '\\'), got " + json_quoted(*dir));
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------

JobError::JobError(std::string file, std::vector<JobIssue> issues)
    : std::runtime_error([&] {
        std::string s;
        for (const auto& i : issues) {
          if (!s.empty()) s += '\n';
          s += file + ": " + (i.pointer.empty() ? "(document)" : i.pointer) + ": " + i.message;
        }
        return s.empty() ? file + ": invalid job" : s;
      }()),
      file_(std::move(file)),
      issues_(std::move(issues)) {}

int edit_distance(const std::string& a, const std::string& b) {
  std::vector<int> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    int diagonal = row[0];
    row[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string closest_name(const std::string& word, const std::vector<std::string>& candidates) {
  if (word.size() > 200) return "";
  const int limit = std::max(2, static_cast<int>(word.size() / 4));
  std::string best;
  int best_d = limit + 1;
  // A word that starts another ("reference" -> "reference_controller") is a close match.
  if (word.size() >= 3) {
    for (const auto& c : candidates) {
      if (c.size() > word.size() && c.compare(0, word.size(), word) == 0) return c;
    }
  }
  for (const auto& c : candidates) {
    const int d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

const json& schema_json() {
  static const json schema = json::parse(schema_text());
  return schema;
}

std::vector<JobIssue> validate(const json& job, const std::string& file) {
  Issues out;
  // An experiment file of `tuner experiment` is not a job: say so instead of listing its
  // fields as unknown.
  if (job.is_object() && job.contains("base_job") && job.contains("variants")) {
    out.add("",
            "this is an experiment file (it has base_job and variants), not a job: run it "
            "with `tuner experiment FILE`; `tuner validate` checks job files");
    return out.take();
  }
  schema_issues(job, &out);
  if (!job.is_object()) return out.take();

  // Plant section: its own parser reports its problems (pointers under /plant).
  std::unique_ptr<plant::Model> model;
  const json* plant_json = field(job, "plant");
  if (!plant_json || plant_json->is_object()) {
    std::vector<plant::ModelIssue> plant_issues;
    const plant::ModelDescription d = plant::description_from_job_json(
        plant_json ? *plant_json : json::object(), "/plant", file, &plant_issues);
    for (const auto& i : plant_issues) out.add(i.path, i.message);
    if (plant_issues.empty()) {
      try {
        model = std::make_unique<plant::Model>(d);
      } catch (const plant::ModelError& e) {
        for (const auto& i : e.issues()) out.add("/plant" + i.path, i.message);
      } catch (const std::exception& e) {
        out.add("/plant", e.what());
      }
    }
  }

  check_simulation(job, &out);
  const json* sim = field(job, "simulation");
  double control_period = 1e-3;
  if (sim && out.clean("/simulation/control_period")) {
    control_period = number(field(*sim, "control_period")).value_or(1e-3);
  }

  const ControllerCheck ctrl = check_controller(field(job, "controller"), "/controller", "fosmc",
                                                model.get(), control_period, true, &out);
  const json* objective = field(job, "objective");
  check_controller(objective ? field(*objective, "reference_controller") : nullptr,
                   "/objective/reference_controller", "pid", model.get(), control_period, false,
                   &out);
  check_objective(job, &out);
  check_scenarios(job, &out);
  check_optimizers(job, &out);
  check_outputs(job, &out);

  // Arm IK starting point: one value per arm joint.
  const json* reference = field(job, "reference");
  const json* arm = reference ? field(*reference, "arm") : nullptr;
  if (const json* guess = arm ? field(*arm, "initial_guess") : nullptr;
      guess && guess->is_array() && model && out.clean("/reference/arm/initial_guess")) {
    if (static_cast<int>(guess->size()) != model->num_links()) {
      out.add("/reference/arm/initial_guess", "expected " + std::to_string(model->num_links()) +
                                                  " values (one per arm joint), got " +
                                                  std::to_string(guess->size()));
    }
  }

  // The RBF fit needs a network.
  const json* fit = field(job, "rbf_fit");
  if (const auto mode = string_of(fit ? field(*fit, "mode") : nullptr);
      mode && *mode != "none" && out.clean("/rbf_fit/mode")) {
    const json* c = field(job, "controller");
    const json* settings = c ? field(*c, "settings") : nullptr;
    if (!bool_setting(settings, "rbf")) {
      out.add("/rbf_fit/mode",
              json_quoted(*mode) + " needs an RBF network: set controller.settings.rbf to true");
    }
  }
  (void)ctrl;
  return out.take();
}

namespace {

// Duplicate keys of a JSON text, by SAX events, in linear time (nlohmann's callback parser
// revisits a parent's elements at the end of every object: quadratic in the objects).
class DuplicateKeys {
 public:
  std::vector<JobIssue> issues;

  bool null() { return value(); }
  bool boolean(bool) { return value(); }
  bool number_integer(json::number_integer_t) { return value(); }
  bool number_unsigned(json::number_unsigned_t) { return value(); }
  bool number_float(json::number_float_t, const json::string_t&) { return value(); }
  bool string(json::string_t&) { return value(); }
  bool binary(json::binary_t&) { return value(); }
  bool start_object(std::size_t) { return open(true); }
  bool start_array(std::size_t) { return open(false); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool key(json::string_t& k) {
    if (frames_.empty() || !frames_.back().object) return true;
    frames_.back().token = k;
    if (!frames_.back().keys.insert(k).second && issues.size() < 100) {
      std::string p;
      for (size_t i = 0; i + 1 < frames_.size(); ++i) p += "/" + token_of(frames_[i]);
      issues.push_back({p + "/" + escape_token(k), "duplicate key " + json_quoted(k) +
                                                       " in this object (JSON keeps only the "
                                                       "last one)"});
    }
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) {
    return false;  // json::parse, run first, reports it
  }

 private:
  struct Frame {
    bool object = false;
    std::unordered_set<std::string> keys;
    std::string token;
    long index = -1;
  };
  std::vector<Frame> frames_;
  static std::string token_of(const Frame& f) {
    return f.object ? escape_token(f.token) : std::to_string(f.index);
  }
  bool value() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().index;
    return true;
  }
  bool open(bool object) {
    value();
    frames_.push_back(Frame{object, {}, {}, -1});
    return true;
  }
  bool close() {
    if (!frames_.empty()) frames_.pop_back();
    return true;
  }
};

}  // namespace

json parse_json_text(const std::string& text, const std::string& file) {
  json j;
  try {
    j = json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const json::exception& e) {
    std::string msg = e.what();
    const size_t close = msg.find("] ");
    if (msg.rfind("[json.exception", 0) == 0 && close != std::string::npos) {
      msg = msg.substr(close + 2);
    }
    throw JobError(file, {{"", "malformed JSON: " + msg}});
  }
  DuplicateKeys scan;
  json::sax_parse(text, &scan);
  if (!scan.issues.empty()) throw JobError(file, std::move(scan.issues));
  return j;
}

int validate_files(const std::vector<std::string>& files, std::ostream& err,
                   const FileCheck& check) {
  int status = 0;
  for (const auto& f : files) {
    std::vector<JobIssue> issues;
    std::string why;
    const std::optional<std::string> text = common::read_bounded_file(f, &why);
    if (!text) {
      issues.push_back({"", why});
    } else {
      try {
        issues = check ? check(*text, f) : validate(parse_json_text(*text, f), f);
      } catch (const JobError& e) {
        issues = e.issues();
      } catch (const std::exception& e) {
        issues.push_back({"", std::string("internal error while validating: ") + e.what()});
      }
    }
    for (const auto& i : issues) {
      err << f << ": " << (i.pointer.empty() ? "(document)" : i.pointer) << ": " << i.message
          << '\n';
    }
    if (!issues.empty()) status = 2;
  }
  return status;
}

}  // namespace jobs
