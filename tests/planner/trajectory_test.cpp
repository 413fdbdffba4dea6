#include "sprr/planner/trajectory.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace sprr::planner {
namespace {

constexpr double kTol = 1e-12;

Trajectory::Coeffs RandomCoeffs(std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Trajectory::Coeffs c;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < Trajectory::kNumCoeffs; ++k) c(r, k) = u(*rng);
  }
  return c;
}

Eigen::Vector3d Poly(const Trajectory::Coeffs& c, double s) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < Trajectory::kNumCoeffs; ++k) p += c.col(k) * std::pow(s, k);
  return p;
}

TEST(TrajectoryTest, EvaluatesEachPieceInItsLocalTime) {
  // GIVEN a trajectory of three pieces with random coefficients
  std::mt19937_64 rng(7);
  const std::vector<double> durations = {0.5, 1.25, 0.8};
  std::vector<Trajectory::Coeffs> coeffs;
  Trajectory traj;
  for (double d : durations) {
    coeffs.push_back(RandomCoeffs(&rng));
    ASSERT_TRUE(traj.AddPiece(d, coeffs.back()));
  }
  // THEN the duration is the sum and positions are the pieces' polynomials in local time
  EXPECT_EQ(traj.num_pieces(), 3);
  EXPECT_NEAR(traj.Duration(), 2.55, kTol);
  EXPECT_TRUE(traj.Position(0.2).isApprox(Poly(coeffs[0], 0.2), kTol));
  EXPECT_TRUE(traj.Position(0.5 + 1.0).isApprox(Poly(coeffs[1], 1.0), kTol));
  EXPECT_TRUE(traj.Position(1.75 + 0.3).isApprox(Poly(coeffs[2], 0.3), kTol));
}

TEST(TrajectoryTest, ClampsTimeOutsideTheDuration) {
  // GIVEN a two-piece trajectory
  std::mt19937_64 rng(11);
  Trajectory traj;
  ASSERT_TRUE(traj.AddPiece(1.0, RandomCoeffs(&rng)));
  ASSERT_TRUE(traj.AddPiece(2.0, RandomCoeffs(&rng)));
  // WHEN evaluated before the start, after the end, and at NaN
  const TrajectoryState before = traj.Evaluate(-5.0);
  const TrajectoryState start = traj.Evaluate(0.0);
  const TrajectoryState after = traj.Evaluate(100.0);
  const TrajectoryState end = traj.Evaluate(traj.Duration());
  const TrajectoryState nan = traj.Evaluate(std::nan(""));
  // THEN the state is that at the nearest end
  EXPECT_TRUE(before.p.isApprox(start.p) && before.v.isApprox(start.v) &&
              before.a.isApprox(start.a));
  EXPECT_TRUE(after.p.isApprox(end.p) && after.v.isApprox(end.v) && after.j.isApprox(end.j));
  EXPECT_TRUE(nan.p.isApprox(start.p));
}

TEST(TrajectoryTest, DerivativesMatchFiniteDifferences) {
  // GIVEN a random piece
  std::mt19937_64 rng(13);
  Trajectory traj;
  ASSERT_TRUE(traj.AddPiece(1.5, RandomCoeffs(&rng)));
  constexpr double kStep = 1e-5;
  for (double t : {0.1, 0.7, 1.3}) {
    // THEN v, a, j are the central differences of p, v, a
    const TrajectoryState x = traj.Evaluate(t);
    EXPECT_TRUE(
        x.v.isApprox((traj.Position(t + kStep) - traj.Position(t - kStep)) / (2 * kStep), 1e-8));
    EXPECT_TRUE(
        x.a.isApprox((traj.Velocity(t + kStep) - traj.Velocity(t - kStep)) / (2 * kStep), 1e-8));
    EXPECT_TRUE(x.j.isApprox(
        (traj.Acceleration(t + kStep) - traj.Acceleration(t - kStep)) / (2 * kStep), 1e-8));
    EXPECT_TRUE(x.j.isApprox(traj.Jerk(t)));
  }
}

TEST(TrajectoryTest, JerkEnergyMatchesNumericalIntegral) {
  // GIVEN two random pieces
  std::mt19937_64 rng(17);
  Trajectory traj;
  ASSERT_TRUE(traj.AddPiece(0.9, RandomCoeffs(&rng)));
  ASSERT_TRUE(traj.AddPiece(1.4, RandomCoeffs(&rng)));
  // WHEN the squared jerk is integrated by Simpson's rule on each piece
  constexpr int kIntervals = 2000;
  double integral = 0.0;
  double t0 = 0.0;
  for (int i = 0; i < traj.num_pieces(); ++i) {
    const double h = traj.PieceDuration(i) / kIntervals;
    for (int k = 0; k <= kIntervals; ++k) {
      const double w = (k == 0 || k == kIntervals) ? 1.0 : (k % 2 == 1 ? 4.0 : 2.0);
      // Sample just inside the piece so that the joint belongs to the right piece.
      const double s = std::clamp(k * h, 1e-12, traj.PieceDuration(i) - 1e-12);
      integral += w * h / 3.0 * traj.Jerk(t0 + s).squaredNorm();
    }
    t0 += traj.PieceDuration(i);
  }
  // THEN it matches the closed form
  EXPECT_NEAR(traj.JerkEnergy(), integral, 1e-6 * integral);
}

TEST(TrajectoryTest, RejectsInvalidPiecesAndOverflow) {
  std::mt19937_64 rng(19);
  Trajectory traj;
  EXPECT_FALSE(traj.AddPiece(0.0, RandomCoeffs(&rng)));
  EXPECT_FALSE(traj.AddPiece(-1.0, RandomCoeffs(&rng)));
  EXPECT_FALSE(traj.AddPiece(std::nan(""), RandomCoeffs(&rng)));
  Trajectory::Coeffs bad = RandomCoeffs(&rng);
  bad(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(traj.AddPiece(1.0, bad));
  EXPECT_TRUE(traj.empty());
  for (int i = 0; i < Trajectory::kMaxPieces; ++i)
    ASSERT_TRUE(traj.AddPiece(0.1, RandomCoeffs(&rng)));
  EXPECT_FALSE(traj.AddPiece(0.1, RandomCoeffs(&rng)));
  EXPECT_EQ(traj.num_pieces(), Trajectory::kMaxPieces);
}

TEST(TrajectoryTest, EmptyTrajectoryEvaluatesToZero) {
  const Trajectory traj;
  EXPECT_EQ(traj.Duration(), 0.0);
  EXPECT_TRUE(traj.Evaluate(1.0).p.isZero());
  EXPECT_EQ(CheckTrajectory(traj, {}, 0.01).max_violation_m, 0.0);
}

TEST(TrajectoryTest, CopyIsIndependent) {
  std::mt19937_64 rng(23);
  Trajectory a;
  ASSERT_TRUE(a.AddPiece(1.0, RandomCoeffs(&rng)));
  Trajectory b = a;
  ASSERT_TRUE(b.AddPiece(1.0, RandomCoeffs(&rng)));
  EXPECT_EQ(a.num_pieces(), 1);
  EXPECT_EQ(b.num_pieces(), 2);
  EXPECT_TRUE(a.Position(0.5).isApprox(b.Position(0.5)));
}

TEST(TrajectoryTest, CheckReportsViolationSpeedAndAcceleration) {
  // GIVEN a straight line p(t) = (t^2, 0, 0) on [0, 2] and the halfspace x <= 3
  Trajectory::Coeffs c = Trajectory::Coeffs::Zero();
  c(0, 2) = 1.0;
  Trajectory traj;
  ASSERT_TRUE(traj.AddPiece(2.0, c));
  Halfspace wall;
  wall.normal = Eigen::Vector3d::UnitX();
  wall.offset = 3.0;
  // WHEN checked densely
  const TrajectoryCheck check = CheckTrajectory(traj, {wall}, 1e-3);
  // THEN it goes 1 m past the wall, at speed up to 4 m/s and acceleration 2 m/s^2
  EXPECT_NEAR(check.max_violation_m, 1.0, 1e-9);
  EXPECT_NEAR(check.max_speed_mps, 4.0, 1e-9);
  EXPECT_NEAR(check.max_accel_mps2, 2.0, 1e-9);
}

}  // namespace
}  // namespace sprr::planner
