#include "controllers/baselines.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "plant/dynamics.hpp"

namespace controllers {
namespace {

constexpr int NB = -3, NM = -2, NS = -1, ZO = 0, PS = 1, PM = 2, PB = 3;

// Rows: e NB..PB; columns: e_dot NB..PB (baselines.hpp lists the same tables).
constexpr FuzzyTable kKpTable = {PB, PB, PM, PM, PS, ZO, ZO,  //
                                 PB, PB, PM, PS, PS, ZO, NS,  //
                                 PM, PM, PM, PS, ZO, NS, NS,  //
                                 PM, PM, PS, ZO, NS, NM, NM,  //
                                 PS, PS, ZO, NS, NS, NM, NM,  //
                                 PS, ZO, NS, NM, NM, NM, NB,  //
                                 ZO, ZO, NM, NM, NM, NB, NB};
constexpr FuzzyTable kKiTable = {NB, NB, NM, NM, NS, ZO, ZO,  //
                                 NB, NB, NM, NS, NS, ZO, ZO,  //
                                 NB, NM, NS, NS, ZO, PS, PS,  //
                                 NM, NM, NS, ZO, PS, PM, PM,  //
                                 NM, NS, ZO, PS, PS, PM, PB,  //
                                 ZO, ZO, PS, PS, PM, PB, PB,  //
                                 ZO, ZO, PS, PM, PM, PB, PB};
constexpr FuzzyTable kKdTable = {PS, NS, NB, NB, NB, NM, PS,  //
                                 PS, NS, NB, NM, NM, NS, ZO,  //
                                 ZO, NS, NM, NM, NS, NS, ZO,  //
                                 ZO, NS, NS, NS, NS, NS, ZO,  //
                                 ZO, ZO, ZO, ZO, ZO, ZO, ZO,  //
                                 PB, NS, PS, PS, PS, PS, PB,  //
                                 PB, PM, PM, PM, PS, PS, PB};

// Memberships of the seven triangular sets centred at -1 + i/3 (partition of unity).
void memberships(double x, std::array<double, 7>& mu) {
  const double u = 3.0 * std::clamp(x, -1.0, 1.0) + 3.0;  // set i is centred at u = i
  for (int i = 0; i < 7; ++i) mu[static_cast<size_t>(i)] = std::max(0.0, 1.0 - std::abs(u - i));
}

void size_all(int nv, std::initializer_list<plant::VecV*> v) {
  for (auto* p : v) *p = plant::VecV::Zero(nv);
}

}  // namespace

// ------------------------------------------------------------------------------- smc -------

SmcController::SmcController(const plant::Model& nominal, const ControllerSettings& settings)
    : Controller("smc", nominal, settings) {
  if (!nominal.fixed_base()) {
    idx_lambda_wheel_ = add_parameter(
        {"lambda_wheel", "1/s", "sliding-surface gain, wheels", 10.0, 0.1, 500.0, true});
    idx_k_wheel_ =
        add_parameter({"k_wheel", "rad/s^2", "switching gain, wheels", 10.0, 0.01, 1000.0, true});
  }
  idx_lambda_arm_ = add_parameter(
      {"lambda_arm", "1/s", "sliding-surface gain, arm joints", 20.0, 0.1, 500.0, true});
  idx_k_arm_ =
      add_parameter({"k_arm", "rad/s^2", "switching gain, arm joints", 200.0, 0.01, 1000.0, true});
  idx_phi_ = add_parameter(
      {"phi", "rad/s", "boundary-layer width of sat/tanh switching", 1.0, 1e-4, 100.0, true});
  add_kanayama_parameters();
}

std::unique_ptr<ControllerState> SmcController::create_state(const Params&) const {
  return std::make_unique<ControllerState>(nominal_);
}

void SmcController::control_law(ControllerState& st, const ControlInput& in,
                                plant::VecV& tau) const {
  const auto& v = st.values;
  const double phi = v[static_cast<size_t>(idx_phi_)];
  plant::VecV& a = st.compensation;  // reused as scratch below, zeroed after use
  for (int c = 0; c < nominal_.nv(); ++c) {
    const bool wheel = is_wheel(c);
    const double lambda = v[static_cast<size_t>(wheel ? idx_lambda_wheel_ : idx_lambda_arm_)];
    const double k = v[static_cast<size_t>(wheel ? idx_k_wheel_ : idx_k_arm_)];
    const double s = st.error_rate(c) + lambda * st.error(c);
    st.sliding(c) = s;
    a(c) = st.qdd_ref(c) + lambda * st.error_rate(c) + k * switching(settings_.switching, s, phi);
  }
  nominal_inverse_dynamics(st, in, a, tau);
  a.setZero();
}

// ------------------------------------------------------------------------ pid, fuzzy -------

const FuzzyTable& default_fuzzy_table(int which) {
  switch (which) {
    case 0:
      return kKpTable;
    case 1:
      return kKiTable;
    case 2:
      return kKdTable;
  }
  throw std::invalid_argument("default_fuzzy_table: which = " + std::to_string(which) +
                              ": must be 0 (Kp), 1 (Ki) or 2 (Kd)");
}

double fuzzy_inference(const FuzzyTable& table, double e_n, double ed_n) {
  std::array<double, 7> me{}, md{};
  memberships(e_n, me);
  memberships(ed_n, md);
  double num = 0.0, den = 0.0;
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 7; ++j) {
      const double w = me[static_cast<size_t>(i)] * md[static_cast<size_t>(j)];
      num += w * table[static_cast<size_t>(7 * i + j)] / 3.0;
      den += w;
    }
  }
  return den > 0.0 ? num / den : 0.0;
}

PidController::PidController(const plant::Model& nominal, const ControllerSettings& settings,
                             bool fuzzy)
    : Controller(fuzzy ? "fuzzy_pid" : "pid", nominal, settings), fuzzy_(fuzzy) {
  if (settings_.pid_gains == PidGains::kTorque) {
    if (!nominal.fixed_base()) {
      idx_kp_wheel_ = add_parameter(
          {"kp_wheel", "N m/rad", "proportional gain, wheels", 20.0, 0.01, 1e4, true});
      idx_ki_wheel_ = add_parameter(
          {"ki_wheel", "N m/(rad s)", "integral gain, wheels", 5.0, 0.01, 1e4, true, true});
      idx_kd_wheel_ = add_parameter(
          {"kd_wheel", "N m s/rad", "derivative gain, wheels", 2.0, 0.001, 1e3, true, true});
    }
    idx_kp_arm_ =
        add_parameter({"kp_arm", "N m/rad", "proportional gain, arm", 60.0, 0.01, 1e4, true});
    idx_ki_arm_ =
        add_parameter({"ki_arm", "N m/(rad s)", "integral gain, arm", 30.0, 0.01, 1e4, true, true});
    idx_kd_arm_ =
        add_parameter({"kd_arm", "N m s/rad", "derivative gain, arm", 2.0, 0.001, 1e3, true, true});
  } else {  // per unit of nominal inertia: ct_pd's stiffness and damping, ki = 0.5/s x kp
    if (!nominal.fixed_base()) {
      idx_kp_wheel_ =
          add_parameter({"kp_wheel", "1/s^2", "stiffness, wheels", 100.0, 0.1, 1e5, true});
      idx_ki_wheel_ = add_parameter(
          {"ki_wheel", "1/s^3", "integral stiffness, wheels", 50.0, 0.1, 1e6, true, true});
      idx_kd_wheel_ =
          add_parameter({"kd_wheel", "1/s", "damping, wheels", 20.0, 0.1, 1e3, true, true});
    }
    idx_kp_arm_ = add_parameter({"kp_arm", "1/s^2", "stiffness, arm", 400.0, 0.1, 1e5, true});
    idx_ki_arm_ =
        add_parameter({"ki_arm", "1/s^3", "integral stiffness, arm", 200.0, 0.1, 1e6, true, true});
    idx_kd_arm_ = add_parameter({"kd_arm", "1/s", "damping, arm", 40.0, 0.1, 1e3, true, true});
  }
  idx_ilimit_ = add_parameter(
      {"integral_limit", "rad s", "anti-windup clamp of |integral of e|", 0.5, 1e-4, 100.0, true});
  if (fuzzy_) {
    idx_e_scale_ = add_parameter(
        {"fuzzy_e_scale", "rad", "error at which e_n saturates (NB/PB)", 0.05, 1e-5, 10.0, true});
    idx_ed_scale_ = add_parameter(
        {"fuzzy_edot_scale", "rad/s", "error rate at which it saturates", 0.5, 1e-4, 100.0, true});
    idx_rp_ =
        add_parameter({"fuzzy_kp_range", "-", "relative Kp change at PB", 0.3, 0.0, 0.95, false});
    idx_ri_ =
        add_parameter({"fuzzy_ki_range", "-", "relative Ki change at PB", 0.3, 0.0, 0.95, false});
    idx_rd_ =
        add_parameter({"fuzzy_kd_range", "-", "relative Kd change at PB", 0.3, 0.0, 0.95, false});
    const std::vector<int>* user[3] = {&settings_.fuzzy_kp_rules, &settings_.fuzzy_ki_rules,
                                       &settings_.fuzzy_kd_rules};
    for (int t = 0; t < 3; ++t) {
      if (user[t]->empty()) {
        tables_[static_cast<size_t>(t)] = default_fuzzy_table(t);
      } else {
        std::copy(user[t]->begin(), user[t]->end(), tables_[static_cast<size_t>(t)].begin());
      }
    }
  }
  add_kanayama_parameters();
}

std::unique_ptr<ControllerState> PidController::create_state(const Params&) const {
  auto st = std::make_unique<PidState>(nominal_);
  size_all(nominal_.nv(), {&st->integral, &st->kp, &st->ki, &st->kd});
  return st;
}

void PidController::control_law(ControllerState& base, const ControlInput& in,
                                plant::VecV& tau) const {
  auto& st = static_cast<PidState&>(base);
  const auto& v = st.values;
  const double T = in.period;
  const double ilim = v[static_cast<size_t>(idx_ilimit_)];
  const int nv = nominal_.nv();
  // Feedforward into tau first.
  switch (settings_.pid_feedforward) {
    case Feedforward::kNone:
      tau = st.friction_nominal;
      break;
    case Feedforward::kGravity: {
      plant::VecV zero = plant::VecV::Zero(nv);
      tau = plant::nonlinear_effects(nominal_, st.nominal_data, in.q, zero);
      tau += st.friction_nominal;
      break;
    }
    case Feedforward::kNominal:
      nominal_inverse_dynamics(st, in, st.qdd_ref, tau);
      break;
  }
  const plant::VecV& limits = nominal_.torque_limits();
  const bool per_inertia = settings_.pid_gains == PidGains::kInertia;
  const plant::MatV* M =
      per_inertia ? &plant::reduced_mass_matrix(nominal_, st.nominal_data, in.q) : nullptr;
  for (int c = 0; c < nv; ++c) {
    const bool wheel = is_wheel(c);
    const double unit = per_inertia ? (*M)(c, c) : 1.0;  // N m per (rad/s^2), or 1
    double kp = unit * v[static_cast<size_t>(wheel ? idx_kp_wheel_ : idx_kp_arm_)];
    double ki = unit * v[static_cast<size_t>(wheel ? idx_ki_wheel_ : idx_ki_arm_)];
    double kd = unit * v[static_cast<size_t>(wheel ? idx_kd_wheel_ : idx_kd_arm_)];
    const double e = st.error(c), ed = st.error_rate(c);
    if (fuzzy_) {
      const double e_n = e / v[static_cast<size_t>(idx_e_scale_)];
      const double ed_n = ed / v[static_cast<size_t>(idx_ed_scale_)];
      kp *= 1.0 + v[static_cast<size_t>(idx_rp_)] * fuzzy_inference(tables_[0], e_n, ed_n);
      ki *= 1.0 + v[static_cast<size_t>(idx_ri_)] * fuzzy_inference(tables_[1], e_n, ed_n);
      kd *= 1.0 + v[static_cast<size_t>(idx_rd_)] * fuzzy_inference(tables_[2], e_n, ed_n);
    }
    st.kp(c) = kp;
    st.ki(c) = ki;
    st.kd(c) = kd;
    const double ff = tau(c);
    const double i_new = std::clamp(st.integral(c) + T * e, -ilim, ilim);
    double u = ff + kp * e + ki * i_new + kd * ed;
    // Conditional integration: do not integrate further into saturation.
    if (std::abs(u) > limits(c) && (u > 0) == (e > 0)) {
      u = ff + kp * e + ki * st.integral(c) + kd * ed;
    } else {
      st.integral(c) = i_new;
    }
    tau(c) = u;
  }
}

// ----------------------------------------------------------------------------- ct_pd -------

CtPdController::CtPdController(const plant::Model& nominal, const ControllerSettings& settings)
    : CtPdController("ct_pd", nominal, settings) {
  add_kanayama_parameters();
}

CtPdController::CtPdController(std::string type, const plant::Model& nominal,
                               const ControllerSettings& settings)
    : Controller(std::move(type), nominal, settings) {
  if (!nominal.fixed_base()) {
    idx_kp_wheel_ =
        add_parameter({"kp_wheel", "1/s^2", "stiffness, wheels", 100.0, 0.1, 1e5, true});
    idx_kd_wheel_ = add_parameter({"kd_wheel", "1/s", "damping, wheels", 20.0, 0.1, 1e3, true});
  }
  idx_kp_arm_ = add_parameter({"kp_arm", "1/s^2", "stiffness, arm", 400.0, 0.1, 1e5, true});
  idx_kd_arm_ = add_parameter({"kd_arm", "1/s", "damping, arm", 40.0, 0.1, 1e3, true});
}

void CtPdController::pd_acceleration(const ControllerState& st, plant::VecV& a) const {
  const auto& v = st.values;
  for (int c = 0; c < nominal_.nv(); ++c) {
    const bool wheel = is_wheel(c);
    const double kp = v[static_cast<size_t>(wheel ? idx_kp_wheel_ : idx_kp_arm_)];
    const double kd = v[static_cast<size_t>(wheel ? idx_kd_wheel_ : idx_kd_arm_)];
    a(c) = st.qdd_ref(c) + kp * st.error(c) + kd * st.error_rate(c);
  }
}

std::unique_ptr<ControllerState> CtPdController::create_state(const Params&) const {
  return std::make_unique<ControllerState>(nominal_);
}

void CtPdController::control_law(ControllerState& st, const ControlInput& in,
                                 plant::VecV& tau) const {
  plant::VecV& a = st.sliding;  // scratch (ct_pd has no sliding variable), zeroed after use
  pd_acceleration(st, a);
  nominal_inverse_dynamics(st, in, a, tau);
  a.setZero();
}

// ----------------------------------------------------------------------------- ndobc -------

NdobController::NdobController(const plant::Model& nominal, const ControllerSettings& settings)
    : CtPdController("ndobc", nominal, settings) {
  idx_omega_obs_ = add_parameter(
      {"omega_obs", "1/s", "disturbance-observer bandwidth", 50.0, 0.1, 1000.0, true});
  add_kanayama_parameters();
}

std::unique_ptr<ControllerState> NdobController::create_state(const Params&) const {
  auto st = std::make_unique<NdobState>(nominal_);
  const int nv = nominal_.nv();
  size_all(nv, {&st->accel, &st->z, &st->c_gain, &st->rhs, &st->tau_sat});
  return st;
}

void NdobController::control_law(ControllerState& base, const ControlInput& in,
                                 plant::VecV& tau) const {
  auto& st = static_cast<NdobState&>(base);
  const int nv = nominal_.nv();
  const plant::MatV& M = plant::reduced_mass_matrix(nominal_, st.nominal_data, in.q);
  if (!st.initialised) {
    const double w = st.values[static_cast<size_t>(idx_omega_obs_)];
    for (int c = 0; c < nv; ++c) st.c_gain(c) = w * M(c, c);
    st.z = -st.c_gain.cwiseProduct(in.eta);  // d_hat(0) = 0
    st.initialised = true;
  }
  plant::VecV& d_hat = st.compensation;
  d_hat = st.z + st.c_gain.cwiseProduct(in.eta);
  pd_acceleration(st, st.accel);
  const plant::VecV& h = plant::nonlinear_effects(nominal_, st.nominal_data, in.q, in.eta);
  tau.noalias() = M * st.accel;
  tau += h;
  tau += st.friction_nominal;
  tau -= d_hat;
  // Observer update (explicit Euler): z += T C Mbar^-1 (h + friction - sat(tau) - d_hat).
  plant::saturate(nominal_, tau, st.tau_sat);
  st.rhs = h + st.friction_nominal - st.tau_sat - d_hat;
  st.llt.compute(M);
  st.llt.solveInPlace(st.rhs);
  st.z += in.period * st.c_gain.cwiseProduct(st.rhs);
}

// ------------------------------------------------------------------------ none/constant ----

ConstantController::ConstantController(const plant::Model& nominal,
                                       const ControllerSettings& settings, bool zero)
    : Controller(zero ? "none" : "constant", nominal, settings) {
  torque_ = plant::VecV::Zero(nominal.nv());
  if (!zero && !settings_.constant_torque.empty()) {
    if (static_cast<int>(settings_.constant_torque.size()) != nominal.nv()) {
      throw std::invalid_argument("controller \"constant\": settings.constant_torque: expected " +
                                  std::to_string(nominal.nv()) + ", got " +
                                  std::to_string(settings_.constant_torque.size()));
    }
    for (int c = 0; c < nominal.nv(); ++c) torque_(c) = settings_.constant_torque[c];
  }
}

std::unique_ptr<ControllerState> ConstantController::create_state(const Params&) const {
  return std::make_unique<ControllerState>(nominal_);
}

void ConstantController::control_law(ControllerState&, const ControlInput&,
                                     plant::VecV& tau) const {
  tau = torque_;
}

}  // namespace controllers
