// FOSMC: alpha = 1 reproduces the independent integer-order SMC to machine precision; the
// fractional surface and reaching terms match their closed forms; parameter descriptions of
// every controller type are consistent.
#include "controllers/fosmc.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "controllers/baselines.hpp"
#include "controllers/controller.hpp"
#include "plant/dynamics.hpp"
#include "plant/integrator.hpp"
#include "plant/kinematics.hpp"

namespace {

using namespace controllers;

constexpr double kMachineRelTol = 1e-12;  // alpha = 1 FOSMC vs SMC torques
constexpr double kClosedFormRelTol =
    5e-3;  // GL (first order, h = 1e-3) vs closed form at t = 0.5 s

void set(const Controller& c, Params& p, const std::string& name, double v) {
  const int i = c.parameter_index(name);
  ASSERT_GE(i, 0) << name;
  p.values[static_cast<size_t>(i)] = v;
}

// Drives the nominal default plant with `driver` from an offset arm pose and compares the torque
// of `other` (same inputs, own state) at every control step.
double max_relative_difference(const Controller& driver, const Params& pd, const Controller& other,
                               const Params& po, int steps) {
  const plant::Model& m = driver.nominal_model();
  plant::Data data(m);
  plant::State x = plant::zero_state(m);
  x.q(5) = 0.3;
  x.q(6) = 0.5;
  x.q(7) = -0.4;
  auto sa = driver.make_state(pd);
  auto sb = other.make_state(po);
  ControlInput in = ControlInput::zeros(m);
  plant::BaseReference base;
  base.speed = 0.5;
  plant::VecV ta, tb;
  double worst = 0.0;
  for (int k = 0; k < steps; ++k) {
    const double t = k * 1e-3;
    in.t = t;
    in.q = x.q;
    in.eta = x.eta;
    in.base = base.sample(t);
    for (int j = 0; j < 3; ++j) {
      in.q_ref(2 + j) = 0.4 + 0.1 * std::sin(2.0 * t + j);
      in.qd_ref(2 + j) = 0.2 * std::cos(2.0 * t + j);
      in.qdd_ref(2 + j) = -0.4 * std::sin(2.0 * t + j);
    }
    driver.compute(*sa, in, ta);
    other.compute(*sb, in, tb);
    for (int c = 0; c < m.nv(); ++c) {
      worst = std::max(worst, std::abs(ta(c) - tb(c)) / std::max(1.0, std::abs(ta(c))));
    }
    plant::step(m, data, plant::Integrator::kRk4, 1e-3, x, ta);
  }
  return worst;
}

TEST(FosmcTest, AlphaOneEqualsIntegerSmcOverClosedLoop) {
  const plant::Model m(plant::default_description());
  for (auto method : {FractionalSettings::GrunwaldLetnikov, FractionalSettings::Oustaloup,
                      FractionalSettings::SumOfExponentials}) {
    for (auto sw : {SwitchingFunction::kSign, SwitchingFunction::kSat, SwitchingFunction::kTanh}) {
      ControllerSettings cs;
      cs.fractional.method = method;
      cs.switching = sw;
      cs.integral_action = false;  // the SMC has none
      const auto fosmc = make_controller("fosmc", m, cs);
      const auto smc = make_controller("smc", m, cs);
      Params pf = fosmc->default_params(), ps = smc->default_params();
      set(*fosmc, pf, "alpha", 1.0);
      for (const auto& info : smc->parameters()) {
        set(*fosmc, pf, info.name, ps.values[static_cast<size_t>(smc->parameter_index(info.name))]);
      }
      EXPECT_LE(max_relative_difference(*fosmc, pf, *smc, ps, 1500), kMachineRelTol)
          << "method " << method << " switching " << to_string(sw);
    }
  }
}

// Fixed arm, constant error e0 and zero velocities: D^alpha e = 0, s = lambda I^(1-alpha) e0
// = lambda e0 t^(1-alpha) / Gamma(2-alpha); with sgn switching and s > 0 the reaching term is
// RL D^(1-alpha) k = k t^(alpha-1) / Gamma(alpha).
TEST(FosmcTest, FractionalTermsMatchClosedForms) {
  const plant::Model m(plant::fixed_arm_description());
  ControllerSettings cs;
  cs.fractional.memory_length = 0;  // full memory
  cs.switching = SwitchingFunction::kSign;
  cs.integral_action = false;
  const auto c = make_controller("fosmc", m, cs);
  Params p = c->default_params();
  const double alpha = 0.6, lambda = 3.0, k = 7.0, e0 = 0.2;
  set(*c, p, "alpha", alpha);
  set(*c, p, "lambda_arm", lambda);
  set(*c, p, "k_arm", k);
  auto st = c->make_state(p);
  ControlInput in = ControlInput::zeros(m);
  in.q_ref = plant::VecV::Constant(m.nv(), e0);
  plant::VecV tau;
  const int steps = 501;
  for (int i = 0; i < steps; ++i) {
    in.t = i * 1e-3;
    c->compute(*st, in, tau);
  }
  const double t = (steps - 1) * 1e-3;
  const auto& fs = static_cast<const FosmcState&>(*st);
  const double s_exact = lambda * e0 * std::pow(t, 1 - alpha) / std::tgamma(2 - alpha);
  const double r_exact = k * std::pow(t, alpha - 1) / std::tgamma(alpha);
  EXPECT_NEAR(fs.sliding(0), s_exact, kClosedFormRelTol * s_exact);
  EXPECT_DOUBLE_EQ(fs.channels[0].caputo_e_value, 0.0);
  EXPECT_NEAR(fs.channels[0].reaching_value, r_exact, kClosedFormRelTol * r_exact);
  // tau = Mbar a + h + friction with a = reaching term (qdd_ref = 0, D^alpha e = 0).
  plant::Data d(m);
  plant::VecV a = plant::VecV::Constant(m.nv(), 0.0);
  for (int j = 0; j < m.nv(); ++j) a(j) = fs.channels[static_cast<size_t>(j)].reaching_value;
  plant::VecV expect = plant::inverse_dynamics(m, d, in.q, in.eta, a);
  EXPECT_NEAR((tau - expect).norm(), 0.0, 1e-9 * expect.norm());
}

// Fixed arm holding a pose against a constant torque disturbance d (an unmodelled payload's
// gravity) larger than the switching action can supply on the distal joints (Mbar_cc k < d):
// without the integral action the error settles at a non-zero value for every alpha (the
// reaching law saturates); with it the error goes to zero for every alpha, alpha = 1 included.
// Steady state: integral_s = d / (Mbar_cc ki) makes the integral term cancel d exactly.
// No Coulomb friction: with it, any integral action hunts around the stiction band (a limit
// cycle of its own, not what this test is about).
// Returns the largest joint error over [T - 1 s, T].
double steady_hold_error(double alpha, bool integral_action, double T) {
  plant::ModelDescription desc = plant::fixed_arm_description();
  for (auto& link : desc.links) link.friction.coulomb = 0.0;
  const plant::Model m(desc);
  ControllerSettings cs;
  cs.integral_action = integral_action;
  const auto c = make_controller("fosmc", m, cs);
  Params p = c->default_params();
  p.values[static_cast<size_t>(c->parameter_index("alpha"))] = alpha;
  // Linear reaching gain k / phi = 20 1/s and ki = 100 1/s^2: sigma = integral of s obeys
  // sigma'' + 20 sigma' + 100 sigma = 0 near s = 0 (critically damped).
  p.values[static_cast<size_t>(c->parameter_index("k_arm"))] = 20.0;
  p.values[static_cast<size_t>(c->parameter_index("phi"))] = 1.0;
  if (integral_action) p.values[static_cast<size_t>(c->parameter_index("ki_arm"))] = 100.0;
  auto st = c->make_state(p);
  plant::Data data(m);
  plant::State x = plant::zero_state(m);
  const plant::VecV q_hold = (plant::VecV(3) << 0.3, 0.5, -0.4).finished();
  const plant::VecV d = (plant::VecV(3) << 1.5, 1.0, 0.4).finished();  // N m
  x.q = q_hold;
  ControlInput in = ControlInput::zeros(m);
  in.q_ref = q_hold;
  plant::VecV tau;
  const int steps = static_cast<int>(std::lround(T / 1e-3));
  double worst_tail = 0.0;
  for (int k = 0; k < steps; ++k) {
    in.t = k * 1e-3;
    in.q = x.q;
    in.eta = x.eta;
    c->compute(*st, in, tau);
    if (k >= steps - 1000) worst_tail = std::max(worst_tail, (x.q - q_hold).cwiseAbs().maxCoeff());
    plant::VecV applied = tau + d;
    plant::step(m, data, plant::Integrator::kRk4, 1e-3, x, applied);
  }
  return worst_tail;
}

TEST(FosmcTest, IntegralActionRemovesTheSteadyErrorOfAConstantDisturbance) {
  // alpha = 1: exponential convergence.
  EXPECT_GT(steady_hold_error(1.0, false, 10.0), 1e-2);
  EXPECT_LT(steady_hold_error(1.0, true, 10.0), 1e-6);
  // alpha < 1: on s = 0 the error obeys D^(2-alpha) e = -lambda e, whose Mittag-Leffler decay
  // is algebraic: the error still tends to zero (it falls by at least 40 % from 10 s to 20 s),
  // while without the integral action it does not.
  for (double alpha : {0.6, 0.8}) {
    const double at10 = steady_hold_error(alpha, true, 10.0);
    const double at20 = steady_hold_error(alpha, true, 20.0);
    EXPECT_LT(at10, 2e-2) << "alpha " << alpha;
    EXPECT_LT(at20, 0.6 * at10) << "alpha " << alpha;
    EXPECT_GT(steady_hold_error(alpha, false, 10.0), 1e-2) << "alpha " << alpha;
    EXPECT_GT(steady_hold_error(alpha, false, 20.0), 1e-2) << "alpha " << alpha;
  }
}

TEST(FosmcTest, EveryControllerDescribesItsParametersConsistently) {
  for (const plant::Model& m :
       {plant::Model(plant::default_description()), plant::Model(plant::fixed_arm_description())}) {
    for (const auto& type : controller_types()) {
      const auto c = make_controller(type, m);
      std::set<std::string> names;
      for (const auto& info : c->parameters()) {
        EXPECT_TRUE(names.insert(info.name).second) << type << " duplicates " << info.name;
        EXPECT_LE(info.lower, info.default_value) << type << "." << info.name;
        EXPECT_LE(info.default_value, info.upper) << type << "." << info.name;
        if (info.log_scale) {
          EXPECT_GT(info.lower, 0.0) << type << "." << info.name;
        }
        EXPECT_FALSE(info.unit.empty()) << type << "." << info.name;
      }
      const bool mobile = !m.fixed_base();
      // Every mobile controller closes the Kanayama outer loop, except the predictive ones,
      // whose MPC replaces it (predictive.hpp).
      const bool own_outer_loop = type == "mpc_smc" || type == "aukf_nmpc";
      EXPECT_EQ(c->parameter_index("k_th") >= 0,
                mobile && type != "none" && type != "constant" && !own_outer_loop)
          << type;
      std::string why;
      EXPECT_TRUE(c->IsValid(c->default_params(), &why)) << type << ": " << why;
    }
  }
}

TEST(FosmcTest, RejectsInvalidParamsNamingTheField) {
  const plant::Model m(plant::default_description());
  ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto c = make_controller("fosmc", m, cs);
  Params p = c->default_params();
  std::string why;
  p.values.pop_back();
  EXPECT_FALSE(c->IsValid(p, &why));
  EXPECT_NE(why.find("expected"), std::string::npos) << why;
  p = c->default_params();
  set(*c, p, "alpha", 1.2);
  EXPECT_FALSE(c->IsValid(p, &why));
  EXPECT_NE(why.find("alpha"), std::string::npos) << why;
  p = c->default_params();
  p.rbf.resize(2);
  EXPECT_FALSE(c->IsValid(p, &why));
  EXPECT_NE(why.find("rbf"), std::string::npos) << why;
  EXPECT_THROW(c->make_state(p), std::invalid_argument);
  EXPECT_THROW(make_controller("lqr", m), std::invalid_argument);
}

TEST(FosmcTest, GainsAcceptAnyPositiveValueOrdersAndFractionsOnlyTheirRange) {
  // The controllers' bounds are a default search box for gains: a log-scaled gain beyond it
  // (k_arm 5000, box [0.01, 1000]) and a PID derivative gain beyond it (kd_arm 5000, box
  // [0.001, 1000], log scale, 0 accepted) are valid; 0 for a log-scaled gain, a fractional
  // order above 1 and a fuzzy range at 1 are not.
  const plant::Model m(plant::default_description());
  const auto fosmc = make_controller("fosmc", m);
  const auto fuzzy = make_controller("fuzzy_pid", m);
  std::string why;
  Params p = fosmc->default_params();
  set(*fosmc, p, "k_arm", 5000.0);
  EXPECT_TRUE(fosmc->IsValid(p, &why)) << why;
  set(*fosmc, p, "k_arm", 0.0);
  EXPECT_FALSE(fosmc->IsValid(p, &why));
  EXPECT_NE(why.find("(0, inf)"), std::string::npos) << why;
  p = fosmc->default_params();
  set(*fosmc, p, "alpha", 1.01);
  EXPECT_FALSE(fosmc->IsValid(p, &why));
  p = fuzzy->default_params();
  set(*fuzzy, p, "kd_arm", 5000.0);
  EXPECT_TRUE(fuzzy->IsValid(p, &why)) << why;
  set(*fuzzy, p, "kd_arm", -1.0);
  EXPECT_FALSE(fuzzy->IsValid(p, &why));
  EXPECT_NE(why.find("[0, inf)"), std::string::npos) << why;
  p = fuzzy->default_params();
  set(*fuzzy, p, "fuzzy_kp_range", 1.0);
  EXPECT_FALSE(fuzzy->IsValid(p, &why));
}

TEST(FosmcTest, RbfWeightsAdaptAndPreFittedWeightsAreUsed) {
  const plant::Model m(plant::fixed_arm_description());
  ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto c = make_controller("fosmc", m, cs);
  const auto& fc = static_cast<const FosmcController&>(*c);
  Params p = c->default_params();
  // Pre-fitted weights: a constant output of 1 unit for s = 0 on channel 0.
  RbfParams net = fc.default_rbf_params();
  net.initial_weights.setZero();
  net.initial_weights(2) = 1.0;  // the centre at 0
  p.rbf.assign(static_cast<size_t>(m.nv()), fc.default_rbf_params());
  p.rbf[0] = net;
  auto st = c->make_state(p);
  ControlInput in = ControlInput::zeros(m);
  plant::VecV tau;
  c->compute(*st, in, tau);  // e = 0, s = 0: h(0) at the middle node is 1
  EXPECT_NEAR(st->compensation(0), st->rbf_output_scale(0) * 1.0, 1e-12);
  EXPECT_EQ(st->compensation(1), 0.0);
  // A positive sliding variable raises the weights (W_dot = gamma h s).
  in.q_ref = plant::VecV::Constant(m.nv(), 0.01);
  for (int i = 0; i < 10; ++i) c->compute(*st, in, tau);
  EXPECT_GT(static_cast<const FosmcState&>(*st).channels[1].rbf.weights.sum(), 0.0);
}

// A persistent error drives the weights against the projection: their norm stops at
// weight_norm_bound, and the compensation never exceeds RbfOptions::max_compensation on any
// channel at any step (Cauchy-Schwarz with h_j <= 1).
TEST(FosmcTest, RbfProjectionBindsAndBoundsTheCompensation) {
  const plant::Model m(plant::fixed_arm_description());
  ControllerSettings cs;
  cs.rbf.enabled = true;
  const auto c = make_controller("fosmc", m, cs);
  auto st = c->make_state(c->default_params());
  const auto& fs = static_cast<const FosmcState&>(*st);
  ControlInput in = ControlInput::zeros(m);
  in.q_ref = plant::VecV::Constant(m.nv(), 0.05);  // e = 0.05 rad held (open loop)
  plant::Data data(m);
  plant::VecV tau;
  double largest_norm = 0.0, worst_ratio = 0.0;
  for (int k = 0; k < 20000; ++k) {
    in.t = k * 1e-3;
    c->compute(*st, in, tau);
    const plant::MatV& M = plant::reduced_mass_matrix(m, data, in.q);
    for (int j = 0; j < m.nv(); ++j) {
      const auto& ch = fs.channels[static_cast<size_t>(j)];
      largest_norm = std::max(largest_norm, ch.rbf.weights.norm());
      worst_ratio =
          std::max(worst_ratio, std::abs(st->compensation(j)) / cs.rbf.max_compensation(M(j, j)));
    }
  }
  EXPECT_NEAR(largest_norm, cs.rbf.weight_norm_bound, 1e-12);
  EXPECT_LE(worst_ratio, 1.0);
  EXPECT_GT(worst_ratio, 0.2);  // the bound is the scale the compensation reaches
}

TEST(FosmcTest, BaseAccelerationLimitsFollowTheWheelTorqueLimits) {
  // Independent check through the plant's forward dynamics: both wheels at +limit with the arm
  // torques that hold it (zero arm acceleration) from rest give the forward acceleration;
  // opposite wheel torques give the yaw acceleration.
  const plant::Model m(plant::default_description());
  const Eigen::Vector2d lim = base_acceleration_limits(m);
  plant::Data data(m);
  const plant::VecQ q = plant::VecQ::Zero(m.nq());
  const plant::VecV eta = plant::VecV::Zero(m.nv()), ext = plant::VecV::Zero(m.nv());
  const plant::MatV M = plant::reduced_mass_matrix(m, data, q);
  const plant::VecV h = plant::nonlinear_effects(m, data, q, eta);
  const double t = m.torque_limits()(0);
  for (int sign : {1, -1}) {
    const Eigen::Vector2d tw(t, sign * t);
    const Eigen::Vector2d wdd = M.topLeftCorner(2, 2).ldlt().solve(tw - h.head(2));
    plant::VecV tau = h;  // arm torques: hold the arm with the wheels accelerating
    tau.head(2) = tw;
    tau.tail(m.nv() - 2) += M.bottomLeftCorner(m.nv() - 2, 2) * wdd;
    const plant::VecV eta_dot = plant::forward_dynamics(m, data, q, eta, tau, ext);
    EXPECT_LT(eta_dot.tail(m.nv() - 2).norm(), 1e-9);
    const Eigen::Vector2d twist = plant::base_twist(m, eta_dot(0), eta_dot(1));
    if (sign > 0) {
      EXPECT_NEAR(twist(0), lim(0), 1e-9 * lim(0));
    } else {
      EXPECT_NEAR(std::abs(twist(1)), lim(1), 1e-9 * lim(1));
    }
  }
}

}  // namespace
