// Tracking a MINCO trajectory with the flight model (issue 4: "Tracking a MINCO figure-eight at
// up to 1 m/s: RMS position error <= 5 cm, max <= 15 cm"). The trajectory comes from the
// planner's MINCO map, the flight from the dynamics module, so this test needs both.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>

#include "sprr/agents/core/agent.h"
#include "sprr/dynamics/controller.h"
#include "sprr/dynamics/figure_eight.h"
#include "sprr/dynamics/params.h"
#include "sprr/dynamics/quadrotor.h"
#include "sprr/dynamics/vehicle.h"
#include "sprr/planner/minco.h"
#include "sprr/planner/trajectory.h"

namespace sprr {
namespace {

constexpr int kNumPieces = 10;          // one period of the lemniscate in 10 pieces
constexpr double kTopSpeedMps = 1.0;    // "at up to 1 m/s"
constexpr double kControlDtS = 0.002;   // 500 Hz, one controller tick per step
constexpr double kCheckDtS = 0.001;     // dense sampling of the trajectory's speed
constexpr double kSettleS = 3.0;        // hover at the end point after the trajectory
constexpr double kRmsLimitM = 0.05;     // issue 4
constexpr double kMaxLimitM = 0.15;     // issue 4
constexpr double kRestSpeedMps = 0.02;  // "at rest" at the end of the settle time
constexpr double kRestPositionM = 0.02;

// A rest-to-rest MINCO trajectory through kNumPieces - 1 points of one period of the
// figure-eight of dynamics/figure_eight.h, starting and ending at its centre. Durations follow
// the chord lengths, then are scaled uniformly so that the densely sampled top speed is
// kTopSpeedMps (a uniform time scale k divides every speed by k).
planner::Trajectory FigureEightTrajectory() {
  const dynamics::FigureEight curve = dynamics::FigureEight::WithTopSpeed(2.0, kTopSpeedMps);
  const double period_s = 2.0 * M_PI / curve.rate_radps;
  Eigen::Matrix3Xd points(3, kNumPieces + 1);
  for (int k = 0; k <= kNumPieces; ++k) points.col(k) = curve.At(period_s * k / kNumPieces).p_world;

  Eigen::Matrix3d start_pva = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d end_pva = Eigen::Matrix3d::Zero();
  start_pva.col(0) = points.col(0);
  end_pva.col(0) = points.col(kNumPieces);
  const Eigen::Matrix3Xd waypoints = points.middleCols(1, kNumPieces - 1);
  Eigen::VectorXd durations(kNumPieces);
  for (int k = 0; k < kNumPieces; ++k)
    durations[k] = (points.col(k + 1) - points.col(k)).norm() / kTopSpeedMps;

  planner::Minco minco;
  planner::Trajectory traj;
  EXPECT_TRUE(minco.Reset(start_pva, end_pva, kNumPieces));
  EXPECT_TRUE(minco.SetParameters(waypoints, durations));
  EXPECT_TRUE(minco.ToTrajectory(&traj));
  const double speed = planner::CheckTrajectory(traj, {}, kCheckDtS).max_speed_mps;
  durations *= speed / kTopSpeedMps;
  EXPECT_TRUE(minco.SetParameters(waypoints, durations));
  EXPECT_TRUE(minco.ToTrajectory(&traj));
  return traj;
}

// Scientific notation, so that tiny errors stay readable in the test report.
std::string Sci(double x) {
  std::ostringstream out;
  out << std::scientific << x;
  return out.str();
}

dynamics::Reference ReferenceAt(const planner::Trajectory& traj, double t_s) {
  return agents::ReferenceOf(traj.Evaluate(t_s));
}

// At rest at p with every rotor at hover speed.
dynamics::QuadrotorState HoverAt(const Eigen::Vector3d& p,
                                 const dynamics::QuadrotorParams& params) {
  dynamics::QuadrotorState state;
  state.p_world = p;
  state.rotor_speed_radps.setConstant(params.HoverRotorSpeed());
  return state;
}

TEST(MincoTrackingTest, FigureEightReachesAboutOneMeterPerSecond) {
  // GIVEN the MINCO figure-eight
  const planner::Trajectory traj = FigureEightTrajectory();
  // WHEN it is sampled every millisecond
  const planner::TrajectoryCheck check = planner::CheckTrajectory(traj, {}, kCheckDtS);
  // THEN it flies fast (so the tracking test means something) but not beyond 1 m/s, and it is
  // a rest-to-rest trajectory
  EXPECT_LE(check.max_speed_mps, 1.05);
  EXPECT_GT(check.max_speed_mps, 0.7);
  EXPECT_EQ(traj.num_pieces(), kNumPieces);
  EXPECT_LT(traj.Velocity(0.0).norm(), 1e-9);
  EXPECT_LT(traj.Velocity(traj.Duration()).norm(), 1e-9);
  RecordProperty("max_speed_mps", std::to_string(check.max_speed_mps));
  RecordProperty("max_accel_mps2", std::to_string(check.max_accel_mps2));
  RecordProperty("duration_s", std::to_string(traj.Duration()));
}

TEST(MincoTrackingTest, FullVehicleTracksFigureEightWithinIssueLimits) {
  // GIVEN the MINCO figure-eight and the rigid-body model under the geometric controller,
  // at rest at the start point with hover rotor speeds
  const planner::Trajectory traj = FigureEightTrajectory();
  const dynamics::VehicleConfig config;
  const std::unique_ptr<dynamics::Vehicle> vehicle =
      dynamics::MakeVehicle(dynamics::Fidelity::kFull, config);
  ASSERT_EQ(vehicle->Reset(HoverAt(traj.Position(0.0), config.airframe)), dynamics::Status::kOk);

  // WHEN it flies the trajectory at 500 Hz with a fresh reference every tick, then holds the
  // end point
  const int num_ticks = static_cast<int>(std::ceil(traj.Duration() / kControlDtS));
  const int settle_ticks = static_cast<int>(std::ceil(kSettleS / kControlDtS));
  double sum_sq_m2 = 0.0;
  double max_error_m = 0.0;
  double max_rotor_radps = 0.0;
  double min_rotor_radps = config.airframe.rotor_speed_max_radps;
  int num_samples = 0;
  for (int k = 0; k < num_ticks + settle_ticks; ++k) {
    ASSERT_EQ(vehicle->Step(ReferenceAt(traj, vehicle->time_s()), kControlDtS),
              dynamics::Status::kOk)
        << "tick " << k;
    const dynamics::QuadrotorState& state = vehicle->state();
    max_rotor_radps = std::max(max_rotor_radps, state.rotor_speed_radps.maxCoeff());
    min_rotor_radps = std::min(min_rotor_radps, state.rotor_speed_radps.minCoeff());
    if (k < num_ticks) {
      const double error_m = (state.p_world - traj.Position(vehicle->time_s())).norm();
      sum_sq_m2 += error_m * error_m;
      max_error_m = std::max(max_error_m, error_m);
      ++num_samples;
    }
  }
  const double rms_m = std::sqrt(sum_sq_m2 / num_samples);

  // THEN the position error is within the limits of issue 4 over the whole trajectory, the
  // rotors never left their range, and the drone ends at rest at the end point
  EXPECT_LE(rms_m, kRmsLimitM);
  EXPECT_LE(max_error_m, kMaxLimitM);
  EXPECT_LE(max_rotor_radps, config.airframe.rotor_speed_max_radps);
  EXPECT_GE(min_rotor_radps, config.airframe.rotor_speed_min_radps);
  EXPECT_LT(vehicle->state().v_world.norm(), kRestSpeedMps);
  EXPECT_LT((vehicle->state().p_world - traj.Position(traj.Duration())).norm(), kRestPositionM);
  RecordProperty("tracking_rms_m", std::to_string(rms_m));
  RecordProperty("tracking_max_m", std::to_string(max_error_m));
  RecordProperty("rotor_speed_max_radps", std::to_string(max_rotor_radps));
  RecordProperty("rotor_speed_min_radps", std::to_string(min_rotor_radps));
}

TEST(MincoTrackingTest, TrajectoryVehicleReproducesTrajectoryExactly) {
  // GIVEN the MINCO figure-eight and the perfect-tracking vehicle at its start
  const planner::Trajectory traj = FigureEightTrajectory();
  const dynamics::VehicleConfig config;
  const std::unique_ptr<dynamics::Vehicle> vehicle =
      dynamics::MakeVehicle(dynamics::Fidelity::kTrajectory, config);
  ASSERT_EQ(vehicle->Reset(HoverAt(traj.Position(0.0), config.airframe)), dynamics::Status::kOk);

  // WHEN it steps at 500 Hz with a fresh reference every step
  const int num_ticks = static_cast<int>(std::ceil(traj.Duration() / kControlDtS));
  double max_error_m = 0.0;
  double max_velocity_error_mps = 0.0;
  for (int k = 0; k < num_ticks; ++k) {
    ASSERT_EQ(vehicle->Step(ReferenceAt(traj, vehicle->time_s()), kControlDtS),
              dynamics::Status::kOk);
    const double t_s = vehicle->time_s();
    max_error_m = std::max(max_error_m, (vehicle->state().p_world - traj.Position(t_s)).norm());
    max_velocity_error_mps =
        std::max(max_velocity_error_mps, (vehicle->state().v_world - traj.Velocity(t_s)).norm());
  }

  // THEN its state is the trajectory
  EXPECT_LT(max_error_m, 1e-9);
  EXPECT_LT(max_velocity_error_mps, 1e-6);
  RecordProperty("trajectory_fidelity_max_m", Sci(max_error_m));
}

}  // namespace
}  // namespace sprr
