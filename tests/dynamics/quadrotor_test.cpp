#include "sprr/dynamics/quadrotor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "sprr/dynamics/controller.h"

namespace sprr::dynamics {
namespace {

constexpr double kTickS = 0.002;  // 500 Hz

QuadrotorState HoverState(const QuadrotorParams& params, const Eigen::Vector3d& p_world) {
  QuadrotorState s;
  s.p_world = p_world;
  s.rotor_speed_radps.setConstant(params.HoverRotorSpeed());
  return s;
}

TEST(Quadrotor, HoversInPlaceAtHoverRotorSpeed) {
  // GIVEN the default airframe at rest with all rotors at hover speed
  const QuadrotorParams params;
  Quadrotor model(params);
  const Eigen::Vector3d start(1.0, 2.0, 3.0);
  ASSERT_EQ(model.Reset(HoverState(params, start)), Status::kOk);
  const Eigen::Vector4d cmd = Eigen::Vector4d::Constant(params.HoverRotorSpeed());
  // WHEN the hover command is held for 10 s at 500 Hz
  double max_drift_m = 0.0;
  for (int i = 0; i < 5000; ++i) {
    ASSERT_EQ(model.Step(cmd, kTickS), Status::kOk);
    max_drift_m = std::max(max_drift_m, (model.state().p_world - start).norm());
  }
  // THEN it never leaves a 1 mm ball
  EXPECT_LT(max_drift_m, 1e-3);
  EXPECT_NEAR(model.time_s(), 10.0, 1e-9);
}

TEST(Quadrotor, RotorsOffFallsFreely) {
  // GIVEN tight tolerances and a drone at rest with its rotors stopped
  const QuadrotorParams params;
  IntegratorOptions tight;
  tight.rel_tol = 1e-12;
  tight.abs_tol_position_m = 1e-12;
  tight.abs_tol_velocity_mps = 1e-12;
  Quadrotor model(params, tight);
  QuadrotorState s;
  s.p_world = {0.0, 0.0, 10.0};
  ASSERT_EQ(model.Reset(s), Status::kOk);
  // WHEN it falls for 1 s THEN z = z0 - g t^2 / 2 within 1e-6 m at every tick, x and y stay
  double max_error_m = 0.0;
  for (int i = 1; i <= 500; ++i) {
    ASSERT_EQ(model.Step(Eigen::Vector4d::Zero(), kTickS), Status::kOk);
    const double t = i * kTickS;
    const Eigen::Vector3d expected(0.0, 0.0, 10.0 - 0.5 * params.gravity_mps2 * t * t);
    max_error_m = std::max(max_error_m, (model.state().p_world - expected).norm());
  }
  EXPECT_LT(max_error_m, 1e-6);
  EXPECT_NEAR(model.state().v_world.z(), -params.gravity_mps2, 1e-6);
}

TEST(Quadrotor, MotorLagFollowsFirstOrderResponseAndSaturates) {
  // GIVEN rotors at rest, tight tolerances WHEN a command above w_max is held for one time
  // constant
  const QuadrotorParams params;
  IntegratorOptions tight;
  tight.rel_tol = 1e-10;
  Quadrotor model(params, tight);
  QuadrotorState s;
  s.p_world.z() = 100.0;
  ASSERT_EQ(model.Reset(s), Status::kOk);
  const double tau = params.motor_time_constant_s;
  const int ticks = static_cast<int>(std::lround(tau / 0.000125));
  for (int i = 0; i < ticks; ++i) {
    ASSERT_EQ(model.Step(Eigen::Vector4d::Constant(5000.0), 0.000125), Status::kOk);
  }
  // THEN the command was clipped to w_max and the rotors reached (1 - 1/e) of it
  EXPECT_DOUBLE_EQ(model.applied_command_radps()[0], params.rotor_speed_max_radps);
  const double expected = params.rotor_speed_max_radps * (1.0 - std::exp(-1.0));
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(model.state().rotor_speed_radps[i], expected, 1e-3);
  // AND after a long hold they sit at w_max, never above it
  for (int i = 0; i < 500; ++i)
    ASSERT_EQ(model.Step(Eigen::Vector4d::Constant(5000.0), kTickS), Status::kOk);
  EXPECT_LE(model.state().rotor_speed_radps.maxCoeff(), params.rotor_speed_max_radps);
  EXPECT_NEAR(model.state().rotor_speed_radps.minCoeff(), params.rotor_speed_max_radps, 1e-6);
}

TEST(Quadrotor, WrenchOfTheModelMatchesTheMixer) {
  // GIVEN random rotor speeds WHEN the model's accelerations are computed THEN thrust and
  // moments equal the mixer's allocation (one rotor layout, one sign convention).
  const QuadrotorParams params;
  const Mixer mixer(params);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> speed(200.0, 800.0);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix<double, 17, 1> x = Eigen::Matrix<double, 17, 1>::Zero();
    x[6] = 1.0;  // identity attitude
    for (int i = 0; i < 4; ++i) x[13 + i] = speed(rng);
    Eigen::Matrix<double, 17, 1> x_dot;
    QuadrotorDerivative(params, x, x.segment<4>(13), &x_dot);
    const Eigen::Vector4d wrench = mixer.Wrench(x.segment<4>(13));
    EXPECT_NEAR(params.mass_kg * (x_dot[5] + params.gravity_mps2), wrench[0], 1e-9);
    const Eigen::Vector3d moment = params.Inertia().cwiseProduct(x_dot.segment<3>(10));
    EXPECT_NEAR((moment - wrench.tail<3>()).norm(), 0.0, 1e-9);
    EXPECT_NEAR(x_dot.segment<4>(13).norm(), 0.0, 1e-9);  // command = state: no lag motion
  }
}

TEST(Quadrotor, RollMomentTiltsTowardMinusY) {
  // GIVEN the left rotors (0, 1) faster than the right ones WHEN the drone flies briefly
  // THEN it rolls positive about body x, i.e. its thrust tilts toward world -y.
  const QuadrotorParams params;
  Quadrotor model(params);
  ASSERT_EQ(model.Reset(HoverState(params, {0, 0, 5})), Status::kOk);
  const double w_h = params.HoverRotorSpeed();
  const Eigen::Vector4d cmd(w_h + 5.0, w_h + 5.0, w_h - 5.0, w_h - 5.0);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(model.Step(cmd, kTickS), Status::kOk);
  EXPECT_GT(model.state().omega_body_radps.x(), 0.0);
  EXPECT_LT(model.state().v_world.y(), 0.0);
}

TEST(Quadrotor, NonFiniteCommandStopsTheRotors) {
  // GIVEN a hovering drone WHEN a rotor command is NaN THEN that rotor is commanded to w_min
  // and the step still succeeds.
  const QuadrotorParams params;
  Quadrotor model(params);
  ASSERT_EQ(model.Reset(HoverState(params, {0, 0, 5})), Status::kOk);
  Eigen::Vector4d cmd = Eigen::Vector4d::Constant(params.HoverRotorSpeed());
  cmd[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(model.Step(cmd, kTickS), Status::kOk);
  EXPECT_EQ(model.applied_command_radps()[2], params.rotor_speed_min_radps);
  EXPECT_TRUE(model.state().p_world.allFinite());
}

TEST(Quadrotor, IntegratorFailureIsAStatusNotAnAbort) {
  // GIVEN an integrator allowed a single internal step per tick with absurd tolerances
  const QuadrotorParams params;
  IntegratorOptions starved;
  starved.max_num_steps = 1;
  starved.rel_tol = 1e-14;
  Quadrotor model(params, starved);
  ASSERT_EQ(model.Reset(HoverState(params, {0, 0, 5})), Status::kOk);
  const QuadrotorState before = model.state();
  // WHEN a tick is asked for THEN the caller gets kIntegratorFailure, the state and time
  // are those of the tick start, and CVODE's message is recorded rather than printed.
  const Status status = model.Step(Eigen::Vector4d::Constant(600.0), 0.01);
  EXPECT_EQ(status, Status::kIntegratorFailure);
  EXPECT_EQ(model.state().p_world, before.p_world);
  EXPECT_EQ(model.time_s(), 0.0);
  EXPECT_EQ(model.stats().failures, 1);
  EXPECT_FALSE(model.stats().last_error.empty());
  EXPECT_STREQ(ToString(status), "integrator_failure");
}

TEST(Quadrotor, RejectsInvalidResetAndStep) {
  const QuadrotorParams params;
  Quadrotor model(params);
  QuadrotorState s;
  s.v_world.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(model.Reset(s), Status::kInvalidArgument);
  EXPECT_EQ(model.Step(Eigen::Vector4d::Zero(), 0.0), Status::kInvalidArgument);
  EXPECT_EQ(model.Step(Eigen::Vector4d::Zero(), std::nan("")), Status::kInvalidArgument);
  QuadrotorParams bad;
  bad.mass_kg = -1.0;
  EXPECT_THROW(Quadrotor{bad}, std::runtime_error);
}

}  // namespace
}  // namespace sprr::dynamics
