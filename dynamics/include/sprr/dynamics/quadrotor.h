#pragma once
// 6-DoF rigid-body quadrotor with first-order motor lag, integrated by SUNDIALS CVODE
// (DESIGN.md section 6).
//
// Frames: world is z up (DESIGN.md section 1); body is x forward, y left, z up (FLU); the
// attitude q rotates body vectors into world (R = R(q), v_world = R v_body).
//
// Airframe: X configuration. Rotor i sits at angle theta_i = 45 deg + i * 90 deg about body z
// (0 front-left, 1 rear-left, 2 rear-right, 3 front-right), position
// r_i = L (cos theta_i, sin theta_i, 0). Rotors 0 and 2 spin clockwise seen from above and
// rotors 1 and 3 counter-clockwise, so the drag-torque signs alternate around the ring:
// s = (+1, -1, +1, -1).
//
// Equations of motion (state x = (p, v, q, omega, w), 17 numbers):
//   w_cmd,i  = clamp(u_i, w_min, w_max)                   rotor command saturation
//   dw_i/dt  = (w_cmd,i - w_i) / tau_m                    first-order motor lag
//   f_i      = k_f w_i^2                                  rotor thrust along body z
//   dp/dt    = v
//   m dv/dt  = R (0, 0, sum f_i) - m g e_3 - c_d v        gravity, optional linear drag
//   dq/dt    = 1/2 q (x) (0, omega)                       quaternion kinematics
//   J domega/dt = sum r_i x (0, 0, f_i) + (0, 0, c_tau sum s_i f_i) - omega x J omega
//
// Integration: CVODE, Adams-Moulton (CV_ADAMS) with the fixed-point nonlinear solver, on
// p, v, q and omega (13 numbers). The rotor command is piecewise constant per tick, so the
// motor lag, linear and driven by nothing else, has a closed form inside a tick,
//   w_i(t) = w_cmd,i + (w_i(t0) - w_cmd,i) exp(-(t - t0) / tau_m),
// which the right-hand side uses and which sets the rotor speeds at the tick end. What CVODE
// integrates is then continuous across ticks (only its derivative jumps with the command),
// so CVODE keeps its step size and order from tick to tick and is re-initialised only after
// Reset or a failed tick; each tick sets a stop time at its end, so no step straddles a
// command change. What remains is not stiff against a 2 ms tick (the motor lag, 1/tau_m =
// 80 1/s, is gone from it), so a Newton iteration with a dense Jacobian would cost more
// than it saves. The quaternion handed out is normalised after each tick; CVODE carries its
// own unnormalised one (the rotation uses the normalised form).
// Why: re-initialised every tick, CVODE restarts at order 1, and a command that changes from
// tick to tick (whenever the reference jumps at a replan) then cost 7-8 steps per tick, a
// third of a full-fidelity trial's time. Now the figure-eight takes one step per tick, a
// reference jumping 0.1 m every 0.2 s two (tested).
// Default tolerances (IntegratorOptions): rtol 1e-6 with per-component absolute tolerances
// 1e-6 m, 1e-6 m/s, 1e-7, 1e-5 rad/s (position, velocity, quaternion, body rate): far below
// any sensor's resolution, and within 1 mm of an rtol 1e-10 integration over 20 s (tested).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>

#include "sprr/dynamics/params.h"
#include "sprr/dynamics/status.h"

namespace sprr::dynamics {

/// Full rigid-body state. Units: m, m/s, rad/s; q_world_body is unit-norm.
struct QuadrotorState {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d omega_body_radps = Eigen::Vector3d::Zero();
  Eigen::Vector4d rotor_speed_radps = Eigen::Vector4d::Zero();
};

/// CVODE settings. abs_tol_* are per state component group (the rotor speeds are solved in
/// closed form). The defaults are chosen for the 500 Hz controller: against rtol 1e-10 they
/// differ by < 1 mm of position over 20 s of figure-eight flight and of a reference that
/// jumps 0.1 m every 0.2 s (tested), and they reach a realtime factor of several hundred.
struct IntegratorOptions {
  double rel_tol = 1e-6;
  double abs_tol_position_m = 1e-6;
  double abs_tol_velocity_mps = 1e-6;
  double abs_tol_quaternion = 1e-7;
  double abs_tol_body_rate_radps = 1e-5;
  /// First step after each re-initialisation, as a fraction of the tick; 0 lets CVODE
  /// estimate it (costs about two extra RHS evaluations per re-initialisation).
  double initial_step_tick_fraction = 1.0;
  double max_step_s = 0.0;    ///< 0: no limit beyond the tick itself
  long max_num_steps = 5000;  ///< per tick
};

/// Counters of the integrator, for benchmarks and diagnostics.
struct IntegratorStats {
  long ticks = 0;
  long steps = 0;                          ///< CVODE internal steps, summed over ticks
  long rhs_evals = 0;                      ///< right-hand-side evaluations, summed over ticks
  long failures = 0;                       ///< ticks that returned kIntegratorFailure
  double max_quaternion_norm_error = 0.0;  ///< | |q| - 1 | before renormalisation, max over ticks
  int last_cvode_flag = 0;                 ///< last CVODE return flag (0 = success)
  std::string last_error;                  ///< last message CVODE reported (silenced, not printed)
};

/// Time derivative of the state for a saturated rotor command, the equations above.
/// Pure; for tests and for CVODE's right-hand side.
void QuadrotorDerivative(const QuadrotorParams& params, const Eigen::Matrix<double, 17, 1>& x,
                         const Eigen::Vector4d& rotor_cmd_radps,
                         Eigen::Matrix<double, 17, 1>* x_dot);

/// The rigid-body model with its CVODE integrator. Not copyable (owns CVODE memory).
class Quadrotor {
 public:
  /// Throws std::runtime_error if params do not validate or CVODE cannot be created.
  explicit Quadrotor(const QuadrotorParams& params, const IntegratorOptions& options = {});
  ~Quadrotor();
  Quadrotor(const Quadrotor&) = delete;
  Quadrotor& operator=(const Quadrotor&) = delete;

  /// Sets the state at time t_s. Normalises q; clamps rotor speeds to [w_min, w_max].
  /// kInvalidArgument (state unchanged) if any number is non-finite or q is near zero.
  Status Reset(const QuadrotorState& state, double t_s = 0.0);

  /// Holds the rotor command (saturated to [w_min, w_max]; non-finite entries become
  /// w_min) for dt_s seconds and integrates to the tick end. On a CVODE failure the state and
  /// time stay at the tick start and kIntegratorFailure is returned. Does not allocate.
  Status Step(const Eigen::Vector4d& rotor_cmd_radps, double dt_s);

  const QuadrotorState& state() const { return state_; }
  double time_s() const { return t_s_; }
  const QuadrotorParams& params() const { return params_; }
  const IntegratorStats& stats() const { return stats_; }
  /// The last rotor command after saturation.
  const Eigen::Vector4d& applied_command_radps() const { return cmd_radps_; }

 private:
  struct Cvode;  // CVODE handles and callbacks, defined in quadrotor.cpp

  // The motor lag's exact solution inside the current tick.
  Eigen::Vector4d RotorSpeedsAt(double t_s) const;

  QuadrotorParams params_;
  IntegratorOptions options_;
  QuadrotorState state_;
  double t_s_ = 0.0;
  Eigen::Vector4d cmd_radps_ = Eigen::Vector4d::Zero();
  double tick_start_s_ = 0.0;
  Eigen::Vector4d tick_start_rotor_radps_ = Eigen::Vector4d::Zero();
  // CVODE's history continues from the last tick (false after Reset or a failure).
  bool warm_ = false;
  long cvode_steps_ = 0;
  long cvode_rhs_evals_ = 0;
  IntegratorStats stats_;
  std::unique_ptr<Cvode> cvode_;
};

}  // namespace sprr::dynamics
