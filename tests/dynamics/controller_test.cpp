#include "sprr/dynamics/controller.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace sprr::dynamics {
namespace {

QuadrotorState HoverState(const QuadrotorParams& params, const Eigen::Vector3d& p_world) {
  QuadrotorState s;
  s.p_world = p_world;
  s.rotor_speed_radps.setConstant(params.HoverRotorSpeed());
  return s;
}

TEST(Mixer, RoundTripsFeasibleWrenches) {
  // GIVEN random thrusts and moments well inside the rotor limits WHEN mixed and re-evaluated
  // THEN the rotors produce exactly the requested wrench and no saturation is reported.
  const QuadrotorParams params;
  const Mixer mixer(params);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> thrust(4.0, 12.0);
  std::uniform_real_distribution<double> moment(-0.1, 0.1);
  for (int trial = 0; trial < 100; ++trial) {
    const double t = thrust(rng);
    const Eigen::Vector3d m(moment(rng), moment(rng), 0.2 * moment(rng));
    bool saturated = true;
    const Eigen::Vector4d w = mixer.RotorSpeeds(t, m, &saturated);
    EXPECT_FALSE(saturated);
    const Eigen::Vector4d wrench = mixer.Wrench(w);
    EXPECT_NEAR(wrench[0], t, 1e-9);
    EXPECT_NEAR((wrench.tail<3>() - m).norm(), 0.0, 1e-9);
  }
}

TEST(Mixer, SaturationKeepsRollPitchDirectionAndGivesUpYawFirst) {
  // GIVEN a roll/pitch moment far beyond the rotors' authority and some yaw
  const QuadrotorParams params;
  const Mixer mixer(params);
  const double thrust_N = params.mass_kg * params.gravity_mps2;
  const Eigen::Vector3d moment(3.0, -1.0, 0.5);
  bool saturated = false;
  const Eigen::Vector4d w = mixer.RotorSpeeds(thrust_N, moment, &saturated);
  // THEN every rotor is within its limits, the roll/pitch moment keeps its direction and
  // uses the full rotor range, and the yaw moment is given up.
  EXPECT_TRUE(saturated);
  EXPECT_LE(w.maxCoeff(), params.rotor_speed_max_radps);
  EXPECT_GE(w.minCoeff(), params.rotor_speed_min_radps);
  const Eigen::Vector4d wrench = mixer.Wrench(w);
  const Eigen::Vector2d rp = wrench.segment<2>(1);
  EXPECT_NEAR(rp.normalized().dot(moment.head<2>().normalized()), 1.0, 1e-12);
  EXPECT_NEAR(w.maxCoeff(), params.rotor_speed_max_radps, 1e-9);
  EXPECT_NEAR(w.minCoeff(), params.rotor_speed_min_radps, 1e-9);
  EXPECT_NEAR(wrench[3], 0.0, 1e-9);
}

TEST(Mixer, RollAtLowThrustKeepsItsAuthority) {
  // GIVEN a thrust request so low that a roll moment would push rotors below w_min
  const QuadrotorParams params;
  const Mixer mixer(params);
  const Eigen::Vector3d moment(0.3, 0.0, 0.0);
  bool saturated = false;
  const Eigen::Vector4d wrench = mixer.Wrench(mixer.RotorSpeeds(0.5, moment, &saturated));
  // THEN the collective is raised just enough and the roll moment is produced in full
  EXPECT_TRUE(saturated);
  EXPECT_NEAR((wrench.tail<3>() - moment).norm(), 0.0, 1e-9);
  EXPECT_GT(wrench[0], 0.5);
  // AND at a thrust where it fits, thrust is kept exactly
  const Eigen::Vector4d fits = mixer.Wrench(mixer.RotorSpeeds(8.0, moment, &saturated));
  EXPECT_FALSE(saturated);
  EXPECT_NEAR(fits[0], 8.0, 1e-9);
}

TEST(Mixer, ThrustBeyondLimitsIsClamped) {
  const QuadrotorParams params;
  const Mixer mixer(params);
  bool saturated = false;
  const Eigen::Vector4d high = mixer.RotorSpeeds(1000.0, Eigen::Vector3d::Zero(), &saturated);
  EXPECT_TRUE(saturated);
  EXPECT_NEAR(high.minCoeff(), params.rotor_speed_max_radps, 1e-9);
  const Eigen::Vector4d low = mixer.RotorSpeeds(-5.0, Eigen::Vector3d::Zero(), &saturated);
  EXPECT_TRUE(saturated);
  EXPECT_EQ(low.maxCoeff(), params.rotor_speed_min_radps);
  const Eigen::Vector4d nan =
      mixer.RotorSpeeds(std::numeric_limits<double>::quiet_NaN(), Eigen::Vector3d::Zero());
  EXPECT_EQ(nan.maxCoeff(), params.rotor_speed_min_radps);
}

TEST(AttitudeFromForce, GivesThrustAlongForceAndHeadingAlongYaw) {
  const Eigen::Vector3d force(1.0, -2.0, 8.0);
  const DesiredAttitude att = AttitudeFromForce(force, Eigen::Vector3d::Zero(), 0.7, 0.0);
  const Eigen::Matrix3d& R = att.R_world_body;
  EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((R.col(2) - force.normalized()).norm(), 0.0, 1e-12);
  // b1 projected on the horizontal plane points along the yaw
  const Eigen::Vector2d heading = R.col(0).head<2>().normalized();
  EXPECT_NEAR(std::atan2(heading.y(), heading.x()), 0.7, 0.05);
  EXPECT_NEAR(R.col(1).dot(Eigen::Vector3d(std::cos(0.7), std::sin(0.7), 0.0)), 0.0, 1e-12);
}

TEST(AttitudeFromForce, BodyRatesMatchAFiniteDifferenceOfTheAttitude) {
  // GIVEN a force changing at a known rate and a yaw rate WHEN the desired attitude is
  // differentiated numerically THEN R^T dR/dt = hat(omega) with AttitudeFromForce's omega.
  const Eigen::Vector3d force(0.5, 1.0, 7.0);
  const Eigen::Vector3d force_rate(2.0, -1.0, 0.5);
  const double yaw = 0.3, yaw_rate = 0.8;
  const double h = 1e-6;
  const DesiredAttitude att = AttitudeFromForce(force, force_rate, yaw, yaw_rate);
  const Eigen::Matrix3d R_plus =
      AttitudeFromForce(force + h * force_rate, force_rate, yaw + h * yaw_rate, yaw_rate)
          .R_world_body;
  const Eigen::Matrix3d R_minus =
      AttitudeFromForce(force - h * force_rate, force_rate, yaw - h * yaw_rate, yaw_rate)
          .R_world_body;
  const Eigen::Matrix3d omega_hat = att.R_world_body.transpose() * (R_plus - R_minus) / (2 * h);
  const Eigen::Vector3d omega_fd(omega_hat(2, 1), omega_hat(0, 2), omega_hat(1, 0));
  // x and y are exact; z is Mellinger's approximation yaw_rate * (e3 . b3), good for small
  // tilts, so it is checked loosely.
  EXPECT_NEAR(omega_fd.x(), att.omega_body_radps.x(), 1e-6);
  EXPECT_NEAR(omega_fd.y(), att.omega_body_radps.y(), 1e-6);
  EXPECT_NEAR(omega_fd.z(), att.omega_body_radps.z(), 0.05);
}

TEST(ControllerGains, DefaultsAreTheDefaultAirframesTuning) {
  const ControllerGains defaults;
  const ControllerGains derived = ControllerGains::ForAirframe(QuadrotorParams{});
  EXPECT_NEAR((defaults.k_position_N_per_m - derived.k_position_N_per_m).norm(), 0.0, 1e-9);
  EXPECT_NEAR((defaults.k_velocity_Ns_per_m - derived.k_velocity_Ns_per_m).norm(), 0.0, 1e-9);
  EXPECT_NEAR((defaults.k_attitude_Nm_per_rad - derived.k_attitude_Nm_per_rad).norm(), 0.0, 1e-9);
  EXPECT_NEAR((defaults.k_body_rate_Nms_per_rad - derived.k_body_rate_Nms_per_rad).norm(), 0.0,
              1e-9);
  ControllerGains bad;
  bad.k_attitude_Nm_per_rad.x() = 0.0;
  EXPECT_THROW(GeometricController(QuadrotorParams{}, bad), std::runtime_error);
}

TEST(GeometricController, AtTheReferenceItCommandsHover) {
  // GIVEN a drone exactly at a hover reference WHEN the controller runs THEN it asks for the
  // weight as thrust, no moment, and hover speed on every rotor.
  const QuadrotorParams params;
  GeometricController controller(params);
  const QuadrotorState s = HoverState(params, {1.0, 1.0, 2.0});
  ControlOutput out;
  ASSERT_EQ(controller.Compute(s, Reference::Hold(s.p_world, 0.0), &out), Status::kOk);
  EXPECT_NEAR(out.thrust_N, params.mass_kg * params.gravity_mps2, 1e-9);
  EXPECT_NEAR(out.moment_body_Nm.norm(), 0.0, 1e-12);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(out.rotor_speed_cmd_radps[i], params.HoverRotorSpeed(), 1e-6);
  }
  EXPECT_FALSE(out.saturated);
}

TEST(GeometricController, NanReferenceHoldsTheLastValidPosition) {
  // GIVEN a controller that last saw a valid reference at p0
  const QuadrotorParams params;
  GeometricController controller(params);
  const QuadrotorState s = HoverState(params, {0.0, 0.0, 2.0});
  ControlOutput good;
  Reference ref = Reference::Hold({0.5, 0.0, 2.0}, 0.2);
  ASSERT_EQ(controller.Compute(s, ref, &good), Status::kOk);
  // WHEN the next reference is NaN
  Reference bad = ref;
  bad.v_world.x() = std::numeric_limits<double>::quiet_NaN();
  ControlOutput held;
  // THEN the status says so and the command is the one for holding p0 at rest
  EXPECT_EQ(controller.Compute(s, bad, &held), Status::kInvalidReference);
  EXPECT_TRUE(held.rotor_speed_cmd_radps.allFinite());
  EXPECT_NEAR((held.rotor_speed_cmd_radps - good.rotor_speed_cmd_radps).norm(), 0.0, 1e-9);
}

TEST(GeometricController, NanReferenceWithoutHistoryHoldsWhereTheDroneIs) {
  const QuadrotorParams params;
  GeometricController controller(params);
  const QuadrotorState s = HoverState(params, {3.0, 4.0, 1.0});
  Reference bad;
  bad.p_world.z() = std::numeric_limits<double>::infinity();
  ControlOutput out;
  EXPECT_EQ(controller.Compute(s, bad, &out), Status::kInvalidReference);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(out.rotor_speed_cmd_radps[i], params.HoverRotorSpeed(), 1e-6);
  }
}

TEST(GeometricController, TippedOverDroneGetsMinimumRotorSpeed) {
  // GIVEN a drone rolled 120 deg (body z below the horizon)
  const QuadrotorParams params;
  GeometricController controller(params);
  QuadrotorState s = HoverState(params, {0.0, 0.0, 2.0});
  s.q_world_body = Eigen::AngleAxisd(2.1, Eigen::Vector3d::UnitX());
  ControlOutput out;
  // WHEN the controller runs THEN it reports kTippedOver and cuts the rotors to w_min
  EXPECT_EQ(controller.Compute(s, Reference::Hold({0.0, 0.0, 2.0}, 0.0), &out),
            Status::kTippedOver);
  EXPECT_EQ(out.rotor_speed_cmd_radps.maxCoeff(), params.rotor_speed_min_radps);
  // AND a drone tilted 60 deg is still controlled
  s.q_world_body = Eigen::AngleAxisd(1.05, Eigen::Vector3d::UnitX());
  EXPECT_EQ(controller.Compute(s, Reference::Hold({0.0, 0.0, 2.0}, 0.0), &out), Status::kOk);
  EXPECT_GT(out.rotor_speed_cmd_radps.maxCoeff(), params.rotor_speed_min_radps);
}

TEST(GeometricController, NanStateIsReported) {
  const QuadrotorParams params;
  GeometricController controller(params);
  QuadrotorState s = HoverState(params, {0.0, 0.0, 2.0});
  s.omega_body_radps.y() = std::numeric_limits<double>::quiet_NaN();
  ControlOutput out;
  EXPECT_EQ(controller.Compute(s, Reference::Hold({0.0, 0.0, 2.0}, 0.0), &out),
            Status::kInvalidState);
  EXPECT_EQ(out.rotor_speed_cmd_radps.maxCoeff(), params.rotor_speed_min_radps);
}

TEST(Reference, ExtrapolationIsTheTaylorPolynomial) {
  Reference r;
  r.p_world = {1, 2, 3};
  r.v_world = {0.5, 0, 0};
  r.a_world = {0, 1, 0};
  r.j_world = {0, 0, 6};
  r.yaw_rad = 0.1;
  r.yaw_rate_radps = 1.0;
  const Reference e = r.Extrapolated(2.0);
  EXPECT_NEAR((e.p_world - Eigen::Vector3d(2.0, 4.0, 11.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((e.v_world - Eigen::Vector3d(0.5, 2.0, 12.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((e.a_world - Eigen::Vector3d(0.0, 1.0, 12.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(e.yaw_rad, 2.1, 1e-12);
}

}  // namespace
}  // namespace sprr::dynamics
