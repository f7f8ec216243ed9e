// Closed loop through the actuator and sensor chains: a PD on one joint (J q'' = tau + d, the
// joint axis vertical so gravity exerts no torque) with a transport delay of D control periods
// loses stability at the proportional gain where the exact sampled model of the loop (double
// integrator under zero-order hold, D delayed commands) has an eigenvalue on the unit circle;
// rollouts 10 % below that gain settle and 10 % above it diverge. The same holds for a
// measurement delay of D periods.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "controllers/controller.hpp"
#include "tuner/rollout.hpp"

namespace tuner {
namespace {

constexpr double kT = 1e-3;      // s, control period = plant step
constexpr double kJ = 1.0 / 12;  // kg m^2, a 1 kg, 0.5 m rod about its end
constexpr double kKd = 0.5;      // N m s/rad
constexpr int kDelay = 10;       // control periods

plant::Model one_joint() {
  plant::ModelDescription d;
  d.fixed_base = true;
  plant::Link l;
  l.a = 0.5;
  l.mass = 1.0;
  l.com = Eigen::Vector3d(-0.25, 0, 0);
  l.inertia = Eigen::Vector3d(1e-6, 1.0 / 48, 1.0 / 48).asDiagonal();
  l.friction = plant::Friction{0.0, 0.0, 0.01};  // no friction (smoothing velocity unused)
  d.links = {l};
  return plant::Model(d);
}

// Spectral radius of x_k+1 = A x_k, x = [q, v, c_k-1 .. c_k-D], u_k = c_k-D, c_k = -kp q - kd v.
double spectral_radius(double kp, double kd, int D) {
  const int n = 2 + D;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  A(0, 0) = 1;
  A(0, 1) = kT;
  A(1, 1) = 1;
  A(0, n - 1) = kT * kT / (2 * kJ);
  A(1, n - 1) = kT / kJ;
  A(2, 0) = -kp;
  A(2, 1) = -kd;
  for (int i = 3; i < n; ++i) A(i, i - 1) = 1;
  return Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
}

double critical_gain(double kd, int D) {
  double lo = 1e-2, hi = 1e5;  // stable at lo, unstable at hi (checked by the caller)
  for (int i = 0; i < 200; ++i) {
    const double mid = std::sqrt(lo * hi);
    (spectral_radius(mid, kd, D) < 1.0 ? lo : hi) = mid;
  }
  return lo;
}

// Largest |q - q_final estimate| over the last 0.5 s against the 0.5 s after the transient:
// < 1 settles, > 1 grows. Returns +inf when the rollout left its bounds (diverged).
double envelope_growth(double kp, const Scenario& scenario) {
  const plant::Model model = one_joint();
  controllers::ControllerSettings cs;
  cs.control_period = kT;
  cs.pid_feedforward = controllers::Feedforward::kNone;
  auto pid = controllers::make_controller("pid", model, cs);
  controllers::Params p = pid->default_params();
  p.values[static_cast<size_t>(pid->parameter_index("kp_arm"))] = kp;
  p.values[static_cast<size_t>(pid->parameter_index("ki_arm"))] = 0.0;
  p.values[static_cast<size_t>(pid->parameter_index("kd_arm"))] = kKd;
  ReferenceSpec ref;
  ref.arm.kind = plant::ArmTask::Kind::kHold;
  ref.arm.centre = Eigen::Vector3d(0.5, 0.0, 0.0);
  ref.arm_ik_guess = Eigen::VectorXd::Constant(1, 0.1);
  SimulationSettings s;
  s.dt = s.control_period = kT;
  s.duration = 6.0;
  s.max_joint_error = 1.0;
  Trace tr;
  const RolloutResult r = rollout(model, *pid, p, scenario, ref, s, &tr);
  if (!r.completed()) return std::numeric_limits<double>::infinity();
  const double q_final = scenario.input_disturbance(0) / kp;  // PD offset e = d / kp
  auto peak = [&](double t0, double t1) {
    double m = 0.0;
    for (int k = 0; k < tr.samples; ++k)
      if (tr.t[static_cast<size_t>(k)] >= t0 && tr.t[static_cast<size_t>(k)] < t1)
        m = std::max(m, std::abs(tr.q(0, k) - q_final));
    return m;
  };
  return peak(5.5, 6.0) / peak(0.5, 1.0);
}

Scenario disturbed() {
  Scenario sc;
  sc.input_disturbance = Eigen::VectorXd::Constant(1, 0.05);  // a 0.05 N m step at t = 0
  return sc;
}

TEST(DelayMargin, PdLosesStabilityAtTheGainTheSampledModelPredicts) {
  ASSERT_LT(spectral_radius(1e-2, kKd, kDelay), 1.0);
  ASSERT_GT(spectral_radius(1e5, kKd, kDelay), 1.0);
  const double kc = critical_gain(kKd, kDelay);
  // With a delay of one period the same loop is stable well above kc: the delay sets it.
  EXPECT_LT(spectral_radius(1.1 * kc, kKd, 1), 1.0);
  Scenario actuated = disturbed();
  actuated.actuation.joints.delay = kDelay;
  EXPECT_LT(envelope_growth(0.9 * kc, actuated), 1.0) << "kc = " << kc;
  EXPECT_GT(envelope_growth(1.1 * kc, actuated), 1.0) << "kc = " << kc;
  Scenario sensed = disturbed();
  sensed.sensing.joints.delay = kDelay;  // a measurement delay is the same loop delay
  sensed.sensing.predict_delay = false;  // (the estimator's prediction would shorten it)
  EXPECT_LT(envelope_growth(0.9 * kc, sensed), 1.0) << "kc = " << kc;
  EXPECT_GT(envelope_growth(1.1 * kc, sensed), 1.0) << "kc = " << kc;
  // The shared estimator's prediction (q + d T q_dot) takes most of the measurement delay out
  // of the loop: the same gain then settles.
  Scenario predicted = sensed;
  predicted.sensing.predict_delay = true;
  EXPECT_LT(envelope_growth(1.1 * kc, predicted), 1.0) << "kc = " << kc;
  // The ideal loop at 1.1 kc settles.
  EXPECT_LT(envelope_growth(1.1 * kc, disturbed()), 1.0);
}

}  // namespace
}  // namespace tuner
