// URDF import: the default robot's URDF gives the preset's dynamics; a UR5-like arm's M, C q_dot
// and G agree with an independent spatial-vector computation built from the same URDF data
// (read here with urdfdom directly, composite inertias summed as 6x6 spatial inertias); what
// the plant cannot represent is reported with the joint or link named.
#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "../support/rigid_body_reference.hpp"
#include "common/random.hpp"
#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"
#include "plant/model.hpp"
#include "plant/model_json.hpp"
#include "plant/urdf.hpp"

namespace plant {
namespace {

using nlohmann::json;

const std::string kRobots = std::string(TUNER_SOURCE_DIR) + "/jobs/robots";

double rel_err(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

ModelDescription load(const json& plant, std::vector<ModelIssue>* issues,
                      const std::string& dir = kRobots) {
  return description_from_job_json(plant, "/plant", dir + "/job.json", issues);
}

json default_robot_section() {
  return json::parse(R"({"urdf": {"file": "default_robot.urdf", "tip_link": "tool0",
      "wheels": {"right": "right_wheel_joint", "left": "left_wheel_joint"}}})");
}

TEST(Urdf, DefaultRobotReproducesThePresetDynamics) {
  std::vector<ModelIssue> issues;
  const ModelDescription from_urdf = load(default_robot_section(), &issues);
  ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
  const Model a(default_description()), b(from_urdf);
  ASSERT_EQ(a.nv(), b.nv());
  EXPECT_FALSE(b.fixed_base());
  EXPECT_EQ(b.q_names()[5], "shoulder");
  EXPECT_NEAR(b.base().wheel_radius, 0.095, 1e-15);
  EXPECT_NEAR(b.base().half_track, 0.24, 1e-15);
  EXPECT_NEAR(b.base().com_offset, 0.05, 1e-15);
  EXPECT_NEAR(b.total_mass(), a.total_mass(), 1e-12);
  EXPECT_EQ(b.torque_limits(), a.torque_limits());
  for (int i = 0; i < a.nv(); ++i) {
    EXPECT_EQ(b.friction(i).coulomb, a.friction(i).coulomb) << i;
    EXPECT_EQ(b.friction(i).viscous, a.friction(i).viscous) << i;
  }
  Data da(a), db(b);
  common::Rng rng(3);
  double worst = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    VecQ q(a.nq());
    VecV eta(a.nv());
    for (int i = 0; i < a.nq(); ++i) q(i) = rng.uniform(-3, 3);
    for (int i = 0; i < a.nv(); ++i) eta(i) = rng.uniform(-4, 4);
    worst = std::max(worst, rel_err(reduced_mass_matrix(b, db, q), reduced_mass_matrix(a, da, q)));
    worst = std::max(worst,
                     rel_err(nonlinear_effects(b, db, q, eta), nonlinear_effects(a, da, q, eta)));
    worst = std::max(worst, rel_err(end_effector_pose_world(b, q).matrix(),
                                    end_effector_pose_world(a, q).matrix()));
  }
  EXPECT_LT(worst, 1e-12);
  // Frame {0} is the first joint's frame, as the preset's mount: arm task points mean the same.
  EXPECT_LT((b.mount().matrix() - a.mount().matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_TRUE(b.standard_dh(0));
  std::cout << "default robot URDF vs preset: largest relative difference " << worst << "\n";
}

// --- The independent computation: the UR5-like chain from urdfdom's data. ---
Eigen::Isometry3d pose(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << p.position.x, p.position.y, p.position.z;
  T.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

using Mat6 = Eigen::Matrix<double, 6, 6>;

// The link's <inertial> as a spatial inertia about the origin of a frame in which the link
// frame has pose T (Featherstone eq. 2.63 after the transform).
Mat6 spatial_inertia(const urdf::Link& link, const Eigen::Isometry3d& T) {
  const urdf::Inertial& in = *link.inertial;
  const Eigen::Isometry3d Ti = T * pose(in.origin);
  Eigen::Matrix3d Ic;
  Ic << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  Ic = Ti.linear() * Ic * Ti.linear().transpose();
  const Eigen::Vector3d c = Ti.translation();
  const Eigen::Matrix3d C = reference::detail::skew(c);
  Mat6 I;
  I << Ic + in.mass * C * C.transpose(), in.mass * C, in.mass * C.transpose(),
      in.mass * Eigen::Matrix3d::Identity();
  return I;
}

// Back from a spatial inertia to mass, CoM and inertia about the CoM.
void from_spatial(const Mat6& I, reference::Body* b) {
  b->mass = I(3, 3);
  const Eigen::Matrix3d mC = I.topRightCorner<3, 3>();
  b->com = Eigen::Vector3d(mC(2, 1), mC(0, 2), mC(1, 0)) / b->mass;
  const Eigen::Matrix3d C = reference::detail::skew(b->com);
  b->inertia = I.topLeftCorner<3, 3>() - b->mass * C * C.transpose();
}

TEST(Urdf, Ur5LikeArmMatchesIndependentSpatialAlgorithms) {
  std::vector<ModelIssue> issues;
  const ModelDescription d =
      load(json::parse(R"({"urdf": {"file": "ur5_like.urdf", "base_link": "base_link",
                                    "tip_link": "tool0"}})"),
           &issues);
  ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
  const Model m(d);
  ASSERT_TRUE(m.fixed_base());
  ASSERT_EQ(m.num_links(), 6);
  EXPECT_EQ(m.link(0).torque_limit, 150.0);
  EXPECT_EQ(m.link(5).friction.viscous, 0.1);

  const urdf::ModelInterfaceSharedPtr u = urdf::parseURDFFile(kRobots + "/ur5_like.urdf");
  ASSERT_TRUE(u);
  std::vector<reference::Body> chain;
  Eigen::Isometry3d fixed = pose(u->getJoint("world_joint")->parent_to_joint_origin_transform);
  for (const char* name : {"shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                           "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"}) {
    const urdf::JointConstSharedPtr j = u->getJoint(name);
    reference::Body b;
    b.origin = (chain.empty() ? fixed : Eigen::Isometry3d::Identity()) *
               pose(j->parent_to_joint_origin_transform);
    b.axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z);
    b.type = reference::Joint::revolute;
    const urdf::LinkConstSharedPtr child = u->getLink(j->child_link_name);
    Mat6 I = spatial_inertia(*child, Eigen::Isometry3d::Identity());
    if (child->name == "forearm_link") {
      const urdf::JointConstSharedPtr cam = u->getJoint("camera_joint");
      I += spatial_inertia(*u->getLink("camera_link"), pose(cam->parent_to_joint_origin_transform));
    }
    from_spatial(I, &b);
    chain.push_back(b);
  }
  const Eigen::Isometry3d tool =
      pose(u->getJoint("ee_fixed_joint")->parent_to_joint_origin_transform);
  Data data(m);
  common::Rng rng(5);
  double worst_M = 0.0, worst_h = 0.0, worst_pose = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    VecQ q(6);
    VecV qd(6);
    for (int i = 0; i < 6; ++i) {
      q(i) = rng.uniform(-3, 3);
      qd(i) = rng.uniform(-3, 3);
    }
    const Eigen::VectorXd qe = q, qde = qd;
    worst_M = std::max(worst_M,
                       rel_err(reduced_mass_matrix(m, data, q), reference::mass_matrix(chain, qe)));
    worst_h = std::max(worst_h,
                       rel_err(nonlinear_effects(m, data, q, qd),
                               reference::inverse_dynamics(chain, qe, qde, Eigen::VectorXd::Zero(6),
                                                           Eigen::Vector3d(0, 0, -9.81))));
    const Eigen::Isometry3d T_ref = reference::body_pose(chain, qe, 5) * tool;
    worst_pose =
        std::max(worst_pose,
                 (end_effector_pose_world(m, q).matrix() - T_ref.matrix()).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_M, 1e-10);
  EXPECT_LT(worst_h, 1e-10);
  EXPECT_LT(worst_pose, 1e-12);
  std::cout << "UR5-like URDF vs spatial reference: M " << worst_M << ", C qd + G " << worst_h
            << ", tool pose " << worst_pose << " m\n";
}

// The imported descriptions' JSON form (what a resolved job and a gain file hold) is a fixed
// point: the general joint frames come back bit for bit, so the hash identifies the robot.
TEST(Urdf, ImportedDescriptionJsonIsAFixedPoint) {
  for (const json& section :
       {default_robot_section(),
        json::parse(R"({"urdf": {"file": "ur5_like.urdf", "tip_link": "tool0"}})")}) {
    std::vector<ModelIssue> issues;
    const ModelDescription d = load(section, &issues);
    ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
    const ModelDescription back = description_from_json(description_to_json(d), "/plant", &issues);
    ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
    EXPECT_EQ(description_to_json(back), description_to_json(d));
    EXPECT_EQ(description_hash(back), description_hash(d));
    ASSERT_EQ(back.links.size(), d.links.size());
    for (size_t i = 0; i < d.links.size(); ++i) {
      EXPECT_EQ(back.links[i].origin.matrix(), d.links[i].origin.matrix()) << i;
      EXPECT_EQ(back.links[i].after.matrix(), d.links[i].after.matrix()) << i;
      EXPECT_EQ(back.links[i].axis, d.links[i].axis) << i;
      EXPECT_EQ(back.links[i].name, d.links[i].name) << i;
      EXPECT_EQ(back.links[i].velocity_limit, d.links[i].velocity_limit) << i;
    }
    EXPECT_EQ(back.mount.matrix(), d.mount.matrix());
  }
}

TEST(Urdf, OtherFieldsOverrideTheUrdf) {
  json plant = default_robot_section();
  plant["base"] = {{"traction_coefficient", 0.8}, {"wheel_friction", {{"coulomb", 0.2}}}};
  plant["payload"] = {{"mass", 0.3}};
  std::vector<ModelIssue> issues;
  const ModelDescription d = load(plant, &issues);
  ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
  EXPECT_EQ(d.base.traction_coefficient, 0.8);
  EXPECT_EQ(d.base.wheel_friction.coulomb, 0.2);
  EXPECT_EQ(d.base.wheel_friction.viscous, 0.01);  // the URDF's damping, kept
  EXPECT_EQ(d.payload.mass, 0.3);
}

// Writes a URDF text to a temporary folder and returns the issues of loading it.
std::vector<ModelIssue> issues_of(const std::string& urdf, const json& source) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("urdf_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "robot.urdf") << urdf;
  json plant = {{"urdf", source}};
  plant["urdf"]["file"] = "robot.urdf";
  std::vector<ModelIssue> issues;
  load(plant, &issues, dir.string());
  std::filesystem::remove_all(dir);
  return issues;
}

std::string two_link_robot(const std::string& second_joint_type,
                           const std::string& wheel_axis = "0 1 0") {
  return R"(<robot name="r">
  <link name="base"><inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="rw" type="continuous"><parent link="base"/><child link="rwl"/><origin xyz="0 -0.2 0"/><axis xyz=")" +
         wheel_axis + R"("/></joint>
  <link name="rwl"><inertial><mass value="0.2"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial>
    <collision><geometry><cylinder radius="0.1" length="0.03"/></geometry></collision></link>
  <joint name="lw" type="continuous"><parent link="base"/><child link="lwl"/><origin xyz="0 0.2 0"/><axis xyz="0 1 0"/></joint>
  <link name="lwl"><inertial><mass value="0.2"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial>
    <collision><geometry><cylinder radius="0.1" length="0.03"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit effort="5" velocity="1" lower="-1" upper="1"/></joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j2" type=")" +
         second_joint_type +
         R"("><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="1 0 0"/><limit effort="5" velocity="1" lower="-1" upper="1"/></joint>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>)";
}

// A chain with a prismatic joint and a fixed joint between two moving ones (its link merged into
// the first, its transform into the second's origin) against the spatial reference built from
// urdfdom's data by hand.
TEST(Urdf, PrismaticJointAndAFixedJointBetweenMovingOnesMatchTheReference) {
  const std::string text = R"(<robot name="slider">
  <link name="base"/>
  <joint name="turn" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 0 0.2" rpy="0.2 0 0.1"/><axis xyz="0 0 1"/><limit effort="30" velocity="2" lower="-3" upper="3"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0 0.01" rpy="0 0.3 0"/><mass value="2"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.025"/></inertial></link>
  <joint name="bracket" type="fixed"><parent link="l1"/><child link="l1b"/><origin xyz="0.3 0 0" rpy="0 0.5 0"/></joint>
  <link name="l1b"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="l1b"/><child link="l2"/>
    <origin xyz="0 0.05 0" rpy="0 0 0.4"/><axis xyz="1 0 0"/><limit effort="100" velocity="0.5" lower="0" upper="0.4"/></joint>
  <link name="l2"><inertial><origin xyz="0.02 0.01 0" rpy="0 0 0"/><mass value="1.2"/>
    <inertia ixx="0.004" ixy="0" ixz="0.0002" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.1 0 0" rpy="0 0 0.7"/></joint>
  <link name="tool"/>
</robot>)";
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("urdf_slider_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "slider.urdf") << text;
  std::vector<ModelIssue> issues;
  const ModelDescription d =
      load(json::parse(R"({"urdf": {"file": "slider.urdf", "tip_link": "tool"}})"), &issues,
           dir.string());
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(issues.empty()) << issues[0].path << ": " << issues[0].message;
  const Model m(d);
  ASSERT_EQ(m.num_links(), 2);
  EXPECT_EQ(m.link(1).type, JointType::prismatic);
  EXPECT_EQ(m.link(1).torque_limit, 100.0);
  EXPECT_EQ(m.link(1).velocity_limit, 0.5);
  EXPECT_TRUE(m.prismatic_channel(1));

  const urdf::ModelInterfaceSharedPtr u = urdf::parseURDF(text);
  ASSERT_TRUE(u);
  auto origin = [&](const char* j) {
    return pose(u->getJoint(j)->parent_to_joint_origin_transform);
  };
  std::vector<reference::Body> chain(2);
  chain[0].origin = origin("turn");
  chain[0].axis = Eigen::Vector3d::UnitZ();
  chain[0].type = reference::Joint::revolute;
  from_spatial(spatial_inertia(*u->getLink("l1"), Eigen::Isometry3d::Identity()) +
                   spatial_inertia(*u->getLink("l1b"), origin("bracket")),
               &chain[0]);
  chain[1].origin = origin("bracket") * origin("slide");
  chain[1].axis = Eigen::Vector3d::UnitX();
  chain[1].type = reference::Joint::prismatic;
  from_spatial(spatial_inertia(*u->getLink("l2"), Eigen::Isometry3d::Identity()), &chain[1]);
  Data data(m);
  common::Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    VecQ q(2);
    VecV qd(2);
    q << rng.uniform(-3, 3), rng.uniform(-0.5, 0.5);
    qd << rng.uniform(-2, 2), rng.uniform(-1, 1);
    const Eigen::VectorXd qe = q, qde = qd;
    EXPECT_LT(rel_err(reduced_mass_matrix(m, data, q), reference::mass_matrix(chain, qe)), 1e-12);
    EXPECT_LT(rel_err(nonlinear_effects(m, data, q, qd),
                      reference::inverse_dynamics(chain, qe, qde, Eigen::VectorXd::Zero(2),
                                                  Eigen::Vector3d(0, 0, -9.81))),
              1e-12);
    const Eigen::Isometry3d tool = reference::body_pose(chain, qe, 1) * origin("tip");
    EXPECT_LT((end_effector_pose_world(m, q).matrix() - tool.matrix()).cwiseAbs().maxCoeff(),
              1e-14);
  }
}

bool mentions(const std::vector<ModelIssue>& issues, const std::string& path,
              const std::string& text) {
  for (const ModelIssue& i : issues)
    if (i.path == path && i.message.find(text) != std::string::npos) return true;
  return false;
}

TEST(Urdf, WhatThePlantCannotRepresentIsReportedByName) {
  const json wheels = {{"right", "rw"}, {"left", "lw"}};
  // A valid robot first: prismatic second joint, mobile base.
  EXPECT_TRUE(
      issues_of(two_link_robot("prismatic"), {{"tip_link", "l2"}, {"wheels", wheels}}).empty());
  auto floating = issues_of(two_link_robot("floating"), {{"tip_link", "l2"}});
  EXPECT_TRUE(
      mentions(floating, "/plant/urdf/tip_link", "joint \"j2\" on the arm's chain is floating"));
  auto bad_axis =
      issues_of(two_link_robot("revolute", "1 0 0"), {{"tip_link", "l2"}, {"wheels", wheels}});
  EXPECT_TRUE(mentions(bad_axis, "/plant/urdf/wheels/right", "must be its y axis"));
  auto no_tip = issues_of(two_link_robot("revolute"), {{"tip_link", "nowhere"}});
  EXPECT_TRUE(mentions(no_tip, "/plant/urdf/tip_link", "no link \"nowhere\""));
  auto above = issues_of(two_link_robot("revolute"), {{"base_link", "l2"}, {"tip_link", "l1"}});
  EXPECT_TRUE(mentions(above, "/plant/urdf/tip_link", "is not below base_link"));
  auto one_wheel =
      issues_of(two_link_robot("revolute"), {{"tip_link", "l2"}, {"wheels", {{"right", "rw"}}}});
  EXPECT_TRUE(mentions(one_wheel, "/plant/urdf/wheels/left", "is required"));
  auto missing = issues_of("<robot name=\"r\"><link name=\"a\"/>", {{"tip_link", "a"}});
  EXPECT_TRUE(mentions(missing, "/plant/urdf/file", "not a valid URDF"));
  // Nine moving joints: more than the plant holds.
  std::string nine = "<robot name=\"n\"><link name=\"l0\"/>";
  for (int i = 1; i <= 9; ++i)
    nine += "<joint name=\"j" + std::to_string(i) + "\" type=\"continuous\"><parent link=\"l" +
            std::to_string(i - 1) + "\"/><child link=\"l" + std::to_string(i) +
            "\"/><axis xyz=\"0 0 1\"/></joint><link name=\"l" + std::to_string(i) +
            "\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" "
            "iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>";
  nine += "</robot>";
  EXPECT_TRUE(
      mentions(issues_of(nine, {{"tip_link", "l9"}}), "/plant/urdf/tip_link", "9 moving joints"));
  // A chassis whose centre of mass is off the base's x axis.
  std::string off = two_link_robot("revolute");
  off.replace(off.find("<mass value=\"5\"/>"), 17, "<origin xyz=\"0 0.05 0\"/><mass value=\"5\"/>");
  EXPECT_TRUE(mentions(issues_of(off, {{"tip_link", "l2"}, {"wheels", wheels}}), "/plant/urdf",
                       "to the side of the base's x axis"));
  std::vector<ModelIssue> none;
  load(json::parse(R"({"urdf": {"file": "no_such.urdf", "tip_link": "x"}, "preset": "default"})"),
       &none);
  EXPECT_TRUE(mentions(none, "/plant/preset", "cannot be given with urdf"));
}

}  // namespace
}  // namespace plant
