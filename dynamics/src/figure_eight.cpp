#include "sprr/dynamics/figure_eight.h"

#include <cmath>

namespace sprr::dynamics {

FigureEight FigureEight::WithTopSpeed(double half_width_m, double max_speed_mps) {
  FigureEight curve;
  curve.half_width_m = half_width_m;
  curve.rate_radps = max_speed_mps / (std::sqrt(2.0) * half_width_m);
  return curve;
}

double FigureEight::TopSpeed() const { return std::sqrt(2.0) * half_width_m * rate_radps; }

Reference FigureEight::At(double t_s) const {
  const double a = half_width_m;
  const double w = rate_radps;
  const double s1 = std::sin(w * t_s), c1 = std::cos(w * t_s);
  const double s2 = std::sin(2.0 * w * t_s), c2 = std::cos(2.0 * w * t_s);
  Reference r;
  r.p_world = center_world + Eigen::Vector3d(a * s1, 0.5 * a * s2, 0.0);
  r.v_world = {a * w * c1, a * w * c2, 0.0};
  r.a_world = {-a * w * w * s1, -2.0 * a * w * w * s2, 0.0};
  r.j_world = {-a * w * w * w * c1, -4.0 * a * w * w * w * c2, 0.0};
  r.yaw_rad = yaw_amplitude_rad * s1;
  r.yaw_rate_radps = yaw_amplitude_rad * w * c1;
  return r;
}

}  // namespace sprr::dynamics
