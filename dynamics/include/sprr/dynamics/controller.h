#pragma once
// Geometric tracking controller on SE(3) (T. Lee, M. Leok, N. H. McClamroch, "Geometric
// tracking control of a quadrotor UAV on SE(3)", CDC 2010) and the mixer from collective
// thrust and body moments to rotor speeds, for the X airframe of quadrotor.h.
//
// Conventions differ from the paper's (z down) only in sign: here world and body z point up,
// R = R_world_body, e_3 = (0, 0, 1).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sprr/dynamics/params.h"
#include "sprr/dynamics/quadrotor.h"
#include "sprr/dynamics/status.h"

namespace sprr::dynamics {

/// What the vehicle should do now: flat outputs and their derivatives, world frame, SI units.
/// A MINCO trajectory (or any C^3 curve) evaluated at one instant.
struct Reference {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d j_world = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  double yaw_rate_radps = 0.0;

  bool AllFinite() const;
  /// The reference tau_s later by its Taylor polynomial: p + v t + a t^2/2 + j t^3/6, ...,
  /// yaw + yaw_rate t. Used when a vehicle step spans several controller ticks.
  Reference Extrapolated(double tau_s) const;
  /// Hold p_world at rest with the given yaw.
  static Reference Hold(const Eigen::Vector3d& p_world, double yaw_rad);
};

/// Desired attitude and body rates of a thrust vector (differential flatness).
struct DesiredAttitude {
  Eigen::Matrix3d R_world_body = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega_body_radps = Eigen::Vector3d::Zero();
};

/// b3 = F / |F|, b1_c = (cos yaw, sin yaw, 0), b2 = (b3 x b1_c) / |b3 x b1_c|, b1 = b2 x b3,
/// R = [b1 b2 b3] (Lee et al. 2010, sec. III-A). Body rates after Mellinger and Kumar (2011,
/// eq. 7): h = (dF/dt - (b3 . dF/dt) b3) / |F|, omega = (-h . b2, h . b1, yaw_rate e3 . b3).
/// F must not be zero and not parallel to b1_c (the controller's tilt limit ensures it).
DesiredAttitude AttitudeFromForce(const Eigen::Vector3d& force_world_N,
                                  const Eigen::Vector3d& force_rate_world_Nps, double yaw_rad,
                                  double yaw_rate_radps);

/// Gains of the controller, in Lee et al.'s form, per axis. The defaults are tuned for the
/// default airframe (DESIGN.md section 6): ForAirframe(QuadrotorParams{}) with its default
/// bandwidths reproduces them.
struct ControllerGains {
  // w_p = 5 rad/s, z_p = 0.85; w_a = (20, 20, 8) rad/s, z_a = (0.8, 0.8, 0.9) (roll, pitch, yaw).
  Eigen::Vector3d k_position_N_per_m{17.0, 17.0, 17.0};           ///< k_x = m w_p^2
  Eigen::Vector3d k_velocity_Ns_per_m{5.78, 5.78, 5.78};          ///< k_v = 2 z_p m w_p
  Eigen::Vector3d k_attitude_Nm_per_rad{2.8, 2.8, 0.768};         ///< k_R = J w_a^2
  Eigen::Vector3d k_body_rate_Nms_per_rad{0.224, 0.224, 0.1728};  ///< k_W = 2 z_a J w_a
  /// The desired thrust direction is tilted at most this far from world z (the horizontal part
  /// of F is scaled down), which keeps b3 x b1_c well defined and the drone recoverable.
  double max_tilt_rad = 1.0471975511965976;  // 60 deg
  /// Cap on the roll/pitch body rates fed forward from the reference's jerk. MINCO replans keep
  /// p, v, a continuous but may start with a jerk whose feedforward the rotors cannot follow
  /// (seen: tip-overs in closed loop); feedback still corrects what the cap leaves out.
  double max_feedforward_tilt_rate_radps = 1.0;
  /// A measured tilt of body z from world z beyond this is "tipped over".
  double tipped_over_tilt_rad = 1.5707963267948966;  // 90 deg: body z below the horizon

  /// k_x = m w_p^2, k_v = 2 z_p m w_p, k_R = J w_a^2, k_W = 2 z_a J w_a (per axis; the third
  /// entry of w_a, z_a is yaw).
  static ControllerGains ForAirframe(const QuadrotorParams& params, double position_bw_radps = 5.0,
                                     double position_damping = 0.85,
                                     const Eigen::Vector3d& attitude_bw_radps = {20.0, 20.0, 8.0},
                                     const Eigen::Vector3d& attitude_damping = {0.8, 0.8, 0.9});
  /// Throws std::runtime_error unless every gain is finite and positive and the tilt limits
  /// lie in (0, pi/2] and (0, pi].
  void Validate() const;
};

/// Maps collective thrust T and body moments M to rotor speeds for the X airframe:
/// (T, M) = A f, f_i = k_f w_i^2, A from the rotor layout of quadrotor.h.
///
/// Saturation, in order of priority (as flight stacks do: attitude keeps the drone upright):
///   1. T is clamped to [4 f_min, 4 f_max];
///   2. roll/pitch: if the spread of their rotor thrusts exceeds f_max - f_min, the roll/pitch
///      moment is scaled down to fit (direction kept);
///   3. thrust: the collective is shifted by the least amount that puts every rotor inside
///      [f_min, f_max] (so a roll at low or full thrust keeps its authority, T gives way);
///   4. yaw: the yaw moment is scaled by the largest alpha in [0, 1] that still fits.
class Mixer {
 public:
  explicit Mixer(const QuadrotorParams& params);

  /// Rotor speed commands in [w_min, w_max]; *saturated (optional) tells whether any
  /// clipping happened. Non-finite inputs give w_min on every rotor and *saturated = true.
  Eigen::Vector4d RotorSpeeds(double thrust_N, const Eigen::Vector3d& moment_body_Nm,
                              bool* saturated = nullptr) const;
  /// (T, M_x, M_y, M_z) produced by the given rotor speeds.
  Eigen::Vector4d Wrench(const Eigen::Vector4d& rotor_speed_radps) const;

 private:
  QuadrotorParams params_;
  Eigen::Matrix4d allocation_;          // A
  Eigen::Matrix4d allocation_inverse_;  // A^-1
  double f_min_N_ = 0.0;
  double f_max_N_ = 0.0;
};

/// One controller output.
struct ControlOutput {
  Eigen::Vector4d rotor_speed_cmd_radps = Eigen::Vector4d::Zero();
  double thrust_N = 0.0;                                     ///< requested T = F . R e3
  Eigen::Vector3d moment_body_Nm = Eigen::Vector3d::Zero();  ///< requested M
  DesiredAttitude desired;
  bool saturated = false;  ///< the mixer clipped
};

/// The SE(3) controller (Lee et al. 2010, eq. 11-16, with Omega_d-dot taken as zero):
///   e_p = p - p_d, e_v = v - v_d
///   F   = -k_x e_p - k_v e_v + m (a_d + g e3) + c_d v_d      (tilt-limited, see gains)
///   R_d, Omega_d = AttitudeFromForce(F, m j_d, yaw_d, yaw_rate_d)
///   e_R = 1/2 vee(R_d^T R - R^T R_d), e_W = Omega - R^T R_d Omega_d
///   T   = F . R e3
///   M   = -k_R e_R - k_W e_W + Omega x J Omega - J (hat(Omega) R^T R_d Omega_d)
/// then Mixer. Failure handling (never throws, never allocates):
///   - non-finite state: kInvalidState, every rotor to w_min;
///   - body z tilted beyond tipped_over_tilt_rad: kTippedOver, every rotor to w_min (thrust
///     of an inverted drone drives it into the ground; cutting it is the safe choice and the
///     one a flight stack's flip detector makes);
///   - non-finite reference: kInvalidReference, the drone holds (hovers at) the last valid
///     reference position and yaw at rest, or where it is if none was valid yet.
class GeometricController {
 public:
  /// Throws std::runtime_error if params or gains do not validate.
  GeometricController(const QuadrotorParams& params, const ControllerGains& gains = {});

  Status Compute(const QuadrotorState& state, const Reference& reference, ControlOutput* out);
  /// Forgets the last valid reference (the next hold is at the current position).
  void Reset();

  const ControllerGains& gains() const { return gains_; }
  const Mixer& mixer() const { return mixer_; }

 private:
  Status Track(const QuadrotorState& state, const Reference& reference, ControlOutput* out);

  QuadrotorParams params_;
  ControllerGains gains_;
  Mixer mixer_;
  Reference last_valid_;
  bool has_last_valid_ = false;
};

}  // namespace sprr::dynamics
