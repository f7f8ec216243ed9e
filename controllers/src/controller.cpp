#include "controllers/controller.hpp"

#include "common/validation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "controllers/baselines.hpp"
#include "controllers/fosmc.hpp"
#include "controllers/predictive.hpp"
#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"
#include "plant/trig.hpp"

namespace controllers {
namespace {

using common::fail;

bool positive_finite(double x) {
  return std::isfinite(x) && x > 0;
}

}  // namespace

double switching(SwitchingFunction f, double s, double phi) {
  switch (f) {
    case SwitchingFunction::kSign:
      return static_cast<double>((s > 0) - (s < 0));
    case SwitchingFunction::kSat:
      return std::clamp(s / phi, -1.0, 1.0);
    case SwitchingFunction::kTanh:
      return plant::tanh_fast(s / phi);
  }
  return 0.0;
}

SwitchingFunction switching_function_from_string(const std::string& name) {
  if (name == "sign" || name == "sgn") return SwitchingFunction::kSign;
  if (name == "sat") return SwitchingFunction::kSat;
  if (name == "tanh") return SwitchingFunction::kTanh;
  throw std::invalid_argument("unknown switching function \"" + name +
                              "\": allowed values are sign, sat, tanh");
}

std::string to_string(SwitchingFunction f) {
  switch (f) {
    case SwitchingFunction::kSign:
      return "sign";
    case SwitchingFunction::kSat:
      return "sat";
    case SwitchingFunction::kTanh:
      return "tanh";
  }
  return "unknown";
}

FractionalSettings ControllerSettings::default_fractional_settings() {
  FractionalSettings f;
  // Full-memory GL realised as 8 exact terms + a sum of exponentials (docs/controllers.md:
  // accuracy vs cost). memory_length applies if the method is switched to GrunwaldLetnikov.
  f.method = FractionalSettings::SumOfExponentials;
  f.h = 1e-3;
  f.max_samples = 100000;  // accuracy horizon of the SOE tail: 100 s at 1 kHz
  f.soe_tolerance = 1e-3;  // tail weights to 0.1 %: max torque difference 2 mN m (docs)
  f.memory_length = 1000;  // GL short memory: 1 s window at 1 kHz
  f.omega_low = 1e-2;
  f.omega_high = 1e3;
  f.oustaloup_order = 5;
  return f;
}

Eigen::Vector2d base_acceleration_limits(const plant::Model& nominal) {
  if (nominal.fixed_base()) throw std::invalid_argument("base_acceleration_limits: fixed base");
  plant::Data data(nominal);
  const plant::VecQ q = plant::VecQ::Zero(nominal.nq());
  const plant::MatV& M = plant::reduced_mass_matrix(nominal, data, q);
  const double limit = nominal.torque_limits()(0);
  // Wheel accelerations of the free base (arm held: its rows are not solved for).
  const Eigen::Matrix2d Mw = M.topLeftCorner(2, 2);
  const Eigen::Vector2d forward = Mw.ldlt().solve(Eigen::Vector2d(limit, limit));
  const Eigen::Vector2d turn = Mw.ldlt().solve(Eigen::Vector2d(limit, -limit));
  return {std::abs(plant::base_twist(nominal, forward(0), forward(1))(0)),
          std::abs(plant::base_twist(nominal, turn(0), turn(1))(1))};
}

double RbfOptions::max_compensation(double inertia) const {
  return inertia * output_scale * weight_norm_bound * std::sqrt(static_cast<double>(hidden));
}

bool ControllerSettings::IsValid(std::string* why) const {
  if (!positive_finite(control_period)) {
    return fail(why, "control_period", control_period, "must be finite and > 0");
  }
  FractionalSettings probe = fractional;
  probe.h = control_period;
  probe.alpha = -0.5;
  probe.caputo = false;
  std::string w;
  if (!probe.IsValid(&w)) {
    if (why) *why = "fractional." + w;
    return false;
  }
  if (rbf.hidden < 1) return fail(why, "rbf.hidden", rbf.hidden, "must be >= 1");
  if (!(rbf.learning_rate >= 0) || !std::isfinite(rbf.learning_rate)) {
    return fail(why, "rbf.learning_rate", rbf.learning_rate, "must be finite and >= 0");
  }
  if (!(rbf.leakage >= 0) || !std::isfinite(rbf.leakage)) {
    return fail(why, "rbf.leakage", rbf.leakage, "must be finite and >= 0");
  }
  if (!(rbf.weight_norm_bound > 0)) {
    return fail(why, "rbf.weight_norm_bound", rbf.weight_norm_bound, "must be > 0");
  }
  if (!positive_finite(rbf.input_scale)) {
    return fail(why, "rbf.input_scale", rbf.input_scale, "must be finite and > 0");
  }
  if (!positive_finite(rbf.output_scale)) {
    return fail(why, "rbf.output_scale", rbf.output_scale, "must be finite and > 0");
  }
  if (!positive_finite(rbf.width)) return fail(why, "rbf.width", rbf.width, "must be > 0");
  if (!(rbf.centre_span >= 0) || !std::isfinite(rbf.centre_span)) {
    return fail(why, "rbf.centre_span", rbf.centre_span, "must be finite and >= 0");
  }
  const std::pair<const char*, const std::vector<int>*> tables[] = {
      {"fuzzy_kp_rules", &fuzzy_kp_rules},
      {"fuzzy_ki_rules", &fuzzy_ki_rules},
      {"fuzzy_kd_rules", &fuzzy_kd_rules}};
  for (const auto& [name, t] : tables) {
    if (!t->empty() && t->size() != 49) {
      return fail(why, name, t->size(), "must have 49 entries (7x7) or be empty");
    }
    for (size_t i = 0; i < t->size(); ++i) {
      if ((*t)[i] < -3 || (*t)[i] > 3) {
        return fail(why, std::string(name) + "/" + std::to_string(i), (*t)[i],
                    "must be in -3..3 (NB..PB)");
      }
    }
  }
  if (mpc.horizon < 1 || mpc.horizon > kMaxMpcHorizon) {
    return fail(why, "mpc.horizon", mpc.horizon,
                "must be an integer in [1, " + std::to_string(kMaxMpcHorizon) + "]");
  }
  const std::pair<const char*, double> mpc_positive[] = {
      {"mpc.step", mpc.step},
      {"mpc.max_speed_correction", mpc.max_speed_correction},
      {"mpc.max_yaw_rate_correction", mpc.max_yaw_rate_correction},
      {"mpc.max_joint_acceleration", mpc.max_joint_acceleration},
      {"aukf.position_noise", aukf.position_noise},
      {"aukf.heading_noise", aukf.heading_noise},
      {"aukf.wheel_rate_noise", aukf.wheel_rate_noise},
      {"aukf.joint_angle_noise", aukf.joint_angle_noise},
      {"aukf.joint_rate_noise", aukf.joint_rate_noise}};
  for (const auto& [name, value] : mpc_positive) {
    if (!positive_finite(value)) return fail(why, name, value, "must be finite and > 0");
  }
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"mpc.max_base_acceleration", mpc.max_base_acceleration},
        {"mpc.max_base_angular_acceleration", mpc.max_base_angular_acceleration}}) {
    if (!(value >= 0) || !std::isfinite(value))
      return fail(why, name, value, "must be finite and >= 0 (0: the wheel torque limits' bound)");
  }
  if (mpc.qp_max_iterations < 1) {
    return fail(why, "mpc.qp_max_iterations", mpc.qp_max_iterations, "must be an integer >= 1");
  }
  if (mpc.gauss_newton_iterations < 1) {
    return fail(why, "mpc.gauss_newton_iterations", mpc.gauss_newton_iterations,
                "must be an integer >= 1");
  }
  if (!(aukf.forgetting > 0 && aukf.forgetting < 1)) {
    return fail(why, "aukf.forgetting", aukf.forgetting, "must be in (0, 1)");
  }
  if (!(aukf.noise_floor_ratio >= 0 && aukf.noise_floor_ratio <= 1)) {
    return fail(why, "aukf.noise_floor_ratio", aukf.noise_floor_ratio, "must be in [0, 1]");
  }
  for (size_t i = 0; i < constant_torque.size(); ++i) {
    if (!std::isfinite(constant_torque[i])) {
      return fail(why, "constant_torque/" + std::to_string(i), constant_torque[i],
                  "must be finite");
    }
  }
  return true;
}

ControlInput ControlInput::zeros(const plant::Model& model) {
  ControlInput in;
  in.q = plant::VecQ::Zero(model.nq());
  in.eta = plant::VecV::Zero(model.nv());
  in.q_ref = plant::VecV::Zero(model.nv());
  in.qd_ref = plant::VecV::Zero(model.nv());
  in.qdd_ref = plant::VecV::Zero(model.nv());
  in.base.p.setZero();
  in.base.v.setZero();
  in.base.a.setZero();
  in.base.j.setZero();
  return in;
}

ControllerState::ControllerState(const plant::Model& nominal) : nominal_data(nominal) {
  const int nv = nominal.nv();
  q_ref = qd_ref = qdd_ref = error = error_rate = sliding = compensation = friction_nominal =
      rbf_output_scale = plant::VecV::Zero(nv);
  rbf_input.setZero();
}
ControllerState::~ControllerState() = default;

Controller::Controller(std::string type, const plant::Model& nominal,
                       const ControllerSettings& settings)
    : type_(std::move(type)), nominal_(nominal), settings_(settings) {
  std::string why;
  if (!settings_.IsValid(&why)) {
    throw std::invalid_argument("controller \"" + type_ + "\": settings." + why);
  }
  settings_.fractional.h = settings_.control_period;
}
Controller::~Controller() = default;

std::string ParamInfo::admissible_range() const {
  if (log_scale) return zero_allowed ? "[0, inf)" : "(0, inf)";
  std::ostringstream o;
  o << "[" << lower << ", " << upper << "]";
  return o.str();
}

int Controller::add_parameter(ParamInfo info) {
  parameters_.push_back(std::move(info));
  return static_cast<int>(parameters_.size()) - 1;
}

void Controller::add_kanayama_parameters() {
  if (nominal_.fixed_base()) return;
  const KanayamaGains d;
  idx_kx_ = add_parameter({"k_x", "1/s", "Kanayama along-track gain", d.k_x, 0.1, 500.0, true});
  idx_ky_ = add_parameter({"k_y", "1/m^2", "Kanayama lateral gain", d.k_y, 0.1, 1000.0, true});
  idx_kth_ = add_parameter({"k_th", "1/m", "Kanayama heading gain", d.k_th, 0.1, 200.0, true});
}

int Controller::parameter_index(const std::string& name) const {
  for (size_t i = 0; i < parameters_.size(); ++i) {
    if (parameters_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Params Controller::default_params() const {
  Params p;
  p.values.reserve(parameters_.size());
  for (const auto& info : parameters_) p.values.push_back(info.default_value);
  return p;
}

bool Controller::IsValid(const Params& p, std::string* why) const {
  if (p.values.size() != parameters_.size()) {
    if (why) {
      *why = "params.values: expected " + std::to_string(parameters_.size()) + " (" + type_ +
             "), got " + std::to_string(p.values.size());
    }
    return false;
  }
  for (size_t i = 0; i < parameters_.size(); ++i) {
    const auto& info = parameters_[i];
    const double v = p.values[i];
    if (!info.admissible(v))
      return fail(why, "params." + info.name, v,
                  "must be finite and in " + info.admissible_range());
  }
  return check_params(p, why);
}

std::unique_ptr<ControllerState> Controller::make_state(const Params& p) const {
  std::string why;
  if (!IsValid(p, &why)) throw std::invalid_argument("controller \"" + type_ + "\": " + why);
  auto s = create_state(p);
  s->values = p.values;
  return s;
}

void Controller::compute(ControllerState& state, const ControlInput& in, plant::VecV& tau) const {
  const int nv = nominal_.nv();
  plant::check_size("ControlInput.q", in.q.size(), nominal_.nq());
  plant::check_size("ControlInput.eta", in.eta.size(), nv);
  plant::check_size("ControlInput.q_ref", in.q_ref.size(), nv);
  plant::check_size("ControlInput.qd_ref", in.qd_ref.size(), nv);
  plant::check_size("ControlInput.qdd_ref", in.qdd_ref.size(), nv);
  ++state.steps;
  const int arm0 = nominal_.arm_v_offset();
  const int q_shift = nominal_.arm_q_offset() - arm0;  // q index = channel + q_shift
  if (!nominal_.fixed_base() && idx_kx_ >= 0) {
    const KanayamaGains g{state.values[idx_kx_], state.values[idx_ky_], state.values[idx_kth_]};
    update_wheel_reference(
        nominal_, g, in.base, in.q, in.period,
        settings_.wheel_acceleration == WheelAccelerationReference::kFiniteDifference,
        state.wheels);
    set_wheel_channels(state, in);
  }
  for (int c = arm0; c < nv; ++c) {
    state.q_ref(c) = in.q_ref(c);
    state.qd_ref(c) = in.qd_ref(c);
    state.qdd_ref(c) = in.qdd_ref(c);
  }
  for (int c = 0; c < nv; ++c) {
    state.error(c) = state.q_ref(c) - in.q(c + q_shift);
    state.error_rate(c) = state.qd_ref(c) - in.eta(c);
  }
  if (settings_.friction_compensation) {
    plant::friction_torques(nominal_, in.eta, state.friction_nominal);
  } else {
    state.friction_nominal.setZero();
  }
  tau.resize(nv);
  control_law(state, in, tau);
}

void Controller::set_wheel_channels(ControllerState& state, const ControlInput& in) const {
  if (nominal_.fixed_base()) return;
  for (int c = 0; c < 2; ++c) {
    state.q_ref(c) = state.wheels.angle(c);
    state.qd_ref(c) = state.wheels.rate(c);
    state.qdd_ref(c) = state.wheels.accel(c);
    state.error(c) = state.q_ref(c) - in.q(3 + c);
    state.error_rate(c) = state.qd_ref(c) - in.eta(c);
  }
  state.base_speed_cmd = state.wheels.twist(0);
  state.base_yaw_rate_cmd = state.wheels.twist(1);
}

void Controller::nominal_inverse_dynamics(ControllerState& state, const ControlInput& in,
                                          const plant::VecV& a, plant::VecV& tau) const {
  const plant::MatV& M = plant::reduced_mass_matrix(nominal_, state.nominal_data, in.q);
  const plant::VecV& h = plant::nonlinear_effects(nominal_, state.nominal_data, in.q, in.eta);
  tau.noalias() = M * a;
  tau += h;
  tau += state.friction_nominal;
}

const std::vector<std::string>& controller_types() {
  static const std::vector<std::string> types = {"fosmc",     "smc",     "pid",     "ct_pd",
                                                 "fuzzy_pid", "ndobc",   "mpc_smc", "aukf_nmpc",
                                                 "none",      "constant"};
  return types;
}

std::unique_ptr<Controller> make_controller(const std::string& type, const plant::Model& nominal,
                                            const ControllerSettings& settings) {
  if (type == "fosmc") return std::make_unique<FosmcController>(nominal, settings);
  if (type == "smc") return std::make_unique<SmcController>(nominal, settings);
  if (type == "pid") return std::make_unique<PidController>(nominal, settings, false);
  if (type == "fuzzy_pid") return std::make_unique<PidController>(nominal, settings, true);
  if (type == "ct_pd") return std::make_unique<CtPdController>(nominal, settings);
  if (type == "ndobc") return std::make_unique<NdobController>(nominal, settings);
  if (type == "mpc_smc") return std::make_unique<MpcSmcController>(nominal, settings);
  if (type == "aukf_nmpc") return std::make_unique<AukfNmpcController>(nominal, settings);
  if (type == "none") return std::make_unique<ConstantController>(nominal, settings, true);
  if (type == "constant") return std::make_unique<ConstantController>(nominal, settings, false);
  std::string allowed;
  for (const auto& t : controller_types()) allowed += (allowed.empty() ? "" : ", ") + t;
  throw std::invalid_argument("unknown controller type \"" + type + "\": allowed values are " +
                              allowed);
}

}  // namespace controllers
