#include "sprr/dynamics/vehicle.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sprr::dynamics {
namespace {

// Steps shorter than this fraction of a tick are rounded away when counting ticks.
constexpr double kTickRoundingTolerance = 1e-9;

bool AllFinite(const QuadrotorState& s) {
  return s.p_world.allFinite() && s.v_world.allFinite() && s.q_world_body.coeffs().allFinite() &&
         s.omega_body_radps.allFinite() && s.rotor_speed_radps.allFinite() &&
         s.q_world_body.norm() > 1e-6;
}

bool ValidStep(double dt_s) { return dt_s > 0.0 && std::isfinite(dt_s); }

Eigen::Quaterniond YawQuaternion(double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
}

}  // namespace

const char* ToString(Fidelity fidelity) {
  switch (fidelity) {
    case Fidelity::kKinematic:
      return "kinematic";
    case Fidelity::kTrajectory:
      return "trajectory";
    case Fidelity::kFull:
      return "full";
  }
  return "unknown";
}

bool ParseFidelity(std::string_view text, Fidelity* fidelity) {
  for (Fidelity f : {Fidelity::kKinematic, Fidelity::kTrajectory, Fidelity::kFull}) {
    if (text == ToString(f)) {
      *fidelity = f;
      return true;
    }
  }
  return false;
}

std::unique_ptr<Vehicle> MakeVehicle(Fidelity fidelity, const VehicleConfig& config) {
  switch (fidelity) {
    case Fidelity::kKinematic:
      return std::make_unique<KinematicVehicle>(config.kinematic);
    case Fidelity::kTrajectory:
      return std::make_unique<TrajectoryVehicle>(config.airframe);
    case Fidelity::kFull:
      return std::make_unique<FullVehicle>(config);
  }
  throw std::runtime_error("MakeVehicle: unknown fidelity");
}

KinematicVehicle::KinematicVehicle(const KinematicParams& params) : params_(params) {
  if (!(params_.v_max_mps > 0.0) || !std::isfinite(params_.v_max_mps))
    throw std::runtime_error("KinematicParams: v_max_mps must be finite and > 0");
}

Status KinematicVehicle::Reset(const QuadrotorState& state, double t_s) {
  if (!AllFinite(state) || !std::isfinite(t_s)) return Status::kInvalidArgument;
  state_ = state;
  state_.q_world_body.normalize();
  if (state_.v_world.norm() > params_.v_max_mps) {
    state_.v_world *= params_.v_max_mps / state_.v_world.norm();
  }
  t_s_ = t_s;
  return Status::kOk;
}

Status KinematicVehicle::Step(const Reference& reference, double dt_s) {
  // A target this little beyond reach (relative) is rounding: it is reached exactly.
  constexpr double kReachTolerance = 1e-9;
  if (!ValidStep(dt_s)) return Status::kInvalidArgument;
  if (!reference.AllFinite()) {
    state_.v_world.setZero();
    state_.omega_body_radps.setZero();
    t_s_ += dt_s;
    return Status::kInvalidReference;
  }
  const Eigen::Vector3d delta = reference.p_world - state_.p_world;
  const double distance_m = delta.norm();
  const double reach_m = params_.v_max_mps * dt_s;
  const Eigen::Vector3d next =
      distance_m <= reach_m * (1.0 + kReachTolerance)
          ? reference.p_world
          : Eigen::Vector3d(state_.p_world + delta * (reach_m / distance_m));
  state_.v_world = (next - state_.p_world) / dt_s;
  state_.p_world = next;
  state_.q_world_body = YawQuaternion(reference.yaw_rad);
  state_.omega_body_radps = {0.0, 0.0, reference.yaw_rate_radps};
  t_s_ += dt_s;
  return Status::kOk;
}

TrajectoryVehicle::TrajectoryVehicle(const QuadrotorParams& params) : params_(params) {
  params_.Validate();
}

Status TrajectoryVehicle::Reset(const QuadrotorState& state, double t_s) {
  if (!AllFinite(state) || !std::isfinite(t_s)) return Status::kInvalidArgument;
  state_ = state;
  state_.q_world_body.normalize();
  t_s_ = t_s;
  return Status::kOk;
}

Status TrajectoryVehicle::Step(const Reference& reference, double dt_s) {
  if (!ValidStep(dt_s)) return Status::kInvalidArgument;
  t_s_ += dt_s;
  if (!reference.AllFinite()) {
    state_.v_world.setZero();
    state_.omega_body_radps.setZero();
    return Status::kInvalidReference;
  }
  const Reference r = reference.Extrapolated(dt_s);
  const double m = params_.mass_kg;
  Eigen::Vector3d force = m * (r.a_world + params_.gravity_mps2 * Eigen::Vector3d::UnitZ()) +
                          params_.linear_drag_Ns_per_m * r.v_world;
  // A free-falling reference (F = 0) has no thrust direction: keep the last attitude then.
  if (force.norm() > 1e-9) {
    const DesiredAttitude att =
        AttitudeFromForce(force, m * r.j_world, r.yaw_rad, r.yaw_rate_radps);
    state_.q_world_body = Eigen::Quaterniond(att.R_world_body).normalized();
    state_.omega_body_radps = att.omega_body_radps;
  }
  state_.p_world = r.p_world;
  state_.v_world = r.v_world;
  const double thrust_N = std::max(force.dot(state_.q_world_body * Eigen::Vector3d::UnitZ()), 0.0);
  state_.rotor_speed_radps.setConstant(
      std::clamp(std::sqrt(0.25 * thrust_N / params_.thrust_coeff_N_per_radps2),
                 params_.rotor_speed_min_radps, params_.rotor_speed_max_radps));
  return Status::kOk;
}

FullVehicle::FullVehicle(const VehicleConfig& config)
    : tick_s_(1.0 / config.control_rate_hz),
      model_(config.airframe, config.integrator),
      controller_(config.airframe, config.gains) {
  if (!(config.control_rate_hz > 0.0) || !std::isfinite(config.control_rate_hz)) {
    throw std::runtime_error("VehicleConfig: control_rate_hz must be finite and > 0");
  }
}

Status FullVehicle::Reset(const QuadrotorState& state, double t_s) {
  controller_.Reset();
  return model_.Reset(state, t_s);
}

Status FullVehicle::Step(const Reference& reference, double dt_s) {
  if (!ValidStep(dt_s)) return Status::kInvalidArgument;
  const int ticks =
      std::max(1, static_cast<int>(std::ceil(dt_s / tick_s_ - kTickRoundingTolerance)));
  const double h_s = dt_s / ticks;
  Status result = Status::kOk;
  for (int i = 0; i < ticks; ++i) {
    const Reference r = i == 0 ? reference : reference.Extrapolated(i * h_s);
    const Status control = controller_.Compute(model_.state(), r, &output_);
    if (result == Status::kOk) result = control;
    const Status integrate = model_.Step(output_.rotor_speed_cmd_radps, h_s);
    if (integrate != Status::kOk) return integrate;
  }
  return result;
}

}  // namespace sprr::dynamics
