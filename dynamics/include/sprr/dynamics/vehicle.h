#pragma once
// One interface for a simulated drone at three fidelities, so that a closed loop can choose
// how it flies (DESIGN.md section 6; every published figure says which it used):
//   kKinematic   speed-limited single integrator (paper eq. 1), for fast batch studies;
//   kTrajectory  perfect tracking: the state is the reference;
//   kFull        the rigid-body Quadrotor under the GeometricController, the controller at
//                control_rate_hz (500 Hz by default), CVODE between ticks.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string_view>

#include "sprr/dynamics/controller.h"
#include "sprr/dynamics/params.h"
#include "sprr/dynamics/quadrotor.h"
#include "sprr/dynamics/status.h"

namespace sprr::dynamics {

enum class Fidelity : std::uint8_t { kKinematic, kTrajectory, kFull };

/// "kinematic", "trajectory" or "full".
const char* ToString(Fidelity fidelity);
/// Parses the names of ToString; false (and *fidelity unchanged) for any other text.
bool ParseFidelity(std::string_view text, Fidelity* fidelity);

/// The single integrator of the paper's eq. 1: x_{k+1} = x_k + u_k dt with |u_k| <= v_max.
struct KinematicParams {
  double v_max_mps = 1.0;  ///< DESIGN.md section 1
};

struct VehicleConfig {
  QuadrotorParams airframe;
  ControllerGains gains;
  IntegratorOptions integrator;
  KinematicParams kinematic;
  double control_rate_hz = 500.0;  ///< controller ticks per second at kFull
};

/// A simulated drone. Step() never throws and never allocates once constructed.
class Vehicle {
 public:
  virtual ~Vehicle() = default;
  virtual Fidelity fidelity() const = 0;
  /// Sets the state (q normalised). kInvalidArgument and no change if it is not finite.
  virtual Status Reset(const QuadrotorState& state, double t_s = 0.0) = 0;
  /// Advances by dt_s. `reference` is the reference at time_s(); within the step it is
  /// extrapolated by Reference::Extrapolated (callers that track a trajectory closely step
  /// at the controller rate and pass a fresh sample each time). Returns the first non-kOk
  /// status met during the step, kOk otherwise.
  virtual Status Step(const Reference& reference, double dt_s) = 0;
  virtual const QuadrotorState& state() const = 0;
  virtual double time_s() const = 0;
};

/// Throws std::runtime_error if the config does not validate.
std::unique_ptr<Vehicle> MakeVehicle(Fidelity fidelity, const VehicleConfig& config = {});

/// kKinematic, the paper's eq. 1: each Step moves the drone straight toward reference.p_world
/// by at most v_max dt, and onto it exactly when it is within reach (a decision layer that
/// already chose a reachable point, e.g. projected into a convex region, gets that very point);
/// v = displacement / dt. The attitude is the reference yaw about world z, body rates
/// (0, 0, yaw rate); rotor speeds keep their reset values. A non-finite reference holds
/// position at rest (kInvalidReference).
class KinematicVehicle final : public Vehicle {
 public:
  explicit KinematicVehicle(const KinematicParams& params);
  Fidelity fidelity() const override { return Fidelity::kKinematic; }
  Status Reset(const QuadrotorState& state, double t_s = 0.0) override;
  Status Step(const Reference& reference, double dt_s) override;
  const QuadrotorState& state() const override { return state_; }
  double time_s() const override { return t_s_; }

 private:
  KinematicParams params_;
  QuadrotorState state_;
  double t_s_ = 0.0;
};

/// kTrajectory: after Step the state is the reference extrapolated to the step end, with the
/// attitude and body rates that flatness gives (AttitudeFromForce of m (a + g e3) + c_d v)
/// and the rotor speeds of that thrust shared equally. A non-finite reference holds position
/// at rest (kInvalidReference).
class TrajectoryVehicle final : public Vehicle {
 public:
  explicit TrajectoryVehicle(const QuadrotorParams& params);
  Fidelity fidelity() const override { return Fidelity::kTrajectory; }
  Status Reset(const QuadrotorState& state, double t_s = 0.0) override;
  Status Step(const Reference& reference, double dt_s) override;
  const QuadrotorState& state() const override { return state_; }
  double time_s() const override { return t_s_; }

 private:
  QuadrotorParams params_;
  QuadrotorState state_;
  double t_s_ = 0.0;
};

/// kFull: each Step is split into ceil(dt_s * control_rate_hz) equal ticks; at each tick the
/// controller computes rotor commands from the model's state and the (extrapolated)
/// reference, and CVODE integrates the model over the tick. A kIntegratorFailure ends the
/// step at the last good tick; other statuses (kTippedOver, kInvalidReference) are reported
/// and flight continues with the controller's safe output.
class FullVehicle final : public Vehicle {
 public:
  explicit FullVehicle(const VehicleConfig& config);
  Fidelity fidelity() const override { return Fidelity::kFull; }
  Status Reset(const QuadrotorState& state, double t_s = 0.0) override;
  Status Step(const Reference& reference, double dt_s) override;
  const QuadrotorState& state() const override { return model_.state(); }
  double time_s() const override { return model_.time_s(); }

  const Quadrotor& model() const { return model_; }
  const GeometricController& controller() const { return controller_; }
  /// The controller output of the last tick.
  const ControlOutput& last_output() const { return output_; }

 private:
  double tick_s_;
  Quadrotor model_;
  GeometricController controller_;
  ControlOutput output_;
};

}  // namespace sprr::dynamics
