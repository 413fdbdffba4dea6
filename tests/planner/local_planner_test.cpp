// The local planner on real corridors (issue 3: "Optimised trajectories, sampled every 1 ms:
// inside the SPRR within 1 cm, speed within 2 % of v_max, acceleration within 5 % of a_max, on
// 100 random corridors from the default map"; "start and end conditions"). The corridors are
// SPRRs of drones placed on the default map, so this test needs perception, the SPRR core and
// the planner together.

#include "sprr/planner/local_planner.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "sprr/perception/kdtree.h"
#include "sprr/perception/voxel_map.h"
#include "sprr/perception/world.h"
#include "sprr/planner/sprr.h"
#include "sprr/planner/trajectory.h"

namespace sprr {
namespace {

constexpr int kNumCorridors = 100;
constexpr int kMinOk = 95;
constexpr int kNumPursuers = 4;
constexpr std::uint64_t kSeedBase = 3000;
constexpr double kRSafeM = 0.33;
constexpr double kMaxStartSpeedMps = 0.8;
constexpr double kMaxStartAccelMps2 = 1.0;
constexpr double kGoalMinDistanceM = 2.0;
constexpr double kGoalMaxDistanceM = 6.0;
constexpr double kSampleDtS = 0.001;        // issue 3: sampled every 1 ms
constexpr double kRegionToleranceM = 0.01;  // issue 3: inside the SPRR within 1 cm
constexpr double kSpeedToleranceFraction = 0.02;
constexpr double kAccelToleranceFraction = 0.05;
constexpr double kStartTolerance = 1e-9;
constexpr double kEndTolerance = 1e-6;
constexpr double kTargetInsideToleranceM = 1e-9;

struct DefaultMap {
  perception::World world = perception::GenerateWorld({});
  perception::KdTree tree{world.points};
  perception::VoxelMap voxels{world.points, world.bounds, 0.0};  // what the drones route over
};

const DefaultMap& Map() {
  static const DefaultMap m;
  return m;
}

// A seeded team on the default map, pursuers 0..n-1 and the evader n: each drone drawn
// uniformly until it is 0.8 m from every obstacle point and Q's walls, pursuers 1.2 m apart and
// the evader 1.5 m from every pursuer (closer than a mission's starts, so that peers bound the
// regions more often).
std::vector<planner::AgentPosition> Team(const DefaultMap& m, std::uint64_t seed) {
  constexpr double kClearanceM = 0.8, kPursuerGapM = 1.2, kEvaderGapM = 1.5;
  std::mt19937_64 rng(seed);
  const Box inner = m.world.bounds.Inflated(-kClearanceM);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<planner::AgentPosition> team;
  while (static_cast<int>(team.size()) <= kNumPursuers) {
    const Eigen::Vector3d p =
        inner.min + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(inner.Size());
    const bool evader = static_cast<int>(team.size()) == kNumPursuers;
    bool ok = m.tree.NearestDistance(p) >= kClearanceM && !m.world.InsideObstacle(p);
    for (const planner::AgentPosition& q : team)
      ok = ok && (q.position - p).norm() >= (evader ? kEvaderGapM : kPursuerGapM);
    if (ok)
      team.push_back({static_cast<int>(team.size()),
                      evader ? planner::Role::kEvader : planner::Role::kPursuer, p});
  }
  return team;
}

// Uniform in the ball of the given radius.
Eigen::Vector3d RandomInBall(double radius, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Vector3d d(n(rng), n(rng), n(rng));
  return d.normalized() * radius * std::cbrt(u(rng));
}

Eigen::Vector3d RandomGoal(const Eigen::Vector3d& p, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(kGoalMinDistanceM, kGoalMaxDistanceM);
  const Eigen::Vector3d d(n(rng), n(rng), n(rng));
  return p + d.normalized() * u(rng);
}

// Worst violations of one plan, sampled every kSampleDtS and at the end.
struct DenseCheck {
  double max_violation_m = 0.0;
  double max_speed_mps = 0.0;
  double max_accel_mps2 = 0.0;
};

DenseCheck Sample(const planner::Trajectory& traj, const std::vector<Halfspace>& halfspaces) {
  DenseCheck c;
  const double duration_s = traj.Duration();
  const int n = static_cast<int>(std::ceil(duration_s / kSampleDtS));
  for (int k = 0; k <= n; ++k) {
    const planner::TrajectoryState s = traj.Evaluate(std::min(k * kSampleDtS, duration_s));
    for (const Halfspace& h : halfspaces)
      c.max_violation_m = std::max(c.max_violation_m, h.SignedDistance(s.p));
    c.max_speed_mps = std::max(c.max_speed_mps, s.v.norm());
    c.max_accel_mps2 = std::max(c.max_accel_mps2, s.a.norm());
  }
  return c;
}

TEST(LocalPlannerTest, PlansOnHundredRandomCorridorsStayInRegionAndLimits) {
  const DefaultMap& m = Map();
  planner::SprrParams params;
  params.world = m.world.bounds;
  params.r_plan_m = kRSafeM;
  const planner::SprrBuilder builder(&m.tree, params);
  const planner::LocalPlannerConfig config;
  planner::LocalPlanner local(&m.voxels, config);
  const double v_max = config.back_end.v_max_mps;
  const double a_max = config.back_end.a_max_mps2;

  std::map<std::string, int> status_counts;
  int num_ok = 0;
  double worst_violation_m = 0.0, worst_speed_mps = 0.0, worst_accel_mps2 = 0.0;
  int num_end_misses = 0, first_end_miss = -1;
  double worst_end_miss_m = 0.0;
  std::string braking;
  planner::Region region;
  for (int c = 0; c < kNumCorridors; ++c) {
    // GIVEN a drone of a seeded random team on the default map, its SPRR, a random start
    // velocity and acceleration and a random goal 2-6 m away
    std::mt19937_64 rng(kSeedBase + static_cast<std::uint64_t>(c));
    const std::vector<planner::AgentPosition> team = Team(m, kSeedBase + c);
    const std::size_t self = std::uniform_int_distribution<std::size_t>(0, team.size() - 1)(rng);
    std::vector<planner::AgentPosition> others;
    for (std::size_t k = 0; k < team.size(); ++k)
      if (k != self) others.push_back(team[k]);
    builder.Build(team[self], others, &region);
    ASSERT_TRUE(region.usable()) << "corridor " << c << ": " << planner::ToString(region.status);
    const Eigen::Vector3d p = team[self].position;
    const Eigen::Vector3d v = RandomInBall(kMaxStartSpeedMps, rng);
    const Eigen::Vector3d a = RandomInBall(kMaxStartAccelMps2, rng);
    const Eigen::Vector3d goal = RandomGoal(p, rng);

    // WHEN the local planner plans
    const planner::LocalPlan& plan = local.Plan(p, v, a, goal, region);
    const std::string status = planner::ToString(plan.status);
    ++status_counts[status];
    if (plan.status == planner::LocalPlanStatus::kOk) ++num_ok;
    if (plan.status == planner::LocalPlanStatus::kBraking) {
      braking += "corridor " + std::to_string(c) + " (front end " +
                 planner::ToString(plan.front_end) + ", back end " +
                 planner::ToString(plan.back_end) + ") ";
    }
    // Every failure is a plan that cannot be flown; whatever its cause it must be explained,
    // so a failed corridor fails the test with its details.
    EXPECT_NE(plan.status, planner::LocalPlanStatus::kFailed)
        << "corridor " << c << ": front end " << planner::ToString(plan.front_end) << ", back end "
        << planner::ToString(plan.back_end) << ", violation " << plan.check.max_violation_m
        << " m, speed " << plan.check.max_speed_mps << " m/s, accel " << plan.check.max_accel_mps2
        << " m/s^2, |v0| " << v.norm();
    if (plan.status == planner::LocalPlanStatus::kFailed) continue;

    // THEN, sampled every 1 ms, the trajectory stays in the region within 1 cm and within
    // 2 % of v_max and 5 % of a_max; it starts at the given state and ends at rest at the
    // target, which lies in the region
    const planner::Trajectory& traj = plan.trajectory;
    ASSERT_FALSE(traj.empty()) << "corridor " << c;
    const DenseCheck d = Sample(traj, region.halfspaces);
    worst_violation_m = std::max(worst_violation_m, d.max_violation_m);
    worst_speed_mps = std::max(worst_speed_mps, d.max_speed_mps);
    worst_accel_mps2 = std::max(worst_accel_mps2, d.max_accel_mps2);
    EXPECT_LE(d.max_violation_m, kRegionToleranceM) << "corridor " << c << " " << status;
    EXPECT_LE(d.max_speed_mps, (1.0 + kSpeedToleranceFraction) * v_max) << "corridor " << c;
    EXPECT_LE(d.max_accel_mps2, (1.0 + kAccelToleranceFraction) * a_max) << "corridor " << c;

    const planner::TrajectoryState s0 = traj.Evaluate(0.0);
    EXPECT_LT((s0.p - p).norm(), kStartTolerance) << "corridor " << c;
    EXPECT_LT((s0.v - v).norm(), kStartTolerance) << "corridor " << c;
    EXPECT_LT((s0.a - a).norm(), kStartTolerance) << "corridor " << c;
    const planner::TrajectoryState s1 = traj.Evaluate(traj.Duration());
    // LocalPlan::target is documented as where the plan goes; the trajectory must end there.
    const double end_miss_m = (s1.p - plan.target).norm();
    if (!(end_miss_m < kEndTolerance)) {
      ++num_end_misses;
      worst_end_miss_m = std::max(worst_end_miss_m, end_miss_m);
      if (first_end_miss < 0) first_end_miss = c;
    }
    // MINCO projects its goal into the region shrunk by margin_m (minco.h), so that is where the
    // trajectory really ends.
    double end_outside_m = -std::numeric_limits<double>::infinity();
    for (const Halfspace& h : region.halfspaces)
      end_outside_m = std::max(end_outside_m, h.SignedDistance(s1.p));
    EXPECT_LE(end_outside_m, -config.back_end.margin_m + kEndTolerance) << "corridor " << c;
    EXPECT_LT(s1.v.norm(), kEndTolerance) << "corridor " << c;
    EXPECT_LT(s1.a.norm(), kEndTolerance) << "corridor " << c;
    double target_outside_m = -std::numeric_limits<double>::infinity();
    for (const Halfspace& h : region.halfspaces)
      target_outside_m = std::max(target_outside_m, h.SignedDistance(plan.target));
    EXPECT_LE(target_outside_m, kTargetInsideToleranceM) << "corridor " << c;
  }

  EXPECT_GE(num_ok, kMinOk);
  EXPECT_EQ(num_end_misses, 0) << num_end_misses << " trajectories end up to " << worst_end_miss_m
                               << " m from plan.target (first: corridor " << first_end_miss << ")";
  std::string summary;
  for (const auto& [name, count] : status_counts)
    summary += name + "=" + std::to_string(count) + " ";
  RecordProperty("statuses", summary);
  RecordProperty("braking", braking);
  RecordProperty("end_misses", std::to_string(num_end_misses));
  RecordProperty("worst_end_miss_m", std::to_string(worst_end_miss_m));
  RecordProperty("worst_violation_m", std::to_string(worst_violation_m));
  RecordProperty("worst_speed_mps", std::to_string(worst_speed_mps));
  RecordProperty("worst_accel_mps2", std::to_string(worst_accel_mps2));
}

TEST(LocalPlannerTest, NanStartFailsWithoutTrajectory) {
  // GIVEN a usable region on the default map
  const DefaultMap& m = Map();
  planner::SprrParams params;
  params.world = m.world.bounds;
  params.r_plan_m = kRSafeM;
  const planner::SprrBuilder builder(&m.tree, params);
  const std::vector<planner::AgentPosition> team = Team(m, kSeedBase);
  const std::vector<planner::AgentPosition> others(team.begin() + 1, team.end());
  planner::Region region;
  builder.Build(team[0], others, &region);
  ASSERT_TRUE(region.usable());
  planner::LocalPlanner local(&m.voxels, planner::LocalPlannerConfig{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const Eigen::Vector3d goal = team[0].position + Eigen::Vector3d(1.0, 0.0, 0.0);

  // WHEN the start position, velocity or acceleration holds a NaN
  // THEN the plan fails and holds no trajectory
  const Eigen::Vector3d bad(nan, 0.0, 0.0);
  const planner::LocalPlan& p_nan = local.Plan(bad, zero, zero, goal, region);
  EXPECT_EQ(p_nan.status, planner::LocalPlanStatus::kFailed);
  EXPECT_TRUE(p_nan.trajectory.empty());
  EXPECT_EQ(local.Plan(team[0].position, bad, zero, goal, region).status,
            planner::LocalPlanStatus::kFailed);
  EXPECT_EQ(local.Plan(team[0].position, zero, bad, goal, region).status,
            planner::LocalPlanStatus::kFailed);
  // AND the planner still works afterwards
  EXPECT_EQ(local.Plan(team[0].position, zero, zero, goal, region).status,
            planner::LocalPlanStatus::kOk);
}

TEST(LocalPlannerTest, EmptyRegionFails) {
  // GIVEN an empty region: the SPRR of a drone that a peer sits on
  const DefaultMap& m = Map();
  planner::SprrParams params;
  params.world = m.world.bounds;
  params.r_plan_m = kRSafeM;
  const planner::SprrBuilder builder(&m.tree, params);
  const Eigen::Vector3d p(1.5, 1.5, 2.5);
  planner::Region region;
  builder.Build({0, planner::Role::kPursuer, p}, {{1, planner::Role::kPursuer, p}}, &region);
  ASSERT_EQ(region.status, planner::SprrStatus::kCoincidentPeer);
  planner::LocalPlanner local(&m.voxels, planner::LocalPlannerConfig{});

  // WHEN the planner plans in it, and in a default-constructed (empty) region
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const Eigen::Vector3d goal = p + Eigen::Vector3d(2.0, 0.0, 0.0);
  const planner::LocalPlan& plan = local.Plan(p, zero, zero, goal, region);
  // THEN both plans fail without a trajectory
  EXPECT_EQ(plan.status, planner::LocalPlanStatus::kFailed);
  EXPECT_TRUE(plan.trajectory.empty());
  EXPECT_EQ(local.Plan(p, zero, zero, goal, planner::Region{}).status,
            planner::LocalPlanStatus::kFailed);
}

}  // namespace
}  // namespace sprr
