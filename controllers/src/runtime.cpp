#include "controllers/runtime.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/read_file.hpp"
#include "plant/kinematics.hpp"

namespace controllers {
using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& pointer, const std::string& rule) {
  throw std::invalid_argument(pointer + ": " + rule);
}

double rounded(double v, GainPrecision precision) {
  return precision == GainPrecision::kFloat32 ? static_cast<double>(static_cast<float>(v)) : v;
}

// The shortest of 15, 16 or 17 significant digits that reads back as v (0.1, not
// 0.10000000000000001).
std::string number(double v) {
  std::string out;
  for (int digits = 15; digits <= 17; ++digits) {
    std::ostringstream os;
    os.precision(digits);
    os << v;
    out = os.str();
    if (std::strtod(out.c_str(), nullptr) == v) break;
  }
  return out;
}

std::string parameter_list(const Controller& c) {
  std::string s;
  for (const auto& p : c.parameters()) s += (s.empty() ? "" : ", ") + p.name;
  return s.empty() ? "none" : s;
}

void check_measurement(const plant::Model& m, const Measurement& x) {
  plant::check_size("Measurement.q", x.q.size(), m.nq());
  plant::check_size("Measurement.eta", x.eta.size(), m.nv());
  if (!std::isfinite(x.t) || !x.q.allFinite() || !x.eta.allFinite())
    throw std::invalid_argument("Measurement: t, q and eta must be finite");
}

}  // namespace

Measurement Measurement::zeros(const plant::Model& nominal) {
  return {0.0, plant::VecQ::Zero(nominal.nq()), plant::VecV::Zero(nominal.nv())};
}

Reference Reference::zeros(const plant::Model& nominal) {
  const ControlInput in = ControlInput::zeros(nominal);
  const int n = nominal.num_links();
  return {in.base, plant::VecV::Zero(n), plant::VecV::Zero(n), plant::VecV::Zero(n)};
}

std::unique_ptr<Controller> controller_from_gain_file(const GainFile& file,
                                                      const plant::Model& nominal,
                                                      PlantCheck plant_check) {
  check_gain_file_plant(file, nominal, plant_check);
  bool known = false;
  std::string allowed;
  for (const auto& t : controller_types()) {
    known = known || t == file.controller_type;
    allowed += (allowed.empty() ? "" : ", ") + t;
  }
  if (!known)
    bad("/controller_type",
        "unknown controller \"" + file.controller_type + "\"; allowed: " + allowed);
  if (!std::isfinite(file.control_period) || !(file.control_period > 0))
    bad("/control_period", "must be finite and > 0, got " + number(file.control_period));
  ControllerSettings settings =
      parse_controller_settings(file.settings, file.control_period, "/settings");
  if (file.fractional.is_object()) {
    settings.fractional = parse_fractional_settings(file.fractional, "/fractional");
    const double h = settings.fractional.h;
    if (std::abs(h - file.control_period) > 1e-12 * file.control_period)
      bad("/fractional/h",
          "expected the control period " + number(file.control_period) + " s, got " + number(h));
  }
  std::unique_ptr<Controller> c;
  try {
    c = make_controller(file.controller_type, nominal, settings);
  } catch (const std::invalid_argument& e) {
    bad("/settings", e.what());
  }
  if (c->parameter_index("alpha") >= 0 && !file.fractional.is_object())
    bad("/fractional", "missing: a " + file.controller_type +
                           " controller needs the settings of its fractional operator");
  return c;
}

Params params_from_gain_file(const GainFile& file, const Controller& controller,
                             GainPrecision precision) {
  const auto& infos = controller.parameters();
  Params p = controller.default_params();
  std::vector<bool> given(infos.size(), false);
  for (size_t i = 0; i < file.parameters.size(); ++i) {
    const GainParameter& e = file.parameters[i];
    const std::string ip = "/parameters/" + std::to_string(i);
    const int idx = controller.parameter_index(e.name);
    if (idx < 0)
      bad(ip + "/name", "\"" + e.name + "\" is not a parameter of " + controller.type() +
                            "; its parameters: " + parameter_list(controller));
    const ParamInfo& info = infos[static_cast<size_t>(idx)];
    const double v = rounded(e.value, precision);
    if (!info.admissible(v))
      bad(ip + "/value", number(v) + " (" + e.name + ", " + info.unit +
                             "): must be finite and in " + info.admissible_range());
    if (given[static_cast<size_t>(idx)]) bad(ip + "/name", "\"" + e.name + "\" is given twice");
    given[static_cast<size_t>(idx)] = true;
    p.values[static_cast<size_t>(idx)] = v;
  }
  for (size_t k = 0; k < infos.size(); ++k)
    if (!given[k])
      bad("/parameters", "missing parameter \"" + infos[k].name + "\" (" + controller.type() +
                             " needs: " + parameter_list(controller) + ")");

  if (!file.rbf.empty()) {
    const RbfOptions& ro = controller.settings().rbf;
    if (!ro.enabled)
      bad("/rbf", std::to_string(file.rbf.size()) +
                      " channels given, but the controller has no RBF network (settings.rbf off)");
    const std::vector<std::string> names = channel_names(controller.nominal_model());
    if (file.rbf.size() != names.size())
      bad("/rbf", "expected " + std::to_string(names.size()) + " channels (one per input), got " +
                      std::to_string(file.rbf.size()));
    const int inputs = ro.input == RbfInput::kErrorAndRate ? 2 : 1;
    for (size_t c = 0; c < names.size(); ++c) {
      const GainRbfChannel& ch = file.rbf[c];
      const std::string cp = "/rbf/" + std::to_string(c);
      if (ch.channel != names[c])
        bad(cp + "/channel", "expected \"" + names[c] + "\", got \"" + ch.channel + "\"");
      if (ch.inputs() != inputs)
        bad(cp + "/centres", "expected " + std::to_string(inputs) + " rows (network inputs), got " +
                                 std::to_string(ch.inputs()));
      if (ch.hidden() != ro.hidden)
        bad(cp + "/widths", "expected " + std::to_string(ro.hidden) +
                                " entries (settings.rbf.hidden), got " +
                                std::to_string(ch.hidden()));
      RbfParams rp;
      rp.centres.resize(ch.inputs(), ch.hidden());
      rp.widths.resize(ch.hidden());
      rp.initial_weights.resize(ch.hidden());
      for (int j = 0; j < ch.hidden(); ++j) {
        for (int i = 0; i < ch.inputs(); ++i)
          rp.centres(i, j) =
              rounded(ch.centres[static_cast<size_t>(i)][static_cast<size_t>(j)], precision);
        rp.widths(j) = rounded(ch.widths[static_cast<size_t>(j)], precision);
        rp.initial_weights(j) = rounded(ch.weights[static_cast<size_t>(j)], precision);
      }
      p.rbf.push_back(std::move(rp));
    }
  }
  std::string why;
  if (!controller.IsValid(p, &why))
    bad(why.rfind("params.rbf", 0) == 0 ? "/rbf" : "/parameters", why);
  return p;
}

RuntimeController::RuntimeController(const GainFile& file, GainPrecision precision)
    : RuntimeController(file, plant::Model(gain_file_plant(file)), precision) {}

RuntimeController::RuntimeController(const GainFile& file, const plant::Model& nominal,
                                     GainPrecision precision, PlantCheck plant_check)
    : controller_(controller_from_gain_file(file, nominal, plant_check)),
      params_(params_from_gain_file(file, *controller_, precision)),
      state_(controller_->make_state(params_)),
      input_(ControlInput::zeros(controller_->nominal_model())),
      tau_(plant::VecV::Zero(controller_->num_channels())) {
  input_.period = control_period();
}

RuntimeController RuntimeController::from_json(const json& file, const plant::Model& nominal,
                                               GainPrecision precision, PlantCheck plant_check) {
  return RuntimeController(parse_gain_file(file), nominal, precision, plant_check);
}

RuntimeController RuntimeController::from_json(const json& file, GainPrecision precision) {
  return RuntimeController(parse_gain_file(file), precision);
}

namespace {

json read_gain_file(const std::filesystem::path& path) {
  std::string why;
  const std::optional<std::string> text = common::read_bounded_file(path.string(), &why);
  if (!text) throw std::invalid_argument(path.string() + ": " + why);
  try {
    return json::parse(*text);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(path.string() + ": malformed JSON: " + e.what());
  }
}

template <typename Load>
RuntimeController load_prefixed(const std::filesystem::path& path, Load load) {
  const json j = read_gain_file(path);
  try {
    return load(j);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path.string() + ": " + e.what());
  }
}

}  // namespace

RuntimeController RuntimeController::from_file(const std::filesystem::path& path,
                                               const plant::Model& nominal, GainPrecision precision,
                                               PlantCheck plant_check) {
  return load_prefixed(
      path, [&](const json& j) { return from_json(j, nominal, precision, plant_check); });
}

RuntimeController RuntimeController::from_file(const std::filesystem::path& path,
                                               GainPrecision precision) {
  return load_prefixed(path, [&](const json& j) { return from_json(j, precision); });
}

RuntimeController::RuntimeController(RuntimeController&&) noexcept = default;
RuntimeController& RuntimeController::operator=(RuntimeController&&) noexcept = default;
RuntimeController::~RuntimeController() = default;

void RuntimeController::reset(const Measurement& initial) {
  check_measurement(controller_->nominal_model(), initial);
  state_ = controller_->make_state(params_);
}

const plant::VecV& RuntimeController::step(const Measurement& m, const Reference& r) {
  const plant::Model& model = controller_->nominal_model();
  const int n_arm = model.num_links();
  plant::check_size("Measurement.q", m.q.size(), model.nq());
  plant::check_size("Measurement.eta", m.eta.size(), model.nv());
  plant::check_size("Reference.arm_q", r.arm_q.size(), n_arm);
  plant::check_size("Reference.arm_qd", r.arm_qd.size(), n_arm);
  plant::check_size("Reference.arm_qdd", r.arm_qdd.size(), n_arm);
  input_.t = m.t;
  input_.q = m.q;
  input_.eta = m.eta;
  input_.base = r.base;
  const int arm0 = model.arm_v_offset();
  for (int j = 0; j < n_arm; ++j) {
    input_.q_ref(arm0 + j) = r.arm_q(j);
    input_.qd_ref(arm0 + j) = r.arm_qd(j);
    input_.qdd_ref(arm0 + j) = r.arm_qdd(j);
  }
  controller_->compute(*state_, input_, tau_);
  return tau_;
}

}  // namespace controllers
