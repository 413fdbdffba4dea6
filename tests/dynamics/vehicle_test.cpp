#include "sprr/dynamics/vehicle.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>

#include "sprr/dynamics/figure_eight.h"

// Counts operator new calls so that a test can check that the control loop does not allocate.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace sprr::dynamics {
namespace {

constexpr double kTickS = 0.002;  // 500 Hz

// The state a drone flying `ref` exactly would have: position, velocity, flat attitude,
// rotors at the speed of the flat thrust.
QuadrotorState MatchingState(const QuadrotorParams& params, const Reference& ref) {
  TrajectoryVehicle perfect(params);
  QuadrotorState s;
  s.p_world = ref.p_world;
  perfect.Reset(s);
  // A vanishing step lands on the reference itself.
  perfect.Step(ref, 1e-12);
  return perfect.state();
}

struct TrackingResult {
  double rms_m = 0.0;
  double max_m = 0.0;
  double max_rotor_speed_radps = 0.0;
  double min_rotor_speed_radps = std::numeric_limits<double>::infinity();
  double max_quaternion_norm_error = 0.0;
  int non_ok_steps = 0;
  double wall_s = 0.0;
};

// Flies `curve` for duration_s at the controller rate, one Step per tick, and records the
// position error after settle_s.
TrackingResult FlyFullVehicle(const FigureEight& curve, double duration_s, double settle_s,
                              FullVehicle* vehicle) {
  const QuadrotorParams& params = vehicle->model().params();
  EXPECT_EQ(vehicle->Reset(MatchingState(params, curve.At(0.0))), Status::kOk);
  TrackingResult result;
  double sum_sq = 0.0;
  int samples = 0;
  const int ticks = static_cast<int>(std::lround(duration_s / kTickS));
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < ticks; ++i) {
    if (vehicle->Step(curve.At(i * kTickS), kTickS) != Status::kOk) ++result.non_ok_steps;
    const QuadrotorState& s = vehicle->state();
    result.max_rotor_speed_radps =
        std::max(result.max_rotor_speed_radps, s.rotor_speed_radps.maxCoeff());
    result.min_rotor_speed_radps =
        std::min(result.min_rotor_speed_radps, s.rotor_speed_radps.minCoeff());
    result.max_quaternion_norm_error =
        std::max(result.max_quaternion_norm_error, std::abs(s.q_world_body.norm() - 1.0));
    const double t = (i + 1) * kTickS;
    if (t >= settle_s) {
      const double e = (s.p_world - curve.At(t).p_world).norm();
      sum_sq += e * e;
      result.max_m = std::max(result.max_m, e);
      ++samples;
    }
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.rms_m = std::sqrt(sum_sq / std::max(samples, 1));
  return result;
}

TEST(Fidelity, NamesRoundTrip) {
  for (Fidelity f : {Fidelity::kKinematic, Fidelity::kTrajectory, Fidelity::kFull}) {
    Fidelity parsed = Fidelity::kKinematic;
    ASSERT_TRUE(ParseFidelity(ToString(f), &parsed));
    EXPECT_EQ(parsed, f);
    EXPECT_EQ(MakeVehicle(f)->fidelity(), f);
  }
  Fidelity unchanged = Fidelity::kTrajectory;
  EXPECT_FALSE(ParseFidelity("Full", &unchanged));
  EXPECT_EQ(unchanged, Fidelity::kTrajectory);
}

TEST(FullVehicle, HoldsAHoverReferenceWithinOneMillimetre) {
  // GIVEN the full model at rest at hover rotor speed under the controller
  const QuadrotorParams params;
  FullVehicle vehicle(VehicleConfig{});
  QuadrotorState s;
  s.p_world = {2.0, 3.0, 1.5};
  s.rotor_speed_radps.setConstant(params.HoverRotorSpeed());
  ASSERT_EQ(vehicle.Reset(s), Status::kOk);
  const Reference hold = Reference::Hold(s.p_world, 0.0);
  // WHEN it is asked to hold that point for 10 s, in 50 Hz steps of 10 controller ticks
  double max_drift_m = 0.0;
  for (int i = 0; i < 500; ++i) {
    ASSERT_EQ(vehicle.Step(hold, 0.02), Status::kOk);
    max_drift_m = std::max(max_drift_m, (vehicle.state().p_world - s.p_world).norm());
  }
  // THEN it stays within 1 mm and 10 s of model time passed
  EXPECT_LT(max_drift_m, 1e-3);
  EXPECT_NEAR(vehicle.time_s(), 10.0, 1e-9);
  EXPECT_EQ(vehicle.model().stats().ticks, 5000);
}

TEST(FullVehicle, TracksTheFigureEightAtOneMetrePerSecond) {
  // GIVEN a figure-eight with top speed 1 m/s and a drone starting on it at its state
  const FigureEight curve = FigureEight::WithTopSpeed(2.0, 1.0);
  ASSERT_NEAR(curve.TopSpeed(), 1.0, 1e-12);
  FullVehicle vehicle(VehicleConfig{});
  // WHEN the full model flies it for 60 s with the controller at 500 Hz
  const TrackingResult r = FlyFullVehicle(curve, 60.0, 1.0, &vehicle);
  // THEN after a 1 s settle the RMS error is <= 5 cm and the worst <= 15 cm, every tick ok
  EXPECT_LE(r.rms_m, 0.05);
  EXPECT_LE(r.max_m, 0.15);
  EXPECT_EQ(r.non_ok_steps, 0);
  EXPECT_LE(r.max_rotor_speed_radps, vehicle.model().params().rotor_speed_max_radps);
  // The `dynamics` benchmark numbers, measured here and printed, never asserted.
  const IntegratorStats& stats = vehicle.model().stats();
  std::printf(
      "[dynamics] figure-eight 60 s @ 500 Hz: realtime_factor=%.1f tracking_rms_m=%.5f "
      "tracking_max_m=%.5f cvode_steps_per_tick=%.2f rhs_per_tick=%.2f\n",
      60.0 / r.wall_s, r.rms_m, r.max_m, static_cast<double>(stats.steps) / stats.ticks,
      static_cast<double>(stats.rhs_evals) / stats.ticks);
  RecordProperty("realtime_factor", std::to_string(60.0 / r.wall_s));
  RecordProperty("tracking_rms_m", std::to_string(r.rms_m));
}

// The tight settings the default ones are held against.
VehicleConfig TightIntegration() {
  VehicleConfig c;
  c.integrator.rel_tol = 1e-10;
  c.integrator.abs_tol_position_m = 1e-12;
  c.integrator.abs_tol_velocity_mps = 1e-12;
  c.integrator.abs_tol_quaternion = 1e-12;
  c.integrator.abs_tol_body_rate_radps = 1e-10;
  c.integrator.initial_step_tick_fraction = 0.0;
  return c;
}

TEST(FullVehicle, DefaultTolerancesAgreeWithATightIntegration) {
  // GIVEN two drones on the same figure-eight, one with the default (fast) CVODE settings and
  // one with rtol 1e-10 and CVODE's own step estimate
  const FigureEight curve = FigureEight::WithTopSpeed(2.0, 1.0);
  FullVehicle fast(VehicleConfig{});
  FullVehicle tight(TightIntegration());
  const QuadrotorState start = MatchingState(QuadrotorParams{}, curve.At(0.0));
  ASSERT_EQ(fast.Reset(start), Status::kOk);
  ASSERT_EQ(tight.Reset(start), Status::kOk);
  // WHEN both fly 20 s THEN their positions never differ by more than 1 mm
  double max_gap_m = 0.0;
  for (int i = 0; i < 10000; ++i) {
    ASSERT_EQ(fast.Step(curve.At(i * kTickS), kTickS), Status::kOk);
    ASSERT_EQ(tight.Step(curve.At(i * kTickS), kTickS), Status::kOk);
    max_gap_m = std::max(max_gap_m, (fast.state().p_world - tight.state().p_world).norm());
  }
  EXPECT_LT(max_gap_m, 1e-3);
  RecordProperty("max_gap_m", std::to_string(max_gap_m));
}

TEST(FullVehicle, DefaultTolerancesAgreeWithATightIntegrationWhenTheReferenceJumps) {
  // GIVEN two hovering drones, one with the default CVODE settings and one with tight ones,
  // and a reference that jumps 0.1 m every 0.2 s, as a replan can make it (the rotor
  // commands then change from tick to tick, which the smooth figure-eight never does)
  FullVehicle fast(VehicleConfig{});
  FullVehicle tight(TightIntegration());
  QuadrotorState start;
  start.p_world = {2.0, 2.0, 2.0};
  start.rotor_speed_radps.setConstant(QuadrotorParams{}.HoverRotorSpeed());
  ASSERT_EQ(fast.Reset(start), Status::kOk);
  ASSERT_EQ(tight.Reset(start), Status::kOk);
  // WHEN both fly 10 s of it
  double max_gap_m = 0.0;
  for (int i = 0; i < 5000; ++i) {
    Reference ref;
    const int hop = (i / 100) % 4;
    ref.p_world = start.p_world + Eigen::Vector3d(0.1 * (hop & 1), 0.1 * (hop >> 1), 0.0);
    ASSERT_EQ(fast.Step(ref, kTickS), Status::kOk);
    ASSERT_EQ(tight.Step(ref, kTickS), Status::kOk);
    max_gap_m = std::max(max_gap_m, (fast.state().p_world - tight.state().p_world).norm());
  }
  // THEN their positions never differ by more than 1 mm, and the default settings took
  // fewer than three CVODE steps per tick on average
  EXPECT_LT(max_gap_m, 1e-3);
  const IntegratorStats& stats = fast.model().stats();
  EXPECT_LT(static_cast<double>(stats.steps) / stats.ticks, 3.0);
  std::printf("[dynamics] reference jumps: max_gap_m=%.2e cvode_steps_per_tick=%.2f\n", max_gap_m,
              static_cast<double>(stats.steps) / stats.ticks);
}

TEST(FullVehicle, StepDoesNotAllocateOnceWarm) {
  // GIVEN a full vehicle that has flown one tick WHEN it flies 2 s more (and a kinematic and
  // a trajectory vehicle step too) THEN no step calls operator new.
  const FigureEight curve;
  FullVehicle full(VehicleConfig{});
  KinematicVehicle kinematic(KinematicParams{});
  TrajectoryVehicle perfect(QuadrotorParams{});
  ASSERT_EQ(full.Reset(MatchingState(QuadrotorParams{}, curve.At(0.0))), Status::kOk);
  ASSERT_EQ(full.Step(curve.At(0.0), kTickS), Status::kOk);
  const long before = g_allocations.load();
  for (int i = 1; i < 1000; ++i) {
    const Reference ref = curve.At(i * kTickS);
    full.Step(ref, kTickS);
    kinematic.Step(ref, kTickS);
    perfect.Step(ref, kTickS);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(FullVehicle, QuaternionStaysUnitOverAggressiveFlight) {
  // GIVEN a fast figure-eight (4 m/s, 8 m/s^2, yaw swinging +-1.5 rad)
  FigureEight curve = FigureEight::WithTopSpeed(2.0, 4.0);
  curve.yaw_amplitude_rad = 1.5;
  FullVehicle vehicle(VehicleConfig{});
  // WHEN flown for 60 s
  const TrackingResult r = FlyFullVehicle(curve, 60.0, 1.0, &vehicle);
  // THEN |q| stays 1 within 1e-9 at every tick, and even before the per-tick
  // renormalisation CVODE kept it within 1e-6
  EXPECT_LE(r.max_quaternion_norm_error, 1e-9);
  EXPECT_LE(vehicle.model().stats().max_quaternion_norm_error, 1e-6);
  EXPECT_EQ(r.non_ok_steps, 0);
  EXPECT_LT(r.max_m, 0.5);  // and it still follows the curve
}

TEST(FullVehicle, RotorSpeedsStayWithinLimitsUnderSaturatingCommands) {
  // GIVEN a hovering drone WHEN the reference jumps 4 m sideways and 2 m down with a yaw
  // step, then 5 m up with the opposite yaw step (far beyond what the rotors can follow)
  const QuadrotorParams params;
  FullVehicle vehicle(VehicleConfig{});
  QuadrotorState s;
  s.p_world = {5.0, 5.0, 10.0};
  s.rotor_speed_radps.setConstant(params.HoverRotorSpeed());
  ASSERT_EQ(vehicle.Reset(s), Status::kOk);
  bool saw_saturation = false;
  const Reference jumps[2] = {Reference::Hold({9.0, 5.0, 8.0}, 1.5),
                              Reference::Hold({9.0, 5.0, 13.0}, -1.5)};
  for (const Reference& target : jumps) {
    for (int i = 0; i < 2000; ++i) {
      ASSERT_EQ(vehicle.Step(target, kTickS), Status::kOk);
      const Eigen::Vector4d& w = vehicle.state().rotor_speed_radps;
      const Eigen::Vector4d& cmd = vehicle.model().applied_command_radps();
      // THEN rotor speeds and their commands never leave [w_min, w_max]
      ASSERT_LE(w.maxCoeff(), params.rotor_speed_max_radps);
      ASSERT_GE(w.minCoeff(), params.rotor_speed_min_radps);
      ASSERT_LE(cmd.maxCoeff(), params.rotor_speed_max_radps);
      ASSERT_GE(cmd.minCoeff(), params.rotor_speed_min_radps);
      saw_saturation = saw_saturation || vehicle.last_output().saturated;
    }
  }
  EXPECT_TRUE(saw_saturation);  // the test did push the mixer into its limits
  // AND the drone got there without tipping over (every step returned kOk)
  EXPECT_LT((vehicle.state().p_world - jumps[1].p_world).norm(), 0.05);
}

TEST(FullVehicle, NanReferenceHoversInPlace) {
  // GIVEN a drone flying the figure-eight
  const FigureEight curve;
  FullVehicle vehicle(VehicleConfig{});
  ASSERT_EQ(vehicle.Reset(MatchingState(vehicle.model().params(), curve.At(0.0))), Status::kOk);
  for (int i = 0; i < 500; ++i) ASSERT_EQ(vehicle.Step(curve.At(i * kTickS), kTickS), Status::kOk);
  const Eigen::Vector3d last_good = curve.At(499 * kTickS).p_world;
  // WHEN the reference turns NaN for 5 s
  Reference bad = curve.At(1.0);
  bad.a_world.y() = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 250; ++i) {
    // THEN every step reports it and the drone brakes to a hover at the last valid point
    ASSERT_EQ(vehicle.Step(bad, 0.02), Status::kInvalidReference);
  }
  EXPECT_TRUE(vehicle.state().p_world.allFinite());
  EXPECT_LT((vehicle.state().p_world - last_good).norm(), 0.02);
  EXPECT_LT(vehicle.state().v_world.norm(), 0.01);
  // AND a valid reference is tracked again afterwards
  EXPECT_EQ(vehicle.Step(Reference::Hold(last_good, 0.0), 0.02), Status::kOk);
}

TEST(FullVehicle, TippedOverIsReportedAndTheRotorsAreCut) {
  // GIVEN a drone upside down at 20 m
  const QuadrotorParams params;
  FullVehicle vehicle(VehicleConfig{});
  QuadrotorState s;
  s.p_world = {0.0, 0.0, 20.0};
  s.q_world_body = Eigen::AngleAxisd(3.0, Eigen::Vector3d::UnitY());
  s.rotor_speed_radps.setConstant(params.HoverRotorSpeed());
  ASSERT_EQ(vehicle.Reset(s), Status::kOk);
  // WHEN it is stepped THEN the caller sees kTippedOver, the rotors spin down toward w_min
  // and the state stays finite
  for (int i = 0; i < 25; ++i) {
    ASSERT_EQ(vehicle.Step(Reference::Hold(s.p_world, 0.0), 0.02), Status::kTippedOver);
  }
  EXPECT_EQ(vehicle.last_output().rotor_speed_cmd_radps.maxCoeff(), params.rotor_speed_min_radps);
  EXPECT_LT(vehicle.state().rotor_speed_radps.maxCoeff(), 0.01 * params.HoverRotorSpeed());
  EXPECT_TRUE(vehicle.state().p_world.allFinite());
}

TEST(KinematicVehicle, NeverExceedsVMax) {
  // GIVEN random references near and far (paper eq. 1: |u| <= v_max)
  KinematicParams params;
  params.v_max_mps = 1.0;
  KinematicVehicle vehicle(params);
  ASSERT_EQ(vehicle.Reset(QuadrotorState{}), Status::kOk);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> pos(-20.0, 20.0);
  std::uniform_real_distribution<double> dt(0.001, 0.2);
  int reached = 0;
  for (int trial = 0; trial < 500; ++trial) {
    Reference ref;
    const Eigen::Vector3d before = vehicle.state().p_world;
    // every other reference within reach, the others far away
    ref.p_world = trial % 2 == 0 ? Eigen::Vector3d(pos(rng), pos(rng), pos(rng))
                                 : Eigen::Vector3d(before + 0.05 * Eigen::Vector3d::Random());
    const double dt_s = dt(rng);
    ASSERT_EQ(vehicle.Step(ref, dt_s), Status::kOk);
    const double moved_m = (vehicle.state().p_world - before).norm();
    // THEN neither the reported speed nor the distance moved exceeds v_max, the velocity is the
    // displacement over the step, and a reference within reach is reached exactly
    EXPECT_LE(vehicle.state().v_world.norm(), params.v_max_mps + 1e-9);
    EXPECT_LE(moved_m, params.v_max_mps * dt_s + 1e-9);
    EXPECT_NEAR((vehicle.state().v_world * dt_s - (vehicle.state().p_world - before)).norm(), 0.0,
                1e-12);
    if ((ref.p_world - before).norm() <= params.v_max_mps * dt_s) {
      EXPECT_EQ(vehicle.state().p_world, ref.p_world);
      ++reached;
    }
  }
  EXPECT_GT(reached, 100);
}

TEST(KinematicVehicle, StepsStraightToAFarTargetAndStops) {
  // GIVEN a static target 2 m away WHEN stepped at 10 Hz at 1 m/s THEN it is 0.1 m closer each
  // step, on it after 2 s, and stays there at rest
  KinematicVehicle vehicle(KinematicParams{});
  ASSERT_EQ(vehicle.Reset(QuadrotorState{}), Status::kOk);
  const Reference target = Reference::Hold({2.0, 0.0, 0.0}, 0.5);
  for (int i = 1; i <= 20; ++i) {
    ASSERT_EQ(vehicle.Step(target, 0.1), Status::kOk);
    EXPECT_NEAR(vehicle.state().p_world.x(), 0.1 * i, 1e-9);
  }
  ASSERT_EQ(vehicle.Step(target, 0.1), Status::kOk);
  EXPECT_EQ(vehicle.state().p_world, target.p_world);
  EXPECT_EQ(vehicle.state().v_world.norm(), 0.0);
  Reference bad = target;
  bad.yaw_rad = std::nan("");
  EXPECT_EQ(vehicle.Step(bad, 0.1), Status::kInvalidReference);
  EXPECT_EQ(vehicle.state().v_world.norm(), 0.0);
}

TEST(TrajectoryVehicle, StateIsTheReference) {
  // GIVEN the figure-eight WHEN the perfect-tracking vehicle steps along it THEN its state is
  // the reference at the step end, with the flat attitude.
  const QuadrotorParams params;
  const FigureEight curve;
  TrajectoryVehicle vehicle(params);
  ASSERT_EQ(vehicle.Reset(QuadrotorState{}), Status::kOk);
  for (int i = 0; i < 100; ++i) {
    const double t = i * 0.1;
    ASSERT_EQ(vehicle.Step(curve.At(t), 0.1), Status::kOk);
    const Reference expected = curve.At(t).Extrapolated(0.1);
    EXPECT_NEAR((vehicle.state().p_world - expected.p_world).norm(), 0.0, 1e-12);
    EXPECT_NEAR((vehicle.state().v_world - expected.v_world).norm(), 0.0, 1e-12);
    const Eigen::Vector3d thrust_dir = vehicle.state().q_world_body * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d expected_dir =
        (expected.a_world + params.gravity_mps2 * Eigen::Vector3d::UnitZ()).normalized();
    EXPECT_NEAR((thrust_dir - expected_dir).norm(), 0.0, 1e-9);
  }
  EXPECT_NEAR(vehicle.time_s(), 10.0, 1e-9);
}

TEST(FigureEight, DerivativesMatchFiniteDifferences) {
  const FigureEight curve = FigureEight::WithTopSpeed(2.5, 1.0);
  const double h = 1e-5;
  for (double t : {0.0, 1.3, 4.0, 9.7}) {
    const Reference r = curve.At(t), plus = curve.At(t + h), minus = curve.At(t - h);
    EXPECT_NEAR(((plus.p_world - minus.p_world) / (2 * h) - r.v_world).norm(), 0.0, 1e-8);
    EXPECT_NEAR(((plus.v_world - minus.v_world) / (2 * h) - r.a_world).norm(), 0.0, 1e-8);
    EXPECT_NEAR(((plus.a_world - minus.a_world) / (2 * h) - r.j_world).norm(), 0.0, 1e-8);
    EXPECT_NEAR((plus.yaw_rad - minus.yaw_rad) / (2 * h), r.yaw_rate_radps, 1e-8);
    EXPECT_LE(r.v_world.norm(), 1.0 + 1e-12);
  }
}

}  // namespace
}  // namespace sprr::dynamics
