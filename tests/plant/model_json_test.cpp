// Plant descriptions from JSON: presets, overrides, and bad input named by its pointer.
#include <gtest/gtest.h>

#include <cmath>

#include "plant/disturbance.hpp"
#include "plant/dynamics.hpp"
#include "plant/model.hpp"
#include "plant/model_json.hpp"

namespace plant {
namespace {

using nlohmann::json;

std::vector<ModelIssue> issues_of(const json& j) {
  std::vector<ModelIssue> issues;
  description_from_json(j, "/plant", &issues);
  return issues;
}

bool has_issue(const std::vector<ModelIssue>& is, const std::string& path,
               const std::string& fragment = "") {
  for (const auto& i : is)
    if (i.path == path && i.message.find(fragment) != std::string::npos) return true;
  return false;
}

TEST(ModelJson, EmptyObjectIsTheDefaultPreset) {
  std::vector<ModelIssue> issues;
  const ModelDescription d = description_from_json(json::object(), "/plant", &issues);
  EXPECT_TRUE(issues.empty());
  const Model m(d);
  EXPECT_EQ(m.nq(), 8);
  EXPECT_EQ(m.nv(), 5);
  EXPECT_DOUBLE_EQ(m.base().chassis_mass, 16.0);
  EXPECT_DOUBLE_EQ(m.link(2).mass, 0.5);
}

TEST(ModelJson, OverridesApplyOnTopOfPreset) {
  std::vector<ModelIssue> issues;
  const ModelDescription d = description_from_json(
      json{{"preset", "base_only"}, {"base", {{"wheel_radius", 0.1}}}, {"gravity", 9.8}}, "/plant",
      &issues);
  ASSERT_TRUE(issues.empty());
  EXPECT_DOUBLE_EQ(d.base.wheel_radius, 0.1);
  EXPECT_DOUBLE_EQ(d.gravity, 9.8);
  EXPECT_TRUE(d.links.empty());
}

TEST(ModelJson, RoundTripThroughJsonGivesSameDynamics) {
  const ModelDescription d0 = default_description();
  std::vector<ModelIssue> issues;
  const ModelDescription d1 = description_from_json(description_to_json(d0), "/plant", &issues);
  ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
  const Model m0(d0), m1(d1);
  Data a(m0), b(m1);
  VecQ q = VecQ::Constant(m0.nq(), 0.3);
  EXPECT_LT((reduced_mass_matrix(m0, a, q) - reduced_mass_matrix(m1, b, q)).cwiseAbs().maxCoeff(),
            1e-14);
}

TEST(ModelJson, BadInputNamesTheField) {
  EXPECT_TRUE(has_issue(issues_of(json{{"base", {{"wheel_radius", 0.0}}}}),
                        "/plant/base/wheel_radius", "> 0"));
  EXPECT_TRUE(has_issue(issues_of(json{{"base", {{"chassis_mass", -3}}}}),
                        "/plant/base/chassis_mass", "> 0"));
  EXPECT_TRUE(has_issue(issues_of(json{{"base", {{"wheel_radius", "big"}}}}),
                        "/plant/base/wheel_radius", "number"));
  EXPECT_TRUE(has_issue(issues_of(json{{"bsae", json::object()}}), "/plant/bsae", "unknown field"));
  EXPECT_TRUE(has_issue(issues_of(json{{"preset", "huge"}}), "/plant/preset"));
  const json missing = {{"arm", {{"links", json::array({json{{"a", 0.3}}})}}}};
  EXPECT_TRUE(has_issue(issues_of(missing), "/plant/arm/links/0/mass", "required"));
  EXPECT_TRUE(has_issue(issues_of(missing), "/plant/arm/links/0/inertia", "required"));
  const json non_spd = {
      {"arm",
       {{"links",
         json::array({json{{"a", 0.3},
                           {"mass", 1.0},
                           {"inertia", json::array({json::array({1, 0, 0}), json::array({0, -1, 0}),
                                                    json::array({0, 0, 1})})}}})}}}};
  EXPECT_TRUE(
      has_issue(issues_of(non_spd), "/plant/arm/links/0/inertia", "positive semi-definite"));
  const json asym = {
      {"arm",
       {{"links", json::array({json{
                      {"a", 0.3},
                      {"mass", 1.0},
                      {"inertia", json::array({json::array({1, 0.5, 0}), json::array({0, 1, 0}),
                                               json::array({0, 0, 1})})}}})}}}};
  EXPECT_TRUE(has_issue(issues_of(asym), "/plant/arm/links/0/inertia", "symmetric"));
  const json neg_mass = {
      {"arm",
       {{"links", json::array({json{{"a", 0.3}, {"mass", -1.0}, {"inertia", "slender_rod"}}})}}}};
  EXPECT_TRUE(has_issue(issues_of(neg_mass), "/plant/arm/links/0/mass", "> 0"));
}

TEST(ModelJson, AllProblemsAreReportedAtOnce) {
  const auto is =
      issues_of(json{{"base", {{"wheel_radius", 0.0}, {"half_track", -1.0}, {"typo", 1}}}});
  EXPECT_EQ(is.size(), 3u);  // the unknown field and both out-of-range values
  EXPECT_TRUE(has_issue(is, "/plant/base/typo", "unknown field"));
  EXPECT_TRUE(has_issue(is, "/plant/base/half_track", "> 0"));
  const auto sem = issues_of(json{{"base", {{"wheel_radius", 0.0}, {"half_track", -1.0}}}});
  EXPECT_EQ(sem.size(), 2u);
}

TEST(Model, ConstructorRejectsInvalidDescription) {
  ModelDescription d = default_description();
  d.base.wheel_radius = 0.0;
  try {
    Model m(d);
    FAIL() << "no exception";
  } catch (const ModelError& e) {
    ASSERT_EQ(e.issues().size(), 1u);
    EXPECT_EQ(e.issues()[0].path, "/base/wheel_radius");
  }
}

TEST(Model, PayloadAddsMassAtTheEndEffector) {
  const Model m(default_description());
  const Model p = m.with_payload(Payload{0.3, Eigen::Vector3d::Zero()});
  EXPECT_NEAR(p.total_mass() - m.total_mass(), 0.3, 1e-15);
  // Static gravity torque at joint 1 with the arm horizontal grows by m g L_total.
  Data a(m), b(p);
  VecQ q = VecQ::Zero(m.nq());
  VecV z = VecV::Zero(m.nv());
  const double dtau = nonlinear_effects(p, b, q, z)(2) - nonlinear_effects(m, a, q, z)(2);
  EXPECT_NEAR(dtau, 0.3 * m.gravity() * 0.70, 1e-12);
}

TEST(Disturbance, WindDragHasQuadraticMagnitude) {
  Wind w;
  w.profile = Wind::Profile::kConstant;
  w.mean_speed = 5.0;
  w.direction = M_PI / 2;
  const Model m(default_description());
  Data d(m);
  Environment env;
  env.has_wind = true;
  env.wind = w;
  VecQ q = VecQ::Zero(m.nq());
  VecV eta = VecV::Zero(m.nv());
  VecV Q;
  environment_forces(m, d, env, 0.0, q, eta, Q);
  // Lateral wind (+y) on a robot at rest heading +x: the generalised force is the moment
  // about the axle of F at the centre of pressure, projected on each wheel: equal and opposite.
  const double F = 0.5 * 1.225 * m.base().drag_coefficient * m.base().frontal_area * 25.0;
  const double r = m.base().wheel_radius, b = m.base().half_track,
               cx = m.base().centre_of_pressure.x();
  EXPECT_NEAR(Q(0), r / (2 * b) * cx * F, 1e-12);
  EXPECT_NEAR(Q(1), -r / (2 * b) * cx * F, 1e-12);
}

TEST(Disturbance, SurfaceMapFollowsTheSeedRun) {
  const SurfaceMap s = SurfaceMap::seed_tile_carpet_sand();
  EXPECT_EQ(s.surfaces[static_cast<size_t>(s.surface_index(2.0))].name, "tile");
  EXPECT_EQ(s.surfaces[static_cast<size_t>(s.surface_index(7.5))].name, "carpet");
  EXPECT_EQ(s.surfaces[static_cast<size_t>(s.surface_index(14.0))].name, "sand");
  EXPECT_EQ(s.surfaces[static_cast<size_t>(s.surface_index(20.0))].name, "sand");
}

// Rolling resistance acts on each wheel by the surface under its own contact point: heading
// +y across the seed map's tile/carpet boundary at x = 5 m, the right wheel (x + b) is on
// carpet while the left (x - b) is still on tile; heading +x, both are on the same strip.
TEST(Disturbance, EachWheelMeetsTheSurfaceUnderItsContactPoint) {
  const Model m(default_description());
  Data d(m);
  Environment env;
  env.has_surface = true;
  env.surface = SurfaceMap::seed_tile_carpet_sand();
  VecQ q = VecQ::Zero(m.nq());
  VecV eta = VecV::Zero(m.nv());
  eta(0) = eta(1) = 5.0;  // rolling forward, far above the smoothing velocity
  const double b = m.base().half_track, r = m.base().wheel_radius;
  const double per_c = 0.5 * m.total_mass() * m.gravity() * r * std::tanh(5.0 / 0.01);
  q(0) = 5.0 - b / 2;
  q(2) = M_PI / 2;
  VecV Q;
  environment_forces(m, d, env, 0.0, q, eta, Q);
  // right wheel at x = 5 + b / 2: carpet (c_rr 0.030, viscous 0.02 N m s/rad)
  EXPECT_NEAR(Q(0), -0.030 * per_c - 0.02 * 5.0, 1e-9 * per_c);
  EXPECT_NEAR(Q(1), -0.010 * per_c, 1e-9 * per_c);  // left wheel at x = 5 - 3 b / 2: tile
  q(2) = 0.0;
  environment_forces(m, d, env, 0.0, q, eta, Q);
  EXPECT_NEAR(Q(0), -0.010 * per_c, 1e-9 * per_c);
  EXPECT_NEAR(Q(1), -0.010 * per_c, 1e-9 * per_c);
}

TEST(Disturbance, SensorNoiseIsDeterministicInItsSeed) {
  const Model m(default_description());
  SensorNoise n;
  n.position = 0.01;
  n.joint_rate = 0.1;
  auto draw = [&](std::uint64_t seed) {
    common::Rng rng(seed);
    VecQ q = VecQ::Zero(m.nq());
    VecV v = VecV::Zero(m.nv());
    add_sensor_noise(m, n, rng, q, v);
    return std::make_pair(q, v);
  };
  EXPECT_EQ(draw(5).first, draw(5).first);
  EXPECT_EQ(draw(5).second, draw(5).second);
  EXPECT_NE(draw(5).first, draw(6).first);
}

}  // namespace
}  // namespace plant
