#pragma once
// An analytic figure-eight reference (lemniscate of Gerono) for tests and the `dynamics`
// benchmark: a smooth, periodic, C-infinity curve with closed-form derivatives.

#include <Eigen/Core>

#include "sprr/dynamics/controller.h"

namespace sprr::dynamics {

/// p(t) = c + (a sin(w t), (a/2) sin(2 w t), 0), yaw(t) = yaw_amp sin(w t).
/// Speed |v|^2 = a^2 w^2 (cos^2(w t) + cos^2(2 w t)) peaks at sqrt(2) a w at t = 0.
struct FigureEight {
  Eigen::Vector3d center_world{0.0, 0.0, 1.5};
  double half_width_m = 2.0;                ///< a
  double rate_radps = 0.35355339059327373;  ///< w: sqrt(2) a w = 1 m/s for a = 2 m
  double yaw_amplitude_rad = 0.3;

  /// The curve with the given half width whose top speed is max_speed_mps.
  static FigureEight WithTopSpeed(double half_width_m, double max_speed_mps);
  double TopSpeed() const;
  /// Position, velocity, acceleration, jerk, yaw, yaw rate at t_s.
  Reference At(double t_s) const;
};

}  // namespace sprr::dynamics
