#pragma once
// Quadrotor airframe parameters (DESIGN.md section 6), PX4 style: every parameter has a
// YAML key that carries its unit, a default, a valid range and a description, all in one
// table (QuadrotorParamTable) that the loader, the validator and the docs share.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace sprr::dynamics {

/// Physical parameters of an X-configuration quadrotor. Defaults are DESIGN.md section 6's
/// default airframe (a commonly simulated 0.7 kg quadrotor).
struct QuadrotorParams {
  double mass_kg = 0.68;
  double inertia_xx_kgm2 = 0.007;                 ///< body x (forward)
  double inertia_yy_kgm2 = 0.007;                 ///< body y (left)
  double inertia_zz_kgm2 = 0.012;                 ///< body z (up)
  double arm_length_m = 0.17;                     ///< centre of mass to rotor axis
  double thrust_coeff_N_per_radps2 = 8.54858e-6;  ///< k_f: thrust = k_f w^2 per rotor
  double moment_ratio_m = 0.016;                  ///< c_tau: yaw drag torque = c_tau * thrust
  double rotor_speed_max_radps = 838.0;           ///< upper saturation of rotor speed
  double rotor_speed_min_radps = 0.0;             ///< lower saturation of rotor speed
  double motor_time_constant_s = 0.0125;          ///< first-order lag of rotor speed to its command
  double linear_drag_Ns_per_m = 0.0;              ///< F_drag = -c_d v_world (0 disables drag)
  double gravity_mps2 = 9.81;

  /// diag(J_xx, J_yy, J_zz), body frame.
  Eigen::Vector3d Inertia() const { return {inertia_xx_kgm2, inertia_yy_kgm2, inertia_zz_kgm2}; }
  /// Rotor speed at which the four rotors together carry the weight: sqrt(m g / (4 k_f)).
  double HoverRotorSpeed() const;
  /// Maximum collective thrust 4 k_f w_max^2 [N].
  double MaxThrust() const;

  /// Checks every parameter against its range in QuadrotorParamTable() and the cross-field
  /// rules (w_min < w_max, maximum thrust > weight). Throws std::runtime_error naming the
  /// key, the value and the range. For programmatically built parameters.
  void Validate() const;
};

/// One row of the parameter table: YAML key, unit, default, inclusive range, description.
struct ParamInfo {
  const char* key;
  const char* unit;
  double default_value;
  double min_value;
  double max_value;
  const char* description;
  double QuadrotorParams::*member;
};

/// The table of every QuadrotorParams field, in declaration order.
const std::vector<ParamInfo>& QuadrotorParamTable();

/// Reads a flat YAML map `key: number` (keys from QuadrotorParamTable(); absent keys keep
/// their defaults) and validates it. Throws std::runtime_error naming the file, and where it
/// applies the key and the valid range, on: a missing or unparsable file, a top level that is
/// not a map, an unknown key, a value that is not a number, a value out of range, or an empty
/// file (a scenario that wants the defaults names no airframe).
QuadrotorParams LoadQuadrotorParams(const std::string& path);

}  // namespace sprr::dynamics
