// Disturbances of the seed's robustness tests (section 4.2, Table 2): wind gusts on the base,
// a friction map along the path (tile -> carpet -> sand), a payload at the end effector (see
// Model::with_payload) and Gaussian sensor noise. All are deterministic functions of their
// parameters, time, state and (for random parts) an explicit seed.
//
// Thread safety: the structs are plain values; evaluation functions are pure.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/random.hpp"
#include "plant/data.hpp"
#include "plant/model.hpp"

namespace plant {

/// Horizontal wind acting on the base as quadratic drag at the model's centre of pressure:
///   F = 1/2 rho Cd A |v_rel| v_rel,   v_rel = v_wind(t) - v_base   (world frame, N).
/// The wind speed follows a gust profile around `mean_speed` (the seed's case: 5 m/s).
struct Wind {
  enum class Profile {
    kConstant,        ///< u(t) = mean
    kSine,            ///< u(t) = mean + amplitude sin(2 pi t / period)
    kOneMinusCosine,  ///< discrete gust: mean + amplitude/2 (1 - cos(2 pi (t - start)/period)) on
                      ///< [start, start+period]
    kRandom           ///< mean + sum of 8 sinusoids with seeded phases, RMS = amplitude / sqrt(2)
  };
  double mean_speed = 5.0;      ///< m/s
  double direction = M_PI / 2;  ///< rad, direction the wind blows towards (world, CCW from x)
  Profile profile = Profile::kOneMinusCosine;
  double gust_amplitude = 0.0;  ///< m/s
  double gust_period = 1.0;     ///< s
  double gust_start = 0.0;      ///< s
  double air_density = 1.225;   ///< kg/m^3
  std::uint64_t seed = 0;       ///< for kRandom

  /// Wind velocity in the world frame at time t (m/s).
  Eigen::Vector2d velocity(double t) const;
};

/// Friction map: strips of surface with their own rolling resistance, bounded by lines
/// perpendicular to `direction`. Each wheel's contact point (axle midpoint -/+ half_track
/// along y_B) is projected on `direction` from `origin` to find the strip under that wheel, so
/// a boundary that the path crosses at an angle (or a map whose direction is across the path:
/// split friction) acts on the two wheels differently. The resisting torque on each wheel is
///   tau = c_rr (m g / 2) r tanh(theta_dot / eps) + viscous theta_dot   (N m),
/// with c_rr the dimensionless rolling-resistance coefficient and m the model's total mass.
struct Surface {
  std::string name;
  double start = 0.0;               ///< m along the path
  double end = 0.0;                 ///< m along the path (> start)
  double rolling_resistance = 0.0;  ///< c_rr, dimensionless
  double viscous = 0.0;             ///< N m s/rad per wheel
};
struct SurfaceMap {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  ///< unit vector
  std::vector<Surface> surfaces;     ///< ordered, non-overlapping; outside them: nearest one
  double smoothing_velocity = 0.01;  ///< eps, rad/s

  /// The seed's tile -> carpet -> sand run, 5 m each along world x. Coefficients are typical
  /// literature values (tile 0.010, carpet 0.030, sand 0.150; the seed gives none).
  static SurfaceMap seed_tile_carpet_sand();
  /// Index of the surface under path coordinate s (nearest segment outside the map).
  int surface_index(double s) const;
};

/// Gaussian white noise on the measured state, per channel group (standard deviations).
struct SensorNoise {
  double position = 0.0;     ///< m, on x and y
  double heading = 0.0;      ///< rad, on phi
  double wheel_angle = 0.0;  ///< rad
  double joint_angle = 0.0;  ///< rad
  double wheel_rate = 0.0;   ///< rad/s
  double joint_rate = 0.0;   ///< rad/s
  bool any() const;
};

/// Adds noise to a measurement in place (q: nq, eta: nv), drawing from `rng`.
void add_sensor_noise(const Model& model, const SensorNoise& noise, common::Rng& rng, VecQ& q,
                      VecV& eta);

/// Everything state- and time-dependent that acts on the plant from outside.
struct Environment {
  bool has_wind = false;
  Wind wind{};
  bool has_surface = false;
  SurfaceMap surface{};
  /// Constant world-frame force on the end effector (N), e.g. a push; zero by default.
  Eigen::Vector3d end_effector_force = Eigen::Vector3d::Zero();
};

/// Generalised external force (nv) of the environment at time t and state (q, eta): wind
/// drag on the base, surface rolling resistance on the wheels, end-effector force.
void environment_forces(const Model& model, Data& data, const Environment& env, double t,
                        const VecQ& q, const VecV& eta, VecV& Q);

/// Callable adaptor for plant::step().
struct EnvironmentForces {
  const Model* model;
  Data* data;
  const Environment* env;
  void operator()(double t, const VecQ& q, const VecV& eta, VecV& Q) const {
    environment_forces(*model, *data, *env, t, q, eta, Q);
  }
};

}  // namespace plant
