// General joint frames (origin, axis, revolute or prismatic, fixed tail): the plant's recursive
// and Lagrangian paths against an independent spatial-vector implementation (Featherstone's
// CRBA and RNEA in tests/support/rigid_body_reference.hpp), the DH path against the same arm
// written as general frames, the Jacobian against a difference of the forward kinematics, and
// energy conservation with prismatic joints.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <vector>

#include "../support/rigid_body_reference.hpp"
#include "common/random.hpp"
#include "plant/dynamics.hpp"
#include "plant/integrator.hpp"
#include "plant/kinematics.hpp"
#include "plant/model.hpp"

namespace plant {
namespace {

constexpr double kReferenceTol = 1e-10;  // relative, two exact algorithms in double
constexpr double kFiniteDifferenceTol = 1e-7;

double rel_err(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

Eigen::Isometry3d random_pose(common::Rng& rng, double reach) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(rng.uniform(-reach, reach), rng.uniform(-reach, reach),
                                    rng.uniform(-reach, reach));
  T.linear() = rotation_from_rpy(
      Eigen::Vector3d(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)));
  return T;
}

Eigen::Matrix3d random_inertia(common::Rng& rng) {
  // Principal moments of a body: (b + c, a + c, a + b) with a, b, c >= 0 (second moments).
  const double a = rng.uniform(0.001, 0.02), b = rng.uniform(0.001, 0.02),
               c = rng.uniform(0.001, 0.02);
  const Eigen::Matrix3d Q = rotation_from_rpy(
      Eigen::Vector3d(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)));
  Eigen::Matrix3d I = Q * Eigen::Vector3d(b + c, a + c, a + b).asDiagonal() * Q.transpose();
  return 0.5 * (I + I.transpose());
}

// A random chain of general joints: random origins, unit axes, joint types (revolute and
// prismatic mixed, the first `prismatic` pattern given by bit i of `mask`), DH tails, fixed
// tails, offsets, masses, CoMs and physical inertia tensors.
ModelDescription random_general_arm(int n, std::uint64_t seed, bool fixed_base, unsigned mask) {
  common::Rng rng(seed);
  ModelDescription d = default_description();
  d.name = "general";
  d.fixed_base = fixed_base;
  d.mount = random_pose(rng, 0.2);
  d.links.clear();
  for (int i = 0; i < n; ++i) {
    Link l;
    l.name = "joint_" + std::to_string(i);
    l.type = (mask >> i) & 1u ? JointType::prismatic : JointType::revolute;
    l.origin = random_pose(rng, 0.2);
    l.axis =
        Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized();
    l.a = rng.uniform(-0.1, 0.1);
    l.alpha = rng.uniform(-1, 1);
    l.d = rng.uniform(-0.1, 0.1);
    l.theta_offset = rng.uniform(-0.5, 0.5);
    if (i % 2 == 1) l.after = random_pose(rng, 0.1);
    l.armature = i % 3 == 0 ? rng.uniform(0.0, 0.2) : 0.0;
    l.mass = rng.uniform(0.2, 3.0);
    l.com = Eigen::Vector3d(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1));
    l.inertia = random_inertia(rng);
    l.torque_limit = 50;
    d.links.push_back(l);
  }
  return d;
}

Eigen::Isometry3d dh_tail(const Link& l) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(l.a, 0.0, l.d));
  T.rotate(Eigen::AngleAxisd(l.alpha, Eigen::Vector3d::UnitX()));
  return T;
}

// The same fixed-base chain in the reference's terms: body frame i = T_{i-1} origin motion
// (DH tail and fixed tail), the mount folded into the first origin, q shifted by the offsets.
std::vector<reference::Body> reference_chain(const Model& m) {
  std::vector<reference::Body> bodies;
  for (int i = 0; i < m.num_links(); ++i) {
    const Link& l = m.link(i);
    reference::Body b;
    b.origin = i == 0 ? m.mount() * l.origin : l.origin;
    b.axis = l.axis;
    b.type =
        l.type == JointType::prismatic ? reference::Joint::prismatic : reference::Joint::revolute;
    b.after = dh_tail(l) * l.after;
    b.mass = l.mass;
    b.com = l.com;
    b.inertia = l.inertia;
    bodies.push_back(b);
  }
  return bodies;
}

Eigen::VectorXd with_offsets(const Model& m, const Eigen::VectorXd& q) {
  Eigen::VectorXd r = q;
  for (int i = 0; i < m.num_links(); ++i) r(i) += m.link(i).theta_offset;
  return r;
}

TEST(JointFrames, FixedBaseDynamicsMatchIndependentSpatialAlgorithms) {
  common::Rng rng(7);
  double worst_M = 0.0, worst_h = 0.0, worst_tau = 0.0;
  for (unsigned mask : {0u, 0b101u, 0b110010u, 0b111111u}) {
    const Model m(random_general_arm(6, 100 + mask, true, mask));
    const std::vector<reference::Body> chain = reference_chain(m);
    const Eigen::Vector3d g(0.0, 0.0, -m.gravity());
    Data data(m);
    for (int trial = 0; trial < 20; ++trial) {
      VecQ q(6);
      VecV qd(6), qdd(6);
      for (int i = 0; i < 6; ++i) {
        q(i) = rng.uniform(-3, 3);
        qd(i) = rng.uniform(-3, 3);
        qdd(i) = rng.uniform(-3, 3);
      }
      const Eigen::VectorXd qr = with_offsets(m, q);
      // The reference has no drives: the armature is added on the diagonal, as a constant
      // inertia of each joint's own coordinate.
      Eigen::VectorXd armature(6);
      for (int i = 0; i < 6; ++i) armature(i) = m.link(i).armature;
      const Eigen::MatrixXd M_ref =
          reference::mass_matrix(chain, qr) + Eigen::MatrixXd(armature.asDiagonal());
      const Eigen::VectorXd h_ref =
          reference::inverse_dynamics(chain, qr, qd, Eigen::VectorXd::Zero(6), g);
      const Eigen::VectorXd tau_ref = reference::inverse_dynamics(chain, qr, qd, qdd, g) +
                                      Eigen::VectorXd(armature.cwiseProduct(Eigen::VectorXd(qdd)));
      worst_M = std::max(worst_M, rel_err(reduced_mass_matrix(m, data, q), M_ref));
      worst_h = std::max(worst_h, rel_err(nonlinear_effects(m, data, q, qd), h_ref));
      worst_tau = std::max(worst_tau, rel_err(inverse_dynamics(m, data, q, qd, qdd), tau_ref));
      const ReducedTerms L = reduced_terms_lagrangian(m, q, qd);
      EXPECT_LT(rel_err(L.Mbar, M_ref), kReferenceTol) << "mask " << mask;
      EXPECT_LT(rel_err(L.Cbar * qd + L.Gbar, h_ref), kReferenceTol) << "mask " << mask;
    }
  }
  EXPECT_LT(worst_M, kReferenceTol);
  EXPECT_LT(worst_h, kReferenceTol);
  EXPECT_LT(worst_tau, kReferenceTol);
  std::cout << "general joints vs spatial reference: M " << worst_M << ", C qd + G " << worst_h
            << ", tau " << worst_tau << "\n";
}

TEST(JointFrames, MobileBaseRecursiveAndLagrangianPathsAgree) {
  common::Rng rng(8);
  const Model m(random_general_arm(5, 21, false, 0b01010u));
  Data data(m);
  for (int trial = 0; trial < 20; ++trial) {
    VecQ q(m.nq());
    VecV eta(m.nv());
    for (int i = 0; i < m.nq(); ++i) q(i) = rng.uniform(-3, 3);
    for (int i = 0; i < m.nv(); ++i) eta(i) = rng.uniform(-4, 4);
    const ReducedTerms L = reduced_terms_lagrangian(m, q, eta);
    EXPECT_LT(rel_err(reduced_mass_matrix(m, data, q), L.Mbar), kReferenceTol);
    EXPECT_LT(rel_err(nonlinear_effects(m, data, q, eta), L.Cbar * eta + L.Gbar), kReferenceTol);
    const Eigen::MatrixXd M = data.Mbar;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  }
}

// A standard-DH arm (fast path) and the same arm written as general frames: joint i's origin is
// link i-1's DH tail F, the last link keeps its tail as `after`, and the inertial data of the
// others move to the new link frames (the DH frame is F in them). Joints 2.. also turn their
// joint frame by Q = Rx(pi/2) with the axis Q' z and after = Q' (...): the same joint.
TEST(JointFrames, DhArmWrittenAsGeneralFramesHasTheSameDynamics) {
  ModelDescription dh = default_description();
  ModelDescription gen = dh;
  const int n = static_cast<int>(dh.links.size());
  const Eigen::Matrix3d Q =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int i = 0; i < n; ++i) {
    const Link& l = dh.links[static_cast<size_t>(i)];
    Link& g = gen.links[static_cast<size_t>(i)];
    const Eigen::Isometry3d F = dh_tail(l);
    g.a = g.alpha = g.d = 0.0;
    g.origin =
        i == 0 ? Eigen::Isometry3d::Identity() : dh_tail(dh.links[static_cast<size_t>(i - 1)]);
    g.after = i + 1 == n ? F : Eigen::Isometry3d::Identity();
    if (i + 1 < n) {
      g.com = F * l.com;
      g.inertia = F.linear() * l.inertia * F.linear().transpose();
    }
    if (i > 0) {
      g.origin.rotate(Q);
      g.axis = Q.transpose() * Eigen::Vector3d::UnitZ();
      g.after.prerotate(Q.transpose());
    }
  }
  const Model a(dh), b(gen);
  ASSERT_TRUE(a.standard_dh(0));
  ASSERT_TRUE(b.standard_dh(0));
  ASSERT_FALSE(b.standard_dh(1));
  Data da(a), db(b);
  common::Rng rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    VecQ q(a.nq());
    VecV eta(a.nv());
    for (int i = 0; i < a.nq(); ++i) q(i) = rng.uniform(-3, 3);
    for (int i = 0; i < a.nv(); ++i) eta(i) = rng.uniform(-4, 4);
    EXPECT_LT(rel_err(reduced_mass_matrix(b, db, q), reduced_mass_matrix(a, da, q)), 1e-13);
    EXPECT_LT(rel_err(nonlinear_effects(b, db, q, eta), nonlinear_effects(a, da, q, eta)), 1e-13);
    EXPECT_LT((end_effector_pose_world(b, q).matrix() - end_effector_pose_world(a, q).matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-14);
  }
}

TEST(JointFrames, JacobianMatchesDifferenceOfForwardKinematics) {
  const Model m(random_general_arm(6, 31, true, 0b100110u));
  common::Rng rng(10);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd q(6), qd(6);
    for (int i = 0; i < 6; ++i) {
      q(i) = rng.uniform(-2, 2);
      qd(i) = rng.uniform(-2, 2);
    }
    const Eigen::MatrixXd J = arm_jacobian(m, q);
    const double h = 1e-6;
    for (int j = 0; j < 6; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp(j) += h;
      qm(j) -= h;
      const Eigen::Isometry3d Tp = end_effector_pose_arm(m, qp), Tm = end_effector_pose_arm(m, qm);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      const Eigen::Matrix3d dR = (Tp.linear() - Tm.linear()) / (2 * h);
      const Eigen::Matrix3d W = dR * end_effector_pose_arm(m, q).linear().transpose();
      const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
      EXPECT_LT((J.block<3, 1>(0, j) - v).norm(), kFiniteDifferenceTol) << "joint " << j;
      EXPECT_LT((J.block<3, 1>(3, j) - w).norm(), kFiniteDifferenceTol) << "joint " << j;
    }
    // J_dot q_dot: difference of J along q_dot.
    const double h2 = 1e-6;
    const Eigen::Vector3d jd =
        (arm_jacobian(m, q + h2 * qd) - arm_jacobian(m, q - h2 * qd)).topRows<3>() * qd / (2 * h2);
    EXPECT_LT((arm_jacobian_dot_times_qdot(m, q, qd) - jd).norm(), 1e-6);
  }
}

TEST(JointFrames, PassiveEnergyIsConservedWithPrismaticJoints) {
  for (bool fixed : {true, false}) {
    ModelDescription d = random_general_arm(4, 41, fixed, 0b0110u);
    d.base.wheel_friction = Friction{};
    for (Link& l : d.links) l.friction = Friction{};
    const Model m(d);
    Data data(m);
    State s = zero_state(m);
    for (int i = 0; i < m.nv(); ++i) s.eta(i) = 0.8 - 0.3 * i;
    const VecV tau = VecV::Zero(m.nv());
    auto energy = [&] {
      return kinetic_energy(m, data, s.q, s.eta) + potential_energy(m, data, s.q);
    };
    const double e0 = energy();
    double worst = 0.0;
    for (int k = 0; k < 5000; ++k) {
      step(m, data, Integrator::kRk4, 1e-4, s, tau);
      if (k % 100 == 99) worst = std::max(worst, std::abs(energy() - e0) / std::abs(e0));
    }
    EXPECT_LT(worst, 1e-8) << (fixed ? "fixed" : "mobile");
    EXPECT_GT(std::abs(s.q(m.arm_q_offset() + 1)), 0.05) << "the prismatic joint moves";
  }
}

TEST(JointFrames, InvalidFramesAreReportedWithTheirField) {
  ModelDescription d = random_general_arm(2, 51, false, 0u);
  d.links[0].axis = Eigen::Vector3d(1.0, 1.0, 0.0);
  d.links[1].origin.linear() = 2.0 * Eigen::Matrix3d::Identity();
  d.links[1].name = "R";  // its effort would be called tau_R, the right wheel's
  const std::vector<ModelIssue> issues = validate(d);
  auto has = [&](const std::string& path) {
    for (const ModelIssue& i : issues)
      if (i.path == path) return true;
    return false;
  };
  EXPECT_TRUE(has("/arm/links/0/axis"));
  EXPECT_TRUE(has("/arm/links/1/origin"));
  EXPECT_TRUE(has("/arm/links/1/name"));
  // A name that is an unnamed joint's effort number (tau_2) clashes too; on a fixed base the
  // base's coordinate names are free.
  ModelDescription e = random_general_arm(2, 52, true, 0u);
  e.links[0].name = "2";
  e.links[1].name = "";
  EXPECT_FALSE(validate(e).empty());
  e.links[0].name = "x";
  EXPECT_TRUE(validate(e).empty());
  e.fixed_base = false;
  EXPECT_FALSE(validate(e).empty());
}

}  // namespace
}  // namespace plant
