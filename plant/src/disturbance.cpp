#include "plant/disturbance.hpp"

#include <cmath>

#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"
#include "plant/trig.hpp"

namespace plant {

Eigen::Vector2d Wind::velocity(double t) const {
  double u = mean_speed;
  const double two_pi = 2.0 * M_PI;
  switch (profile) {
    case Profile::kConstant:
      break;
    case Profile::kSine:
      u += gust_amplitude * std::sin(two_pi * t / gust_period);
      break;
    case Profile::kOneMinusCosine:
      if (t >= gust_start && t <= gust_start + gust_period)
        u += 0.5 * gust_amplitude * (1.0 - std::cos(two_pi * (t - gust_start) / gust_period));
      break;
    case Profile::kRandom: {
      // Eight sinusoids at harmonics of 1/period with seeded phases, each of amplitude
      // a/sqrt(8): RMS a/sqrt(2) like a sine of amplitude a. Deterministic in (seed, t).
      common::Rng rng(seed);
      const double a = gust_amplitude / std::sqrt(8.0);
      for (int k = 1; k <= 8; ++k) {
        const double phase = two_pi * rng.uniform();
        u += a * std::sin(two_pi * k * t / gust_period + phase);
      }
      break;
    }
  }
  double s, c;
  sin_cos(direction, &s, &c);
  return u * Eigen::Vector2d(c, s);
}

SurfaceMap SurfaceMap::seed_tile_carpet_sand() {
  SurfaceMap m;
  m.surfaces = {{"tile", 0.0, 5.0, 0.010, 0.0},
                {"carpet", 5.0, 10.0, 0.030, 0.02},
                {"sand", 10.0, 15.0, 0.150, 0.10}};
  return m;
}

int SurfaceMap::surface_index(double s) const {
  if (surfaces.empty()) return -1;
  for (size_t i = 0; i < surfaces.size(); ++i)
    if (s >= surfaces[i].start && s < surfaces[i].end) return static_cast<int>(i);
  return s < surfaces.front().start ? 0 : static_cast<int>(surfaces.size()) - 1;
}

bool SensorNoise::any() const {
  return position > 0 || heading > 0 || wheel_angle > 0 || joint_angle > 0 || wheel_rate > 0 ||
         joint_rate > 0;
}

void add_sensor_noise(const Model& model, const SensorNoise& noise, common::Rng& rng, VecQ& q,
                      VecV& eta) {
  const int qa = model.arm_q_offset(), va = model.arm_v_offset();
  if (!model.fixed_base()) {
    q(0) += noise.position * rng.normal();
    q(1) += noise.position * rng.normal();
    q(2) += noise.heading * rng.normal();
    q(3) += noise.wheel_angle * rng.normal();
    q(4) += noise.wheel_angle * rng.normal();
    eta(0) += noise.wheel_rate * rng.normal();
    eta(1) += noise.wheel_rate * rng.normal();
  }
  for (int i = 0; i < model.num_links(); ++i) {
    q(qa + i) += noise.joint_angle * rng.normal();
    eta(va + i) += noise.joint_rate * rng.normal();
  }
}

void environment_forces(const Model& model, Data& data, const Environment& env, double t,
                        const VecQ& q, const VecV& eta, VecV& Q) {
  Q.setZero(model.nv());
  if (!model.fixed_base()) {
    const BaseParams& b = model.base();
    if (env.has_wind) {
      const Eigen::Vector2d tw = base_twist(model, eta(0), eta(1));
      double s, c;
      sin_cos(q(2), &s, &c);
      // Velocity of the centre of pressure (world, horizontal).
      const Eigen::Vector3d& cp = b.centre_of_pressure;
      const Eigen::Vector2d v_cp_B(tw(0) - tw(1) * cp.y(), tw(1) * cp.x());
      const Eigen::Vector2d v_cp(c * v_cp_B.x() - s * v_cp_B.y(), s * v_cp_B.x() + c * v_cp_B.y());
      const Eigen::Vector2d v_rel = env.wind.velocity(t) - v_cp;
      const Eigen::Vector2d F =
          0.5 * env.wind.air_density * b.drag_coefficient * b.frontal_area * v_rel.norm() * v_rel;
      VecV Qw;
      base_point_force(model, q, cp, Eigen::Vector3d(F.x(), F.y(), 0.0), Qw);
      Q += Qw;
    }
    if (env.has_surface && !env.surface.surfaces.empty()) {
      double s, c;
      sin_cos(q(2), &s, &c);
      const double normal = 0.5 * model.total_mass() * model.gravity();
      for (int k = 0; k < 2; ++k) {
        // The surface under this wheel's contact point: right wheel (k = 0) at y_B = -b, left
        // at +b, so a wheel meets a boundary the other has not reached yet.
        const double side = k == 0 ? -b.half_track : b.half_track;
        const Eigen::Vector2d contact(q(0) - side * s, q(1) + side * c);
        const double s_path = env.surface.direction.dot(contact - env.surface.origin);
        const Surface& surf =
            env.surface.surfaces[static_cast<size_t>(env.surface.surface_index(s_path))];
        Q(k) -= surf.rolling_resistance * normal * b.wheel_radius *
                    tanh_fast(eta(k) / env.surface.smoothing_velocity) +
                surf.viscous * eta(k);
      }
    }
  }
  if (model.num_links() > 0 && !env.end_effector_force.isZero(0.0)) {
    VecV Qe;
    end_effector_force(model, data, q, env.end_effector_force, Qe);
    Q += Qe;
  }
}

}  // namespace plant
