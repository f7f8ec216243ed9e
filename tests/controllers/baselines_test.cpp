// Baselines: neutral fuzzy table = PID exactly, fuzzy inference closed forms, NDOBC estimate
// of a constant disturbance, PID anti-windup, Kanayama outer loop.
#include "controllers/baselines.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "controllers/controller.hpp"
#include "controllers/gain_file.hpp"
#include "controllers/kanayama.hpp"
#include "plant/dynamics.hpp"
#include "plant/integrator.hpp"

namespace {

using namespace controllers;

constexpr double kObserverRelTol = 0.01;  // NDOBC: |d_hat - d| <= 1 % |d| after 2 s
constexpr double kExact = 0.0;

// Constant generalised torque on the plant.
struct ConstantTorque {
  plant::VecV d;
  void operator()(double, const plant::VecQ&, const plant::VecV&, plant::VecV& Q) const { Q = d; }
};

template <typename External>
void closed_loop(const Controller& driver, ControllerState& sa, const Controller* other,
                 ControllerState* sb, int steps, const External& ext, double* worst) {
  const plant::Model& m = driver.nominal_model();
  plant::Data data(m);
  plant::State x = plant::zero_state(m);
  x.q(5) = 0.3;
  x.q(6) = 0.6;
  x.q(7) = -0.5;
  ControlInput in = ControlInput::zeros(m);
  plant::BaseReference base;
  base.speed = 0.5;
  plant::VecV ta, tb;
  for (int k = 0; k < steps; ++k) {
    const double t = k * 1e-3;
    in.t = t;
    in.q = x.q;
    in.eta = x.eta;
    in.base = base.sample(t);
    for (int j = 0; j < 3; ++j) in.q_ref(2 + j) = 0.35 + 0.2 * j;
    driver.compute(sa, in, ta);
    if (other) {
      other->compute(*sb, in, tb);
      *worst = std::max(*worst, (ta - tb).cwiseAbs().maxCoeff());
    }
    plant::step(m, data, plant::Integrator::kRk4, 1e-3, x, ta, ext);
  }
}

TEST(BaselinesTest, NeutralFuzzyTableEqualsPidExactly) {
  const plant::Model m(plant::default_description());
  ControllerSettings cs;
  cs.fuzzy_kp_rules = cs.fuzzy_ki_rules = cs.fuzzy_kd_rules = std::vector<int>(49, 0);
  const auto pid = make_controller("pid", m, cs);
  const auto fuzzy = make_controller("fuzzy_pid", m, cs);
  Params pp = pid->default_params(), pf = fuzzy->default_params();
  for (const auto& info : pid->parameters()) {
    pf.values[static_cast<size_t>(fuzzy->parameter_index(info.name))] =
        pp.values[static_cast<size_t>(pid->parameter_index(info.name))];
  }
  auto sp = pid->make_state(pp), sf = fuzzy->make_state(pf);
  double worst = 0.0;
  closed_loop(*pid, *sp, fuzzy.get(), sf.get(), 1500, plant::NoExternalForces{}, &worst);
  EXPECT_EQ(worst, kExact);

  // The default tables do change the command.
  const auto fuzzy_default = make_controller("fuzzy_pid", m);
  auto sp2 = pid->make_state(pp), sd = fuzzy_default->make_state(fuzzy_default->default_params());
  worst = 0.0;
  closed_loop(*pid, *sp2, fuzzy_default.get(), sd.get(), 200, plant::NoExternalForces{}, &worst);
  EXPECT_GT(worst, 1e-6);
}

TEST(BaselinesTest, FuzzyInferenceMatchesTableAtCentresAndBetween) {
  const FuzzyTable& kp = default_fuzzy_table(0);
  const FuzzyTable& kd = default_fuzzy_table(2);
  EXPECT_DOUBLE_EQ(fuzzy_inference(kp, -1.0, -1.0), 1.0);  // NB, NB -> PB
  EXPECT_DOUBLE_EQ(fuzzy_inference(kp, -7.0, -3.0), 1.0);  // saturated inputs
  EXPECT_DOUBLE_EQ(fuzzy_inference(kp, 0.0, 0.0), 0.0);    // ZO, ZO -> ZO
  EXPECT_DOUBLE_EQ(fuzzy_inference(kp, 1.0, 1.0), -1.0);   // PB, PB -> NB
  // Halfway between NB and NM of e_dot on row NB of dKd: (PS + NS) / 2 = 0.
  EXPECT_NEAR(fuzzy_inference(kd, -1.0, -5.0 / 6.0), 0.0, 1e-15);
  // Halfway between ZO and PS of e on column ZO of dKp: (ZO + NS) / 2 = -1/6.
  EXPECT_NEAR(fuzzy_inference(kp, 1.0 / 6.0, 0.0), -1.0 / 6.0, 1e-15);
  EXPECT_THROW(default_fuzzy_table(3), std::invalid_argument);
}

TEST(BaselinesTest, NdobcEstimatesConstantDisturbanceWithinOnePercent) {
  const plant::Model m(plant::default_description());
  const auto c = make_controller("ndobc", m);
  auto st = c->make_state(c->default_params());
  ConstantTorque ext{plant::VecV::Zero(m.nv())};
  ext.d << 0.8, -0.5, 1.5, -0.7, 0.3;
  closed_loop(*c, *st, nullptr, nullptr, 2000, ext, nullptr);
  for (int i = 0; i < m.nv(); ++i) {
    EXPECT_NEAR(st->compensation(i), ext.d(i), kObserverRelTol * std::abs(ext.d(i)))
        << "channel " << i;
  }
}

TEST(BaselinesTest, PidIntegratorIsClampedByAntiWindup) {
  const plant::Model m(plant::fixed_arm_description());
  const auto c = make_controller("pid", m);
  Params p = c->default_params();
  const double limit = p.values[static_cast<size_t>(c->parameter_index("integral_limit"))];
  auto st = c->make_state(p);
  ControlInput in = ControlInput::zeros(m);
  in.q_ref = plant::VecV::Constant(m.nv(), 1.0);  // 1 rad error held for 3 s
  plant::VecV tau;
  for (int k = 0; k < 3000; ++k) c->compute(*st, in, tau);
  const auto& ps = static_cast<const PidState&>(*st);
  for (int i = 0; i < m.nv(); ++i) EXPECT_LE(std::abs(ps.integral(i)), limit);
}

TEST(BaselinesTest, PidIntegralAndDerivativeGainsAreLogScaledAndAcceptZero) {
  // Searched in log space over decades, accepted as exactly 0 (the term off): a PD with
  // ki_arm = 0 holds a constant torque on a held error, the PID's grows with the integral.
  const plant::Model m(plant::fixed_arm_description());
  for (const char* type : {"pid", "fuzzy_pid"}) {
    const auto c = make_controller(type, m);
    for (const char* name : {"ki_arm", "kd_arm"}) {
      const ParamInfo& info = c->parameters()[static_cast<size_t>(c->parameter_index(name))];
      EXPECT_TRUE(info.log_scale) << type << " " << name;
      EXPECT_GT(info.lower, 0.0) << type << " " << name;
      EXPECT_TRUE(info.admissible(0.0)) << type << " " << name;
      EXPECT_FALSE(info.admissible(-1e-9)) << type << " " << name;
      EXPECT_EQ(info.admissible_range(), "[0, inf)") << type << " " << name;
    }
    const ParamInfo& kp = c->parameters()[static_cast<size_t>(c->parameter_index("kp_arm"))];
    EXPECT_FALSE(kp.admissible(0.0)) << type;
  }
  const auto c = make_controller("pid", m);
  auto torque_after = [&](double ki, int steps) {
    Params p = c->default_params();
    p.values[static_cast<size_t>(c->parameter_index("ki_arm"))] = ki;
    auto st = c->make_state(p);
    ControlInput in = ControlInput::zeros(m);
    in.q_ref = plant::VecV::Constant(m.nv(), 0.01);
    plant::VecV tau;
    for (int k = 0; k < steps; ++k) c->compute(*st, in, tau);
    return tau;
  };
  EXPECT_EQ((torque_after(0.0, 1000) - torque_after(0.0, 2)).cwiseAbs().maxCoeff(), kExact);
  EXPECT_GT((torque_after(30.0, 1000) - torque_after(30.0, 2)).cwiseAbs().minCoeff(), 0.0);
}

// pid_gains "inertia": the feedback torque of every channel is the torque-unit law's with the
// same numbers times the channel's nominal inertia Mbar_nom,cc(q) at the measured q (the
// feedback is linear in the gains while unsaturated, so the difference of the commands at
// gains 2g and g is the feedback of g alone, the feedforward cancelling); the units change.
TEST(BaselinesTest, InertiaUnitGainsAreTorqueGainsTimesTheNominalInertia) {
  for (const plant::ModelDescription& d :
       {plant::fixed_arm_description(), plant::default_description()}) {
    const plant::Model m(d);
    plant::Data data(m);
    ControllerSettings torque, inertia;
    inertia.pid_gains = PidGains::kInertia;
    for (const char* type : {"pid", "fuzzy_pid"}) {
      const auto ct = make_controller(type, m, torque), ci = make_controller(type, m, inertia);
      ASSERT_EQ(ct->parameters().size(), ci->parameters().size());
      EXPECT_EQ(ci->parameters()[static_cast<size_t>(ci->parameter_index("kp_arm"))].unit, "1/s^2");
      EXPECT_EQ(ci->parameters()[static_cast<size_t>(ci->parameter_index("ki_arm"))].unit, "1/s^3");
      EXPECT_EQ(ci->parameters()[static_cast<size_t>(ci->parameter_index("kd_arm"))].unit, "1/s");
      ControlInput in = ControlInput::zeros(m);
      plant::BaseReference base;  // a moving base: the wheels have rate errors too
      base.speed = 0.5;
      in.base = base.sample(1.0);
      const int na = 3, first = m.nv() - na;  // the arm joints are the last channels
      for (int j = 0; j < na; ++j) {
        in.q(m.nq() - na + j) = 0.3 - 0.4 * j;
        in.q_ref(first + j) = in.q(m.nq() - na + j) + 1e-3 * (j + 1);
        in.eta(first + j) = 2e-3 * (1 - j);
      }
      const plant::VecV diag =
          plant::reduced_mass_matrix(m, data, in.q).diagonal();  // N m per rad/s^2
      auto feedback = [&](const Controller& c) {  // the same numbers for both: ct's defaults
        auto command = [&](double scale) {
          Params p = ct->default_params();
          for (const char* g : {"kp_arm", "ki_arm", "kd_arm", "kp_wheel", "ki_wheel", "kd_wheel"})
            if (c.parameter_index(g) >= 0)
              p.values[static_cast<size_t>(c.parameter_index(g))] *= scale;
          auto st = c.make_state(p);
          plant::VecV tau;
          c.compute(*st, in, tau);
          return tau;
        };
        return plant::VecV(command(2.0) - command(1.0));
      };
      const plant::VecV ft = feedback(*ct), fi = feedback(*ci);
      for (int c = 0; c < m.nv(); ++c) {
        EXPECT_NEAR(fi(c), diag(c) * ft(c), 1e-12 * std::abs(diag(c) * ft(c)))
            << type << " channel " << c;
        EXPECT_GT(std::abs(ft(c)), 1e-6) << type << " channel " << c;
      }
    }
  }
  // The setting survives the settings JSON of gain files and jobs.
  ControllerSettings s;
  s.pid_gains = PidGains::kInertia;
  EXPECT_EQ(parse_controller_settings(controller_settings_json(s), s.control_period, "/settings")
                .pid_gains,
            PidGains::kInertia);
  EXPECT_EQ(controller_settings_json(ControllerSettings{})["pid_gains"], "torque");
  EXPECT_THROW(parse_controller_settings({{"pid_gains", "newton"}}, 1e-3, "/settings"),
               std::invalid_argument);
}

TEST(BaselinesTest, NoneAndConstantCommandFixedTorques) {
  const plant::Model m(plant::default_description());
  ControllerSettings cs;
  cs.constant_torque = {1, 2, 3, 4, 5};
  const auto k = make_controller("constant", m, cs), z = make_controller("none", m);
  auto sk = k->make_state({}), sz = z->make_state({});
  ControlInput in = ControlInput::zeros(m);
  plant::VecV tau;
  k->compute(*sk, in, tau);
  EXPECT_EQ(tau(4), 5.0);
  z->compute(*sz, in, tau);
  EXPECT_EQ(tau.norm(), 0.0);
  cs.constant_torque = {1, 2};
  EXPECT_THROW(make_controller("constant", m, cs), std::invalid_argument);
}

TEST(KanayamaTest, ZeroErrorGivesReferenceTwistAndErrorsAreInRobotFrame) {
  plant::BaseReference r;
  r.kind = plant::BaseReference::Kind::kCircle;
  r.radius = 2.0;
  r.speed = 0.5;
  const auto s = r.sample(1.0);
  const PostureError e0 = posture_error(s, s.p.x(), s.p.y(), s.heading);
  const Eigen::Vector2d vw = kanayama_command({}, s, e0);
  EXPECT_NEAR(vw(0), 0.5, 1e-12);
  EXPECT_NEAR(vw(1), 0.25, 1e-12);
  // Robot at the origin heading +y, reference 1 m ahead along +y: e_x = 1, e_y = 0.
  plant::BaseReferenceSample ref = r.sample(0.0);
  ref.p = Eigen::Vector2d(0.0, 1.0);
  ref.heading = M_PI / 2;
  const PostureError e = posture_error(ref, 0.0, 0.0, M_PI / 2);
  EXPECT_NEAR(e.e_x, 1.0, 1e-15);
  EXPECT_NEAR(e.e_y, 0.0, 1e-15);
  EXPECT_NEAR(wrap_angle(3 * M_PI / 2), -M_PI / 2, 1e-15);
  EXPECT_NEAR(wrap_angle(-M_PI), M_PI, 1e-15);
}

}  // namespace
