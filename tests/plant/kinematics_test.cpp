// Kinematics: DH FK against the planar closed form, Jacobian against seed eq. 13 and a finite
// difference of FK, J_dot q_dot against a difference of J, IK round trips and unreachable
// targets, base kinematics against the constraint equations.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <vector>

#include "common/random.hpp"
#include "plant/ik.hpp"
#include "plant/kinematics.hpp"
#include "plant/model.hpp"
#include "plant/reference.hpp"
#include "plant/urdf.hpp"

namespace plant {
namespace {

constexpr double kClosedFormTol = 1e-14;
constexpr double kIkRoundTripTol = 1e-10;
constexpr double kFiniteDifferenceTol = 1e-7;

TEST(Kinematics, PlanarForwardKinematicsMatchesClosedForm) {
  const Model m(default_description());
  common::Rng rng(1);
  for (int t = 0; t < 50; ++t) {
    Eigen::VectorXd q(3);
    for (int i = 0; i < 3; ++i) q(i) = rng.uniform(-3, 3);
    const Eigen::Vector3d p = end_effector_pose_arm(m, q).translation();
    const double x =
        0.30 * std::cos(q(0)) + 0.25 * std::cos(q(0) + q(1)) + 0.15 * std::cos(q(0) + q(1) + q(2));
    const double y =
        0.30 * std::sin(q(0)) + 0.25 * std::sin(q(0) + q(1)) + 0.15 * std::sin(q(0) + q(1) + q(2));
    EXPECT_NEAR(p.x(), x, kClosedFormTol);
    EXPECT_NEAR(p.y(), y, kClosedFormTol);
    EXPECT_NEAR(p.z(), 0.0, kClosedFormTol);
  }
}

// Seed eq. 13: dx/dtheta_1 = -l1 s1 - l2 s12 - l3 s123, dy/dtheta_1 = l1 c1 + l2 c12 + l3 c123.
TEST(Kinematics, JacobianFirstColumnIsSeedEquation13) {
  const Model m(default_description());
  Eigen::VectorXd q(3);
  q << 0.3, -0.7, 1.1;
  const Eigen::MatrixXd J = arm_jacobian(m, q);
  const double s1 = std::sin(q(0)), s12 = std::sin(q(0) + q(1)), s123 = std::sin(q.sum());
  const double c1 = std::cos(q(0)), c12 = std::cos(q(0) + q(1)), c123 = std::cos(q.sum());
  EXPECT_NEAR(J(0, 0), -0.30 * s1 - 0.25 * s12 - 0.15 * s123, kClosedFormTol);
  EXPECT_NEAR(J(1, 0), 0.30 * c1 + 0.25 * c12 + 0.15 * c123, kClosedFormTol);
}

// A DH arm of unit-mass links (inertia 0.01 kg m^2) on the default base: rows {a, alpha, d}.
Model dh_arm(const std::vector<std::array<double, 3>>& rows) {
  ModelDescription d = default_description();
  d.links.clear();
  for (const auto& [a, alpha, dd] : rows) {
    Link l;
    l.a = a;
    l.alpha = alpha;
    l.d = dd;
    l.mass = 1.0;
    l.inertia = Eigen::Matrix3d::Identity() * 0.01;
    d.links.push_back(l);
  }
  return Model(d);
}

Model spatial_arm() {
  return dh_arm({{0.1, M_PI / 2, 0.2},
                 {0.3, 0.0, 0.0},
                 {0.25, 0.0, 0.0},
                 {0.0, M_PI / 2, 0.15},
                 {0.1, -M_PI / 2, 0.05}});
}

TEST(Kinematics, JacobianMatchesFiniteDifferenceOfForwardKinematics) {
  const Model m = spatial_arm();
  Eigen::VectorXd q(5);
  q << 0.2, -0.4, 0.9, 0.3, -1.2;
  const Eigen::MatrixXd J = arm_jacobian(m, q);
  const double h = 1e-6;
  for (int j = 0; j < 5; ++j) {
    Eigen::VectorXd qp = q, qm = q;
    qp(j) += h;
    qm(j) -= h;
    const Eigen::Vector3d dp =
        (end_effector_pose_arm(m, qp).translation() - end_effector_pose_arm(m, qm).translation()) /
        (2 * h);
    EXPECT_LT((dp - J.block<3, 1>(0, j)).norm(), kFiniteDifferenceTol);
    // Angular part: (R(q+h) R(q-h)') ~ I + [w] 2h.
    const Eigen::Matrix3d dR =
        end_effector_pose_arm(m, qp).linear() * end_effector_pose_arm(m, qm).linear().transpose();
    const Eigen::Vector3d w(dR(2, 1) - dR(1, 2), dR(0, 2) - dR(2, 0), dR(1, 0) - dR(0, 1));
    EXPECT_LT((w / (4 * h) - J.block<3, 1>(3, j)).norm(), kFiniteDifferenceTol);
  }
}

TEST(Kinematics, JacobianDotTimesQdotMatchesDifference) {
  const Model m = spatial_arm();
  Eigen::VectorXd q(5), qd(5);
  q << 0.2, -0.4, 0.9, 0.3, -1.2;
  qd << 0.5, -1.0, 0.7, 1.5, -0.3;
  const double h = 1e-6;
  const Eigen::MatrixXd Jd = (arm_jacobian(m, q + h * qd) - arm_jacobian(m, q - h * qd)) / (2 * h);
  const Eigen::Vector3d ref = Jd.topRows<3>() * qd;
  EXPECT_LT((arm_jacobian_dot_times_qdot(m, q, qd) - ref).norm(), kFiniteDifferenceTol);
}

TEST(InverseKinematics, RoundTripOnReachableTargets) {
  const Model m(default_description());
  common::Rng rng(2);
  int converged = 0;
  for (int t = 0; t < 200; ++t) {
    Eigen::VectorXd q_true(3), q0(3);
    for (int i = 0; i < 3; ++i) {
      q_true(i) = rng.uniform(-1.5, 1.5);
      q0(i) = q_true(i) + rng.uniform(-0.5, 0.5);
    }
    const Eigen::Vector3d target = end_effector_pose_arm(m, q_true).translation();
    const IkResult r = solve_ik(m, target, q0);
    ASSERT_EQ(r.status, IkStatus::kConverged) << r.message;
    EXPECT_LT((end_effector_pose_arm(m, r.q).translation() - target).head<2>().norm(),
              kIkRoundTripTol);
    ++converged;
  }
  EXPECT_EQ(converged, 200);
}

TEST(InverseKinematics, SpatialArmRoundTrip) {
  const Model m = spatial_arm();
  IkOptions opt;
  opt.axes = {true, true, true};
  Eigen::VectorXd q_true(5), q0(5);
  q_true << 0.3, 0.5, -0.8, 0.4, 0.2;
  q0 = q_true + Eigen::VectorXd::Constant(5, 0.2);
  const Eigen::Vector3d target = end_effector_pose_arm(m, q_true).translation();
  const IkResult r = solve_ik(m, target, q0, opt);
  ASSERT_EQ(r.status, IkStatus::kConverged) << r.message;
  EXPECT_LT((end_effector_pose_arm(m, r.q).translation() - target).norm(), kIkRoundTripTol);
}

TEST(InverseKinematics, UnreachableTargetsAreReported) {
  const Model m(default_description());
  Eigen::VectorXd q0(3);
  q0 << 0.2, 0.3, 0.1;
  const IkResult far = solve_ik(m, Eigen::Vector3d(0.9, 0.3, 0.0), q0);
  EXPECT_EQ(far.status, IkStatus::kUnreachable);
  EXPECT_FALSE(far.message.empty());
  // Inside the bounding circle but outside the task plane: z of {0} cannot move for this arm.
  IkOptions opt;
  opt.axes = {true, true, true};
  const IkResult off_plane = solve_ik(m, Eigen::Vector3d(0.3, 0.2, 0.1), q0, opt);
  EXPECT_EQ(off_plane.status, IkStatus::kUnreachable);
  EXPECT_GT(off_plane.residual, 0.09);
}

TEST(InverseKinematics, SingularStartStaysBounded) {
  const Model m(default_description());
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(3);  // fully stretched: singular
  const IkResult r = solve_ik(m, Eigen::Vector3d(0.5, 0.2, 0.0), q0);
  EXPECT_EQ(r.status, IkStatus::kConverged) << r.message;
  EXPECT_TRUE(r.q.allFinite());
}

// A 3-link spatial arm: the first joint turns about the vertical, the other two in the plane
// it carries (alpha_1 = pi/2, d_1 = 0.2 m).
Model spatial_three_link_arm() {
  return dh_arm({{0.0, M_PI / 2, 0.2}, {0.3, 0.0, 0.0}, {0.25, 0.0, 0.0}});
}

TEST(InverseKinematics, TaskAxesFollowTheArm) {
  EXPECT_EQ(arm_task_axes(Model(default_description())), (std::array<bool, 3>{true, true, false}));
  EXPECT_EQ(arm_task_axes(spatial_arm()), (std::array<bool, 3>{true, true, true}));
  EXPECT_EQ(arm_task_axes(spatial_three_link_arm()), (std::array<bool, 3>{true, true, true}));
}

// 1,000 random reachable targets per arm (the image of uniform joint angles), every one solved
// from the reference's default start (0.2, 0.6, -0.6, 0, ...) to the tolerance, on the arm's
// own task axes; the true end-effector error (all three axes) is within 1e-12 m.
TEST(InverseKinematics, ThousandRandomReachableTargetsConvergeFromOneStart) {
  // The fourth arm: the UR5-like URDF (general joint frames, a redundant 6-joint arm).
  std::vector<ModelIssue> issues;
  const ModelDescription ur5 = description_from_job_json(
      nlohmann::json::parse(R"({"urdf": {"file": "ur5_like.urdf", "tip_link": "tool0",
                                         "base_link": "base_link"}})"),
      "/plant", std::string(TUNER_SOURCE_DIR) + "/jobs/robots/job.json", &issues);
  ASSERT_TRUE(issues.empty());
  const Model arms[4] = {Model(default_description()), spatial_arm(), spatial_three_link_arm(),
                         Model(ur5)};
  for (int a = 0; a < 4; ++a) {
    const Model& m = arms[a];
    const int n = m.num_links();
    common::Rng rng(100 + static_cast<std::uint64_t>(a));
    Eigen::VectorXd q0 = Eigen::VectorXd::Zero(n);
    q0(0) = 0.2;
    q0(1) = 0.6;
    q0(2) = -0.6;
    int converged = 0, restarted = 0;
    double worst = 0.0;
    for (int t = 0; t < 1000; ++t) {
      Eigen::VectorXd q_true(n);
      for (int i = 0; i < n; ++i) q_true(i) = rng.uniform(-M_PI, M_PI);
      const Eigen::Vector3d target = end_effector_pose_arm(m, q_true).translation();
      const IkResult r = solve_ik(m, target, q0);
      if (r.status == IkStatus::kConverged) ++converged;
      if (r.starts > 1) ++restarted;
      worst = std::max(worst, (end_effector_pose_arm(m, r.q).translation() - target).norm());
      EXPECT_EQ(r.status, IkStatus::kConverged)
          << "arm " << a << " target " << t << ": " << r.message;
    }
    EXPECT_EQ(converged, 1000) << "arm " << a;
    EXPECT_LE(worst, 1e-12) << "arm " << a;
    std::cout << "arm " << a << ": 1000 of 1000 converged, " << restarted
              << " needed a restart, largest end-effector error " << worst << " m\n";
  }
}

// Targets approaching full reach (the stretched arm is singular there) converge to the
// tolerance; beyond the reach they are unreachable, with the residual in scientific notation.
TEST(InverseKinematics, FullReachTargetsConvergeOrAreUnreachableWithTheTrueResidual) {
  const Model m(default_description());
  const double reach = arm_reach(m);  // 0.70 m: the planar arm stretched
  Eigen::VectorXd q0(3);
  q0 << 0.2, 0.6, -0.6;
  for (int k = 3; k <= 15; ++k) {
    const double r = reach * (1.0 - std::pow(10.0, -k));
    const Eigen::Vector3d target(r * std::cos(0.4), r * std::sin(0.4), 0.0);
    const IkResult res = solve_ik(m, target, q0);
    EXPECT_EQ(res.status, IkStatus::kConverged) << "1 - 1e-" << k << " of reach: " << res.message;
    EXPECT_LE((end_effector_pose_arm(m, res.q).translation() - target).norm(), 1e-10);
  }
  const IkResult at = solve_ik(m, Eigen::Vector3d(reach, 0.0, 0.0), q0);
  EXPECT_EQ(at.status, IkStatus::kConverged) << at.message;
  const IkResult beyond = solve_ik(m, Eigen::Vector3d(reach + 1e-6, 0.0, 0.0), q0);
  EXPECT_EQ(beyond.status, IkStatus::kUnreachable);
  EXPECT_NE(beyond.message.find("e-01 m"), std::string::npos) << beyond.message;
  // Within the reach bound (0.75 m from the origin) but off the spatial arm's workspace, the
  // sphere of 0.55 m about its shoulder at z = 0.2 m: 0.6 m below the shoulder, the closest
  // point is 0.05 m away. A local minimum, reported with its distance.
  const Model s = spatial_three_link_arm();
  const IkResult off = solve_ik(s, Eigen::Vector3d(0.0, 0.0, -0.4), q0);
  EXPECT_EQ(off.status, IkStatus::kUnreachable);
  EXPECT_NEAR(off.residual, 0.05, 1e-10) << off.message;
  EXPECT_NE(off.message.find("5.000e-02 m from the target"), std::string::npos) << off.message;
}

// The arm reference solves the arm's own task axes: a spatial arm holds its point in x, y and
// z; a planar arm refuses a point off its plane instead of ignoring z.
TEST(ArmJointReference, SpatialArmHoldsItsPointInThreeAxesAndAPlanarArmRefusesZ) {
  const Model s = spatial_three_link_arm();
  ArmTask hold;
  hold.centre = Eigen::Vector3d(0.3, 0.1, 0.15);
  Eigen::VectorXd guess(3);
  guess << 0.2, 0.6, -0.6;
  const ArmJointReference ref(s, hold, guess, 0.5, 1.0);
  Eigen::VectorXd q(3);
  ref.sample(0.5, q.data(), nullptr, nullptr);
  EXPECT_LE((end_effector_pose_arm(s, q).translation() - hold.centre).norm(), 1e-12);
  const Model planar(default_description());
  try {
    const ArmJointReference bad(planar, hold, guess, 0.5, 1.0);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("leave out z (a planar arm"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("z = 0.150000 m"), std::string::npos) << e.what();
  }
}

TEST(Kinematics, WheelRatesInvertBaseTwist) {
  const Model m(default_description());
  const Eigen::Vector2d w = wheel_rates(m, 0.7, -0.3);
  const Eigen::Vector2d t = base_twist(m, w(0), w(1));
  EXPECT_NEAR(t(0), 0.7, kClosedFormTol);
  EXPECT_NEAR(t(1), -0.3, kClosedFormTol);
}

TEST(Reference, BaseDerivativesMatchDifferences) {
  for (auto kind : {BaseReference::Kind::kCircle, BaseReference::Kind::kFigureEight,
                    BaseReference::Kind::kStraight}) {
    BaseReference r;
    r.kind = kind;
    r.speed = 0.8;
    r.radius = 1.5;
    const double t = 1.3, h = 1e-5;
    const auto s = r.sample(t), sp = r.sample(t + h), sm = r.sample(t - h);
    EXPECT_LT(((sp.p - sm.p) / (2 * h) - s.v).norm(), 1e-8);
    EXPECT_LT(((sp.v - sm.v) / (2 * h) - s.a).norm(), 1e-8);
    EXPECT_LT(((sp.a - sm.a) / (2 * h) - s.j).norm(), 1e-7);
    EXPECT_NEAR((sp.yaw_rate - sm.yaw_rate) / (2 * h), s.yaw_rate_dot, 1e-6);
    EXPECT_NEAR((sp.speed - sm.speed) / (2 * h), s.speed_dot, 1e-6);
  }
}

TEST(Reference, ArmCircleJointReferenceReproducesTask) {
  const Model m(default_description());
  ArmTask task;
  task.kind = ArmTask::Kind::kCircle;
  Eigen::VectorXd q0(3);
  q0 << 0.6, -0.8, 0.4;
  const ArmJointReference ref(m, task, q0, 1e-3, 2.0);
  for (double t : {0.0, 0.5, 1.234, 2.0}) {
    double q[3], qd[3], qdd[3];
    ref.sample(t, q, qd, qdd);
    Eigen::Vector3d p, v, a;
    task.sample(std::floor(t / 1e-3 + 1e-9) * 1e-3, &p, &v, &a);
    const Eigen::VectorXd qv = Eigen::Map<Eigen::VectorXd>(q, 3),
                          qdv = Eigen::Map<Eigen::VectorXd>(qd, 3),
                          qddv = Eigen::Map<Eigen::VectorXd>(qdd, 3);
    EXPECT_LT((end_effector_pose_arm(m, qv).translation() - p).head<2>().norm(), kIkRoundTripTol);
    const Eigen::MatrixXd J = arm_jacobian(m, qv);
    EXPECT_LT((J.topRows<2>() * qdv - v.head<2>()).norm(), 1e-10);
    const Eigen::Vector3d acc = J.topRows<3>() * qddv + arm_jacobian_dot_times_qdot(m, qv, qdv);
    EXPECT_LT((acc - a).head<2>().norm(), 1e-9);
  }
}

}  // namespace
}  // namespace plant
