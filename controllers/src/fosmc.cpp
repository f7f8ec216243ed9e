#include "controllers/fosmc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "plant/dynamics.hpp"

namespace controllers {

// Integral term of the reaching law (fosmc.hpp, "Integral action"): z_c <- z_c + T s_c,
// returns ki z_c with z_c clamped so that |Mbar_nom,cc ki z_c| <= the channel's torque limit.
double FosmcController::integral_reaching(FosmcChannel& ch, double s, double ki, double inertia,
                                          double torque_limit) const {
  ch.integral_s += settings_.control_period * s;
  if (torque_limit < std::numeric_limits<double>::infinity()) {
    const double bound = torque_limit / (inertia * ki);
    ch.integral_s = std::clamp(ch.integral_s, -bound, bound);
  }
  return ki * ch.integral_s;
}

FosmcController::FosmcController(const plant::Model& nominal, const ControllerSettings& settings)
    : Controller("fosmc", nominal, settings) {
  idx_alpha_ = add_parameter(
      {"alpha", "-", "fractional order of the surface and reaching law", 0.8, 0.1, 1.0, false});
  if (!nominal.fixed_base()) {
    idx_lambda_wheel_ =
        add_parameter({"lambda_wheel", "1/s^(2-alpha)",
                       "sliding-surface gain of the wheel channels", 10.0, 0.1, 500.0, true});
    idx_k_wheel_ =
        add_parameter({"k_wheel", "rad/s^(1+alpha)", "switching gain of the wheel channels", 10.0,
                       0.01, 1000.0, true});
  }
  idx_lambda_arm_ =
      add_parameter({"lambda_arm", "1/s^(2-alpha)", "sliding-surface gain of the arm joints", 5.0,
                     0.1, 500.0, true});
  idx_k_arm_ = add_parameter(
      {"k_arm", "rad/s^(1+alpha)", "switching gain of the arm joints", 50.0, 0.01, 1000.0, true});
  idx_phi_ = add_parameter(
      {"phi", "rad/s", "boundary-layer width of sat/tanh switching", 1.0, 1e-4, 100.0, true});
  // Integral action on the arm joints only: the wheel channels follow the rate reference of
  // the outer loop, whose pose feedback already integrates them (fosmc.hpp).
  if (settings.integral_action) {
    idx_ki_arm_ = add_parameter({"ki_arm", "1/s^2", "integral gain of the reaching law, arm joints",
                                 1000.0, 0.01, 1e5, true});
  }
  add_kanayama_parameters();
}

RbfSettings FosmcController::rbf_settings() const {
  RbfSettings r;
  r.inputs = settings_.rbf.input == RbfInput::kSlidingVariable ? 1 : 2;
  r.hidden = settings_.rbf.hidden;
  r.gamma = settings_.rbf.learning_rate / settings_.control_period;
  r.leakage = settings_.rbf.leakage;
  r.weight_norm_bound = settings_.rbf.weight_norm_bound;
  return r;
}

RbfParams FosmcController::default_rbf_params() const {
  const RbfSettings r = rbf_settings();
  return RbfParams::uniform(r.inputs, r.hidden, -settings_.rbf.centre_span,
                            settings_.rbf.centre_span, settings_.rbf.width);
}

bool FosmcController::check_params(const Params& p, std::string* why) const {
  const double alpha = p.values[static_cast<size_t>(idx_alpha_)];
  if (settings_.surface == SlidingSurface::kSeed &&
      settings_.fractional.method != FractionalSettings::GrunwaldLetnikov && alpha >= 1.0) {
    if (why) {
      *why = settings_.fractional.method == FractionalSettings::Oustaloup
                 ? "params.alpha = 1: the seed surface with Oustaloup needs alpha < 1"
                 : "params.alpha = 1: the seed surface with SumOfExponentials needs alpha < 1";
    }
    return false;
  }
  if (!settings_.rbf.enabled) return true;
  if (!p.rbf.empty() && p.rbf.size() != static_cast<size_t>(num_channels())) {
    if (why) {
      *why = "params.rbf: expected 0 or " + std::to_string(num_channels()) + " networks, got " +
             std::to_string(p.rbf.size());
    }
    return false;
  }
  const RbfSettings r = rbf_settings();
  for (size_t c = 0; c < p.rbf.size(); ++c) {
    std::string w;
    if (!p.rbf[c].IsValid(r, &w)) {
      if (why) *why = "params.rbf/" + std::to_string(c) + ": " + w;
      return false;
    }
  }
  return true;
}

std::unique_ptr<ControllerState> FosmcController::create_state(const Params& p) const {
  const double alpha = p.values[static_cast<size_t>(idx_alpha_)];
  auto st = std::make_unique<FosmcState>(nominal_);
  // Every channel shares alpha, so the operators of all channels have two distinct orders:
  // alpha - 1 (D^(alpha-1) e, and Caputo D^alpha e = I^(1-alpha) e_dot) and 1 - alpha (the
  // reaching law). Build each once and copy it into the channels.
  FractionalSettings integral = settings_.fractional, reach = settings_.fractional;
  integral.alpha = alpha - 1.0;  // fractional integral of order 1 - alpha
  integral.caputo = false;
  reach.alpha = 1.0 - alpha;  // Riemann-Liouville derivative of k switch(s)
  reach.caputo = false;
  const FractionalOperator integral_op(integral), reach_op(reach);
  std::optional<FractionalOperator> rl_e_rate_op;
  if (settings_.surface == SlidingSurface::kSeed) {
    FractionalSettings d = settings_.fractional;
    d.alpha = alpha;
    d.caputo = false;
    rl_e_rate_op.emplace(d);
  }
  const int nv = nominal_.nv();
  st->channels.reserve(static_cast<size_t>(nv));
  const RbfParams defaults = settings_.rbf.enabled ? default_rbf_params() : RbfParams{};
  for (int c = 0; c < nv; ++c) {
    st->channels.emplace_back(integral_op, integral_op, reach_op);
    FosmcChannel& ch = st->channels.back();
    ch.rl_e_rate = rl_e_rate_op;
    if (settings_.rbf.enabled) {
      ch.rbf_params = p.rbf.empty() ? defaults : p.rbf[static_cast<size_t>(c)];
      ch.rbf = RbfState(ch.rbf_params);
    }
  }
  st->accel = plant::VecV::Zero(nv);
  st->tau_eq = plant::VecV::Zero(nv);
  st->rbf_input_dim = settings_.rbf.enabled ? rbf_settings().inputs : 0;
  return st;
}

void FosmcController::control_law(ControllerState& base, const ControlInput& in,
                                  plant::VecV& tau) const {
  auto& st = static_cast<FosmcState&>(base);
  const auto& v = st.values;
  const double phi = v[static_cast<size_t>(idx_phi_)];
  const int nv = nominal_.nv();
  const bool rbf = settings_.rbf.enabled;
  const RbfOptions& ro = settings_.rbf;
  const RbfSettings rs = rbf ? rbf_settings() : RbfSettings{};
  const bool seed = settings_.surface == SlidingSurface::kSeed;
  // Mbar_nom is needed for the gain scaling before the equivalent control: compute it once.
  const plant::MatV& M = plant::reduced_mass_matrix(nominal_, st.nominal_data, in.q);
  for (int c = 0; c < nv; ++c) {
    FosmcChannel& ch = st.channels[static_cast<size_t>(c)];
    const bool wheel = is_wheel(c);
    const double lambda = v[static_cast<size_t>(wheel ? idx_lambda_wheel_ : idx_lambda_arm_)];
    const double k = v[static_cast<size_t>(wheel ? idx_k_wheel_ : idx_k_arm_)];
    const double e = st.error(c), e_dot = st.error_rate(c);
    // Caputo D^alpha e = I^(1-alpha) e_dot (seed eq. 1, n = 1).
    ch.caputo_e_value = ch.caputo_e.step(e_dot);
    double s, surface_rate;  // s and the lambda-term of s_dot
    if (seed) {
      s = e_dot + lambda * ch.caputo_e_value;
      surface_rate = lambda * ch.rl_e_rate->step(e_dot);
    } else {
      s = e_dot + lambda * ch.integral_e.step(e);
      surface_rate = lambda * ch.caputo_e_value;
    }
    st.sliding(c) = s;
    double f_hat = 0.0, k_eff = k;
    if (rbf) {
      st.rbf_output_scale(c) = M(c, c) * ro.output_scale;
      if (ro.input == RbfInput::kSlidingVariable) {
        st.rbf_input(0, c) = s / ro.input_scale;
        f_hat = st.rbf_output_scale(c) * output(ch.rbf_params, ch.rbf, st.rbf_input(0, c));
      } else {
        st.rbf_input(0, c) = e / ro.input_scale;
        st.rbf_input(1, c) = e_dot / ro.input_scale;
        const Eigen::Vector2d x = st.rbf_input.col(c);
        f_hat = st.rbf_output_scale(c) * output(ch.rbf_params, ch.rbf, x);
      }
      adapt(rs, ch.rbf, s / ro.input_scale, settings_.control_period);
      if (ro.scales_switching_gain) {
        k_eff = k + std::abs(f_hat) / M(c, c);
        f_hat = 0.0;
      }
    }
    st.compensation(c) = f_hat;
    // Fractional reaching law (seed eq. 3): s_dot = -RL D^(1-alpha)(k switch(s)).
    ch.reaching_value = ch.reaching.step(k_eff * switching(settings_.switching, s, phi));
    st.accel(c) = st.qdd_ref(c) + surface_rate + ch.reaching_value;
    if (settings_.integral_action && !wheel) {
      const double ki = v[static_cast<size_t>(idx_ki_arm_)];
      st.accel(c) += integral_reaching(ch, s, ki, M(c, c), nominal_.torque_limits()(c));
    }
  }
  // Mbar_nom a + h_nom in one Newton-Euler pass (no separate h and no dense M a product).
  tau = plant::inverse_dynamics(nominal_, st.nominal_data, in.q, in.eta, st.accel);
  tau += st.friction_nominal;
  if (rbf) tau += st.compensation;
}

}  // namespace controllers
