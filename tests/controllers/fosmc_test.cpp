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

}  // namespace
