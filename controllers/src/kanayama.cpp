#include "controllers/kanayama.hpp"

#include <cmath>

#include "plant/kinematics.hpp"
#include "plant/trig.hpp"

namespace controllers {

double wrap_angle(double a) {
  if (a > -M_PI && a <= M_PI) return a;  // the usual case, exact and without fmod
  const double two_pi = 2.0 * M_PI;
  a = std::fmod(a + M_PI, two_pi);
  if (a <= 0.0) a += two_pi;
  return a - M_PI;
}

PostureError posture_error(const plant::BaseReferenceSample& ref, double x, double y, double phi) {
  double s, c;
  plant::sin_cos(phi, &s, &c);
  const double dx = ref.p.x() - x, dy = ref.p.y() - y;
  PostureError e;
  e.e_x = c * dx + s * dy;
  e.e_y = -s * dx + c * dy;
  e.e_th = wrap_angle(ref.heading - phi);
  return e;
}

Eigen::Vector2d kanayama_command(const KanayamaGains& g, const plant::BaseReferenceSample& ref,
                                 const PostureError& e) {
  const double v_r = ref.speed, w_r = ref.yaw_rate;
  double s, c;
  plant::sin_cos(e.e_th, &s, &c);
  return {v_r * c + g.k_x * e.e_x, w_r + v_r * (g.k_y * e.e_y + g.k_th * s)};
}

void update_wheel_reference(const plant::Model& model, const KanayamaGains& gains,
                            const plant::BaseReferenceSample& ref, const plant::VecQ& q, double T,
                            bool finite_difference, WheelReference& w) {
  const PostureError e = posture_error(ref, q(0), q(1), q(2));
  set_wheel_command(model, kanayama_command(gains, ref, e), ref, q, T, finite_difference, w);
}

void set_wheel_command(const plant::Model& model, const Eigen::Vector2d& twist,
                       const plant::BaseReferenceSample& ref, const plant::VecQ& q, double T,
                       bool finite_difference, WheelReference& w) {
  w.twist = twist;
  w.rate_prev = w.rate;
  w.rate = plant::wheel_rates(model, w.twist(0), w.twist(1));
  if (!w.initialised) {
    w.angle = Eigen::Vector2d(q(3), q(4));
    w.rate_prev = w.rate;
    w.initialised = true;
  } else {
    w.angle += T * w.rate;
  }
  if (finite_difference) {
    w.accel = (w.rate - w.rate_prev) / T;
  } else {
    w.accel = plant::wheel_rates(model, ref.speed_dot, ref.yaw_rate_dot);
  }
}

}  // namespace controllers
