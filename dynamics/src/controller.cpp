#include "sprr/dynamics/controller.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sprr::dynamics {
namespace {

constexpr double kInvSqrt2 = 0.70710678118654752440;
constexpr double kPi = 3.14159265358979323846;
// The tilt limit keeps at least this fraction of the weight as vertical force in the
// direction of F, so that a command to fall faster than gravity still has a defined b3.
constexpr double kMinVerticalForceFraction = 0.1;

Eigen::Vector3d Vee(const Eigen::Matrix3d& skew) { return {skew(2, 1), skew(0, 2), skew(1, 0)}; }

Eigen::Matrix3d Hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}

// Largest alpha in [0, 1] with lo <= base + alpha d <= hi, given lo <= base <= hi.
double MaxScale(const Eigen::Vector4d& base, const Eigen::Vector4d& d, double lo, double hi) {
  double alpha = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (d[i] > 0.0) {
      alpha = std::min(alpha, (hi - base[i]) / d[i]);
    } else if (d[i] < 0.0) {
      alpha = std::min(alpha, (lo - base[i]) / d[i]);
    }
  }
  return std::max(alpha, 0.0);
}

bool AllFinite(const QuadrotorState& s) {
  return s.p_world.allFinite() && s.v_world.allFinite() && s.q_world_body.coeffs().allFinite() &&
         s.omega_body_radps.allFinite() && s.rotor_speed_radps.allFinite();
}

}  // namespace

bool Reference::AllFinite() const {
  return p_world.allFinite() && v_world.allFinite() && a_world.allFinite() && j_world.allFinite() &&
         std::isfinite(yaw_rad) && std::isfinite(yaw_rate_radps);
}

Reference Reference::Extrapolated(double tau_s) const {
  Reference r = *this;
  const double t2 = tau_s * tau_s;
  r.p_world = p_world + v_world * tau_s + a_world * (0.5 * t2) + j_world * (t2 * tau_s / 6.0);
  r.v_world = v_world + a_world * tau_s + j_world * (0.5 * t2);
  r.a_world = a_world + j_world * tau_s;
  r.yaw_rad = yaw_rad + yaw_rate_radps * tau_s;
  return r;
}

Reference Reference::Hold(const Eigen::Vector3d& p_world, double yaw_rad) {
  Reference r;
  r.p_world = p_world;
  r.yaw_rad = yaw_rad;
  return r;
}

DesiredAttitude AttitudeFromForce(const Eigen::Vector3d& force_world_N,
                                  const Eigen::Vector3d& force_rate_world_Nps, double yaw_rad,
                                  double yaw_rate_radps) {
  DesiredAttitude out;
  const double force_norm = force_world_N.norm();
  const Eigen::Vector3d b3 = force_world_N / force_norm;
  const Eigen::Vector3d b1_c(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  const Eigen::Vector3d b2 = b3.cross(b1_c).normalized();
  const Eigen::Vector3d b1 = b2.cross(b3);
  out.R_world_body.col(0) = b1;
  out.R_world_body.col(1) = b2;
  out.R_world_body.col(2) = b3;
  const Eigen::Vector3d h = (force_rate_world_Nps - b3.dot(force_rate_world_Nps) * b3) / force_norm;
  out.omega_body_radps = {-h.dot(b2), h.dot(b1), yaw_rate_radps * b3.z()};
  return out;
}

ControllerGains ControllerGains::ForAirframe(const QuadrotorParams& params,
                                             double position_bw_radps, double position_damping,
                                             const Eigen::Vector3d& attitude_bw_radps,
                                             const Eigen::Vector3d& attitude_damping) {
  ControllerGains g;
  const double m = params.mass_kg;
  g.k_position_N_per_m.setConstant(m * position_bw_radps * position_bw_radps);
  g.k_velocity_Ns_per_m.setConstant(2.0 * position_damping * m * position_bw_radps);
  const Eigen::Vector3d inertia = params.Inertia();
  g.k_attitude_Nm_per_rad = inertia.cwiseProduct(attitude_bw_radps.cwiseAbs2());
  g.k_body_rate_Nms_per_rad =
      2.0 * attitude_damping.cwiseProduct(inertia).cwiseProduct(attitude_bw_radps);
  return g;
}

void ControllerGains::Validate() const {
  const auto positive = [](const Eigen::Vector3d& k) {
    return k.allFinite() && (k.array() > 0.0).all();
  };
  if (!positive(k_position_N_per_m) || !positive(k_velocity_Ns_per_m) ||
      !positive(k_attitude_Nm_per_rad) || !positive(k_body_rate_Nms_per_rad)) {
    throw std::runtime_error("ControllerGains: every gain must be finite and > 0");
  }
  if (!(max_tilt_rad > 0.0 && max_tilt_rad <= 0.5 * kPi)) {
    throw std::runtime_error("ControllerGains: max_tilt_rad must be in (0, pi/2]");
  }
  if (!(tipped_over_tilt_rad > 0.0 && tipped_over_tilt_rad <= kPi)) {
    throw std::runtime_error("ControllerGains: tipped_over_tilt_rad must be in (0, pi]");
  }
  if (!(max_feedforward_tilt_rate_radps >= 0.0) ||
      !std::isfinite(max_feedforward_tilt_rate_radps)) {
    throw std::runtime_error(
        "ControllerGains: max_feedforward_tilt_rate_radps must be finite and >= 0");
  }
}

Mixer::Mixer(const QuadrotorParams& params) : params_(params) {
  params_.Validate();
  const double l = params_.arm_length_m * kInvSqrt2;
  const double c = params_.moment_ratio_m;
  // Columns: rotors 0..3 at 45, 135, 225, 315 deg; rows T, M_x = L sin(theta) f,
  // M_y = -L cos(theta) f, M_z = s c_tau f with s = (+1, -1, +1, -1).
  allocation_ << 1.0, 1.0, 1.0, 1.0,  //
      l, l, -l, -l,                   //
      -l, l, l, -l,                   //
      c, -c, c, -c;
  allocation_inverse_ = allocation_.inverse();
  const double k_f = params_.thrust_coeff_N_per_radps2;
  f_min_N_ = k_f * params_.rotor_speed_min_radps * params_.rotor_speed_min_radps;
  f_max_N_ = k_f * params_.rotor_speed_max_radps * params_.rotor_speed_max_radps;
}

Eigen::Vector4d Mixer::RotorSpeeds(double thrust_N, const Eigen::Vector3d& moment_body_Nm,
                                   bool* saturated) const {
  bool clipped = false;
  Eigen::Vector4d f;
  if (!std::isfinite(thrust_N) || !moment_body_Nm.allFinite()) {
    f.setConstant(f_min_N_);
    clipped = true;
  } else {
    const double thrust_clamped = std::clamp(thrust_N, 4.0 * f_min_N_, 4.0 * f_max_N_);
    clipped = thrust_clamped != thrust_N;
    Eigen::Vector4d f_roll_pitch = allocation_inverse_.middleCols<2>(1) * moment_body_Nm.head<2>();
    // Roll/pitch first: if their spread exceeds the rotor range, scale them to fit.
    const double spread_N = f_roll_pitch.maxCoeff() - f_roll_pitch.minCoeff();
    const double range_N = f_max_N_ - f_min_N_;
    if (spread_N > range_N) {
      f_roll_pitch *= range_N / spread_N;
      clipped = true;
    }
    // Then thrust: shift the collective by the least amount that brings every rotor inside.
    f = Eigen::Vector4d::Constant(0.25 * thrust_clamped) + f_roll_pitch;
    const double raise_N = std::max(f_min_N_ - f.minCoeff(), 0.0);
    const double lower_N = std::max(f.maxCoeff() - f_max_N_, 0.0);
    if (raise_N > 0.0 || lower_N > 0.0) {
      f.array() += raise_N - lower_N;
      f = f.cwiseMax(f_min_N_).cwiseMin(f_max_N_);  // round-off only
      clipped = true;
    }
    // Yaw last, scaled to what is left.
    const Eigen::Vector4d f_yaw = allocation_inverse_.col(3) * moment_body_Nm.z();
    const double alpha_yaw = MaxScale(f, f_yaw, f_min_N_, f_max_N_);
    clipped = clipped || alpha_yaw < 1.0;
    f += alpha_yaw * f_yaw;
  }
  if (saturated != nullptr) *saturated = clipped;
  const double k_f = params_.thrust_coeff_N_per_radps2;
  Eigen::Vector4d w;
  for (int i = 0; i < 4; ++i) {
    w[i] = std::clamp(std::sqrt(std::max(f[i], 0.0) / k_f), params_.rotor_speed_min_radps,
                      params_.rotor_speed_max_radps);
  }
  return w;
}

Eigen::Vector4d Mixer::Wrench(const Eigen::Vector4d& rotor_speed_radps) const {
  return allocation_ * (params_.thrust_coeff_N_per_radps2 * rotor_speed_radps.cwiseAbs2());
}

GeometricController::GeometricController(const QuadrotorParams& params,
                                         const ControllerGains& gains)
    : params_(params), gains_(gains), mixer_(params) {
  params_.Validate();
  gains_.Validate();
}

void GeometricController::Reset() { has_last_valid_ = false; }

Status GeometricController::Compute(const QuadrotorState& state, const Reference& reference,
                                    ControlOutput* out) {
  if (!AllFinite(state) || state.q_world_body.norm() < 0.5) {
    out->rotor_speed_cmd_radps.setConstant(params_.rotor_speed_min_radps);
    out->thrust_N = 0.0;
    out->moment_body_Nm.setZero();
    out->saturated = false;
    return Status::kInvalidState;
  }
  const Eigen::Matrix3d R = state.q_world_body.normalized().toRotationMatrix();
  if (R(2, 2) < std::cos(gains_.tipped_over_tilt_rad)) {
    out->rotor_speed_cmd_radps.setConstant(params_.rotor_speed_min_radps);
    out->thrust_N = 0.0;
    out->moment_body_Nm.setZero();
    out->saturated = false;
    return Status::kTippedOver;
  }
  if (reference.AllFinite()) {
    last_valid_ = reference;
    has_last_valid_ = true;
    return Track(state, reference, out);
  }
  if (!has_last_valid_) {
    const double yaw_rad = std::atan2(R(1, 0), R(0, 0));
    last_valid_ = Reference::Hold(state.p_world, yaw_rad);
    has_last_valid_ = true;
  } else {
    last_valid_ = Reference::Hold(last_valid_.p_world, last_valid_.yaw_rad);
  }
  Track(state, last_valid_, out);
  return Status::kInvalidReference;
}

Status GeometricController::Track(const QuadrotorState& state, const Reference& ref,
                                  ControlOutput* out) {
  const double m = params_.mass_kg;
  const double g = params_.gravity_mps2;
  const Eigen::Matrix3d R = state.q_world_body.normalized().toRotationMatrix();
  const Eigen::Vector3d e_p = state.p_world - ref.p_world;
  const Eigen::Vector3d e_v = state.v_world - ref.v_world;

  Eigen::Vector3d force =
      -gains_.k_position_N_per_m.cwiseProduct(e_p) - gains_.k_velocity_Ns_per_m.cwiseProduct(e_v) +
      m * (ref.a_world + g * Eigen::Vector3d::UnitZ()) + params_.linear_drag_Ns_per_m * ref.v_world;
  // Tilt limit: keep F_z >= a floor, and scale the horizontal part to |F_h| <= F_z tan(max).
  const double min_vertical_N = kMinVerticalForceFraction * m * g;
  force.z() = std::max(force.z(), min_vertical_N);
  const double horizontal_N = force.head<2>().norm();
  const double max_horizontal_N = force.z() * std::tan(gains_.max_tilt_rad);
  if (horizontal_N > max_horizontal_N) force.head<2>() *= max_horizontal_N / horizontal_N;

  out->desired = AttitudeFromForce(force, m * ref.j_world, ref.yaw_rad, ref.yaw_rate_radps);
  const Eigen::Matrix3d& R_d = out->desired.R_world_body;
  // The roll/pitch feedforward of the jerk is capped: a replanned reference can carry a jerk the
  // rotors cannot follow, and chasing it saturates the mixer (which then shifts the collective).
  Eigen::Vector3d& omega_d = out->desired.omega_body_radps;
  const double tilt_rate_radps = omega_d.head<2>().norm();
  if (tilt_rate_radps > gains_.max_feedforward_tilt_rate_radps)
    omega_d.head<2>() *= gains_.max_feedforward_tilt_rate_radps / tilt_rate_radps;
  const Eigen::Vector3d& omega = state.omega_body_radps;

  const Eigen::Vector3d e_R = 0.5 * Vee(R_d.transpose() * R - R.transpose() * R_d);
  const Eigen::Vector3d omega_d_body = R.transpose() * R_d * omega_d;
  const Eigen::Vector3d e_omega = omega - omega_d_body;
  const Eigen::Vector3d inertia = params_.Inertia();

  out->thrust_N = force.dot(R.col(2));  // may be < 0 when tilted away; the mixer clamps
  out->moment_body_Nm = -gains_.k_attitude_Nm_per_rad.cwiseProduct(e_R) -
                        gains_.k_body_rate_Nms_per_rad.cwiseProduct(e_omega) +
                        omega.cross(inertia.cwiseProduct(omega)) -
                        inertia.cwiseProduct(Hat(omega) * omega_d_body);
  out->rotor_speed_cmd_radps =
      mixer_.RotorSpeeds(out->thrust_N, out->moment_body_Nm, &out->saturated);
  return Status::kOk;
}

}  // namespace sprr::dynamics
