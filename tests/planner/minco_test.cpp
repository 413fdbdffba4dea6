#include "sprr/planner/minco.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <random>
#include <stdexcept>
#include <tuple>
#include <vector>

// Counts heap allocations made through malloc (Eigen's and operator new's path on glibc)
// while g_count_allocations is set, to check that the hot path does not allocate.
namespace {
bool g_count_allocations = false;
long g_allocations = 0;
}  // namespace

extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  return __libc_malloc(size);
}

namespace sprr::planner {
namespace {

// d-th derivative of the quintic natural basis at s, as a row of 6.
Eigen::Matrix<double, 1, 6> Basis(double s, int d) {
  Eigen::Matrix<double, 1, 6> b = Eigen::Matrix<double, 1, 6>::Zero();
  for (int k = d; k < 6; ++k) {
    double f = 1.0;
    for (int r = 0; r < d; ++r) f *= k - r;
    b[k] = f * std::pow(s, k - d);
  }
  return b;
}

Eigen::Vector3d RandomVector(std::mt19937_64* rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return Eigen::Vector3d(u(*rng), u(*rng), u(*rng));
}

Eigen::Vector3d RandomUnit(std::mt19937_64* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(*rng), n(*rng), n(*rng));
  return v.normalized();
}

struct MincoInput {
  Eigen::Matrix3d start;
  Eigen::Matrix3d end;
  Eigen::Matrix3Xd q;
  Eigen::VectorXd t;
};

MincoInput RandomMincoInput(std::mt19937_64* rng, int m) {
  std::uniform_real_distribution<double> dur(0.3, 2.0);
  MincoInput in;
  in.start << RandomVector(rng, 2.0), RandomVector(rng, 1.0), RandomVector(rng, 2.0);
  in.end << RandomVector(rng, 2.0), RandomVector(rng, 1.0), RandomVector(rng, 2.0);
  in.q.resize(3, m - 1);
  for (int i = 0; i < m - 1; ++i) in.q.col(i) = RandomVector(rng, 3.0);
  in.t.resize(m);
  for (int i = 0; i < m; ++i) in.t[i] = dur(*rng);
  return in;
}

// Reference coefficients from a dense solve of the MINCO conditions written independently:
// start p, v, a; per joint p_i(T_i) = q_i, p_{i+1}(0) = q_i and continuity of derivatives 1-4;
// end p, v, a.
Eigen::MatrixX3d DenseCoefficients(const MincoInput& in) {
  const int m = static_cast<int>(in.t.size());
  const int n = 6 * m;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixX3d b = Eigen::MatrixX3d::Zero(n, 3);
  int row = 0;
  for (int d = 0; d < 3; ++d, ++row) {
    a.block<1, 6>(row, 0) = Basis(0.0, d);
    b.row(row) = in.start.col(d).transpose();
  }
  for (int i = 0; i + 1 < m; ++i) {
    a.block<1, 6>(row, 6 * i) = Basis(in.t[i], 0);
    b.row(row++) = in.q.col(i).transpose();
    a.block<1, 6>(row, 6 * (i + 1)) = Basis(0.0, 0);
    b.row(row++) = in.q.col(i).transpose();
    for (int d = 1; d <= 4; ++d, ++row) {
      a.block<1, 6>(row, 6 * i) = Basis(in.t[i], d);
      a.block<1, 6>(row, 6 * (i + 1)) = -Basis(0.0, d);
    }
  }
  for (int d = 0; d < 3; ++d, ++row) {
    a.block<1, 6>(row, 6 * (m - 1)) = Basis(in.t[m - 1], d);
    b.row(row) = in.end.col(d).transpose();
  }
  return a.fullPivLu().solve(b);
}

TEST(BandedSystemTest, SolveAndAdjointSolveMatchDenseLu) {
  // GIVEN random diagonally dominant banded matrices with various bandwidths
  std::mt19937_64 rng(101);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const auto& [n, lower, upper] :
       {std::tuple{1, 0, 0}, std::tuple{7, 2, 3}, std::tuple{30, 6, 6}, std::tuple{12, 1, 5}}) {
    BandedSystem banded;
    banded.Reset(n, lower, upper);
    Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = std::max(0, i - lower); j <= std::min(n - 1, i + upper); ++j) {
        dense(i, j) = (i == j) ? 10.0 + u(rng) : u(rng);
        banded(i, j) = dense(i, j);
      }
    }
    const Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Random(n, 3);
    // WHEN factorised and solved in place
    ASSERT_TRUE(banded.Factorize());
    Eigen::MatrixX3d x = rhs;
    banded.Solve(x);
    Eigen::MatrixX3d y = rhs;
    banded.SolveAdjoint(y);
    // THEN both agree with a dense LU solve
    EXPECT_LT((x - Eigen::MatrixX3d(dense.partialPivLu().solve(rhs))).norm(), 1e-12 * rhs.norm());
    EXPECT_LT((y - Eigen::MatrixX3d(dense.transpose().partialPivLu().solve(rhs))).norm(),
              1e-12 * rhs.norm());
  }
}

TEST(BandedSystemTest, ZeroPivotIsReported) {
  BandedSystem banded;
  banded.Reset(3, 1, 1);
  banded(0, 0) = 1.0;
  banded(1, 1) = 0.0;
  banded(2, 2) = 1.0;
  EXPECT_FALSE(banded.Factorize());
}

TEST(MincoTest, BandedMapMatchesDenseSolveForOneToEightPieces) {
  // GIVEN random boundary states, waypoints and durations for M = 1..8
  std::mt19937_64 rng(202);
  for (int m = 1; m <= 8; ++m) {
    const MincoInput in = RandomMincoInput(&rng, m);
    Minco minco;
    ASSERT_TRUE(minco.Reset(in.start, in.end, m));
    // WHEN mapped through the banded solve
    ASSERT_TRUE(minco.SetParameters(in.q, in.t));
    // THEN the coefficients are those of a dense solve of the same conditions
    const Eigen::MatrixX3d ref = DenseCoefficients(in);
    EXPECT_LT((minco.coeffs() - ref).norm(), 1e-9 * std::max(1.0, ref.norm())) << "M = " << m;
  }
}

TEST(MincoTest, ContinuousAtJointsAndMeetsBoundaryConditions) {
  // GIVEN random MINCO inputs
  std::mt19937_64 rng(303);
  constexpr double kTol = 1e-9;
  for (int trial = 0; trial < 20; ++trial) {
    const int m = 1 + trial % 7;
    const MincoInput in = RandomMincoInput(&rng, m);
    Minco minco;
    ASSERT_TRUE(minco.Reset(in.start, in.end, m));
    ASSERT_TRUE(minco.SetParameters(in.q, in.t));
    Trajectory traj;
    ASSERT_TRUE(minco.ToTrajectory(&traj));
    // THEN start and end states are met
    const TrajectoryState s = traj.Evaluate(0.0);
    const TrajectoryState e = traj.Evaluate(traj.Duration());
    EXPECT_LT((s.p - in.start.col(0)).norm(), kTol);
    EXPECT_LT((s.v - in.start.col(1)).norm(), kTol);
    EXPECT_LT((s.a - in.start.col(2)).norm(), kTol);
    EXPECT_LT((e.p - in.end.col(0)).norm(), kTol);
    EXPECT_LT((e.v - in.end.col(1)).norm(), kTol);
    EXPECT_LT((e.a - in.end.col(2)).norm(), kTol);
    // AND at every joint the pieces pass through the waypoint and agree up to snap
    for (int i = 0; i + 1 < m; ++i) {
      const Trajectory::Coeffs& left = traj.PieceCoeffs(i);
      const Trajectory::Coeffs& right = traj.PieceCoeffs(i + 1);
      const double t = traj.PieceDuration(i);
      EXPECT_LT((left * Basis(t, 0).transpose() - in.q.col(i)).norm(), kTol);
      for (int d = 0; d <= 4; ++d) {
        const Eigen::Vector3d l = left * Basis(t, d).transpose();
        const Eigen::Vector3d r = right * Basis(0.0, d).transpose();
        EXPECT_LT((l - r).norm(), kTol * std::max(1.0, l.norm())) << "joint " << i << " d " << d;
      }
    }
    // AND the energy agrees with the trajectory's own closed form
    EXPECT_NEAR(minco.Energy(), traj.JerkEnergy(), 1e-9 * std::max(1.0, traj.JerkEnergy()));
  }
}

TEST(MincoTest, RejectsBadInput) {
  Minco minco;
  const Eigen::Matrix3d zero = Eigen::Matrix3d::Zero();
  EXPECT_FALSE(minco.Reset(zero, zero, 0));
  Eigen::Matrix3d nan = zero;
  nan(1, 1) = std::nan("");
  EXPECT_FALSE(minco.Reset(nan, zero, 2));
  ASSERT_TRUE(minco.Reset(zero, zero, 2));
  const Eigen::Matrix3Xd q = Eigen::Matrix3Xd::Zero(3, 1);
  EXPECT_FALSE(minco.SetParameters(q, Eigen::Vector2d(1.0, -1.0)));
  EXPECT_FALSE(minco.SetParameters(q, Eigen::Vector2d(1.0, std::nan(""))));
  EXPECT_FALSE(minco.SetParameters(Eigen::Matrix3Xd::Zero(3, 2), Eigen::Vector2d(1.0, 1.0)));
  EXPECT_TRUE(minco.SetParameters(q, Eigen::Vector2d(1.0, 1.0)));
}

TEST(DurationMapTest, IsPositiveSmoothAndInvertible) {
  constexpr double kStep = 1e-6;
  for (double tau : {-5.0, -1.0, -0.3, -1e-9, 0.0, 1e-9, 0.4, 2.0, 6.0}) {
    const double t = TauToDuration(tau);
    EXPECT_GT(t, 0.0);
    EXPECT_NEAR(DurationToTau(t), tau, 1e-9);
    const double fd = (TauToDuration(tau + kStep) - TauToDuration(tau - kStep)) / (2 * kStep);
    EXPECT_NEAR(DurationGradient(tau), fd, 1e-6);
  }
}

// A box-like convex region of count random planes, each at least clearance_min_m from the
// segment start-goal (so the segment, and a straight-line trajectory, is inside).
std::vector<Halfspace> RandomCorridor(std::mt19937_64* rng, const Eigen::Vector3d& start,
                                      const Eigen::Vector3d& goal, int count,
                                      double clearance_min_m, double clearance_max_m) {
  std::uniform_real_distribution<double> clearance(clearance_min_m, clearance_max_m);
  std::vector<Halfspace> hs;
  for (int k = 0; k < count; ++k) {
    Halfspace h;
    h.normal = RandomUnit(rng);
    h.offset = std::max(h.normal.dot(start), h.normal.dot(goal)) + clearance(*rng);
    h.label = {FaceKind::kObstacle, k};
    hs.push_back(h);
  }
  return hs;
}

double RelativeError(const Eigen::VectorXd& analytic, const Eigen::VectorXd& numeric) {
  return (analytic - numeric).norm() / std::max(numeric.norm(), 1e-12);
}

TEST(TrajectoryCostTest, GradientMatchesCentralFiniteDifferences) {
  // GIVEN random problems whose initial guesses violate halfspaces, speed and acceleration
  std::mt19937_64 rng(404);
  std::uniform_real_distribution<double> dur(0.3, 1.0);
  TrajectoryOptimizerConfig config;
  config.rho = 5.0;
  config.weight_halfspace = 100.0;
  config.weight_speed = 10.0;
  config.weight_accel = 10.0;
  config.samples_per_piece = 8;
  constexpr double kStep = 1e-6;
  for (int trial = 0; trial < 12; ++trial) {
    const int m = 1 + trial % 6;
    TrajectoryRequest req;
    req.start_p = RandomVector(&rng, 1.0);
    req.start_v = RandomVector(&rng, 0.8);
    req.start_a = RandomVector(&rng, 1.0);
    req.goal_p = req.start_p + 3.0 * RandomUnit(&rng);
    req.halfspaces = RandomCorridor(&rng, req.start_p, req.goal_p, 10, -0.3, 0.3);
    TrajectoryCost cost;
    ASSERT_TRUE(cost.Setup(req, config, m));
    Eigen::Matrix3Xd q(3, m - 1);
    for (int i = 0; i < m - 1; ++i) {
      q.col(i) = req.start_p + (i + 1.0) / m * (req.goal_p - req.start_p) + RandomVector(&rng, 0.5);
    }
    Eigen::VectorXd t(m);
    for (int i = 0; i < m; ++i) t[i] = dur(rng);

    // WHEN the analytic gradient in (q, T) is compared with central differences
    double j0 = 0.0;
    Eigen::Matrix3Xd gq;
    Eigen::VectorXd gt;
    ASSERT_TRUE(cost.EvaluateQT(q, t, &j0, &gq, &gt));
    const double energy_and_time = cost.minco().Energy() + config.rho * t.sum();
    ASSERT_GT(j0 - energy_and_time, 1e-3 * j0) << "penalties should be active";
    Eigen::VectorXd analytic(4 * m - 3), numeric(4 * m - 3);
    for (int k = 0; k < 3 * (m - 1); ++k) {
      Eigen::Matrix3Xd qp = q, qm = q;
      qp.data()[k] += kStep;
      qm.data()[k] -= kStep;
      double jp = 0.0, jm = 0.0;
      ASSERT_TRUE(cost.EvaluateQT(qp, t, &jp, nullptr, nullptr));
      ASSERT_TRUE(cost.EvaluateQT(qm, t, &jm, nullptr, nullptr));
      analytic[k] = gq.data()[k];
      numeric[k] = (jp - jm) / (2 * kStep);
    }
    for (int i = 0; i < m; ++i) {
      Eigen::VectorXd tp = t, tm = t;
      tp[i] += kStep;
      tm[i] -= kStep;
      double jp = 0.0, jm = 0.0;
      ASSERT_TRUE(cost.EvaluateQT(q, tp, &jp, nullptr, nullptr));
      ASSERT_TRUE(cost.EvaluateQT(q, tm, &jm, nullptr, nullptr));
      analytic[3 * (m - 1) + i] = gt[i];
      numeric[3 * (m - 1) + i] = (jp - jm) / (2 * kStep);
    }
    // THEN they agree to a relative error below 1e-5, for waypoints and durations separately
    EXPECT_LT(RelativeError(analytic.head(3 * (m - 1)), numeric.head(3 * (m - 1))), 1e-5)
        << "trial " << trial;
    EXPECT_LT(RelativeError(analytic.tail(m), numeric.tail(m)), 1e-5) << "trial " << trial;

    // AND the same holds for the optimiser's variables x = [q, tau]
    std::vector<double> x(static_cast<std::size_t>(cost.num_variables()));
    cost.Pack(q, t, x.data());
    std::vector<double> grad(x.size());
    double jx = 0.0;
    ASSERT_TRUE(cost.Evaluate(x.data(), &jx, grad.data()));
    EXPECT_NEAR(jx, j0, 1e-9 * j0);
    Eigen::VectorXd gx = Eigen::Map<Eigen::VectorXd>(grad.data(), cost.num_variables());
    Eigen::VectorXd fx(cost.num_variables());
    for (int k = 0; k < cost.num_variables(); ++k) {
      std::vector<double> xp = x, xm = x;
      xp[static_cast<std::size_t>(k)] += kStep;
      xm[static_cast<std::size_t>(k)] -= kStep;
      double jp = 0.0, jm = 0.0;
      ASSERT_TRUE(cost.Evaluate(xp.data(), &jp, nullptr));
      ASSERT_TRUE(cost.Evaluate(xm.data(), &jm, nullptr));
      fx[k] = (jp - jm) / (2 * kStep);
    }
    EXPECT_LT(RelativeError(gx, fx), 1e-5) << "trial " << trial;
  }
}

TEST(TrajectoryCostTest, EvaluationAndTrajectoryUseDoNotAllocate) {
  // GIVEN a set-up cost with active halfspace penalties
  std::mt19937_64 rng(808);
  TrajectoryRequest req;
  req.goal_p = Eigen::Vector3d(4.0, 1.0, 0.5);
  req.halfspaces = RandomCorridor(&rng, req.start_p, req.goal_p, 12, -0.2, 0.2);
  TrajectoryCost cost;
  ASSERT_TRUE(cost.Setup(req, {}, 6));
  std::vector<double> x(static_cast<std::size_t>(cost.num_variables()), 0.1);
  std::vector<double> g(x.size());
  double j = 0.0;
  ASSERT_TRUE(cost.Evaluate(x.data(), &j, g.data()));
  Trajectory traj;
  ASSERT_TRUE(cost.minco().ToTrajectory(&traj));
  // WHEN evaluated again, and a trajectory is copied, evaluated and checked
  g_allocations = 0;
  g_count_allocations = true;
  bool ok = true;
  for (int r = 0; r < 10; ++r) ok = ok && cost.Evaluate(x.data(), &j, g.data());
  const Trajectory copy = traj;
  const TrajectoryState s = copy.Evaluate(0.5);
  const TrajectoryCheck check = CheckTrajectory(copy, req.halfspaces, 0.01);
  g_count_allocations = false;
  // THEN nothing was allocated
  EXPECT_TRUE(ok);
  EXPECT_EQ(g_allocations, 0);
  EXPECT_TRUE(s.p.allFinite() && std::isfinite(check.max_violation_m));
}

TEST(TrajectoryCostTest, SetupRejectsBadInput) {
  TrajectoryRequest req;
  req.goal_p = Eigen::Vector3d(1.0, 0.0, 0.0);
  TrajectoryCost cost;
  EXPECT_FALSE(cost.Setup(req, {}, 0));
  EXPECT_FALSE(cost.Setup(req, {}, Trajectory::kMaxPieces + 1));
  req.start_v.x() = std::nan("");
  EXPECT_FALSE(cost.Setup(req, {}, 3));
}

// CPU time of this thread: less disturbed than wall time on a shared machine.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST(TrajectoryOptimizerTest, StaysInRandomCorridorsWithinLimits) {
  // GIVEN 100 random corridors of 5-20 planes 0.3-1 m from 3-5 m segments, and a start state that
  // may be moving (|v| <= 0.8 v_max, |a| <= 0.5 a_max)
  std::mt19937_64 rng(505);
  std::uniform_int_distribution<int> planes(5, 20);
  std::uniform_real_distribution<double> length(3.0, 5.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  TrajectoryOptimizerConfig config;
  config.num_pieces = 6;
  constexpr double kVMax = 1.0;
  constexpr double kAMax = 2.0;
  config.v_max_mps = kVMax;
  config.a_max_mps2 = kAMax;
  TrajectoryOptimizer optimizer(config);
  std::vector<double> times_ms, cpu_ms, iterations, evaluations, eval_share;
  int converged = 0, iteration_limit = 0, failed = 0;
  double worst_violation_m = 0.0;
  for (int trial = 0; trial < 100; ++trial) {
    TrajectoryRequest req;
    req.start_p = Eigen::Vector3d(10.0, 10.0, 2.5) + RandomVector(&rng, 2.0);
    req.start_v = 0.8 * kVMax * unit(rng) * RandomUnit(&rng);
    req.start_a = 0.5 * kAMax * unit(rng) * RandomUnit(&rng);
    req.goal_p = req.start_p + length(rng) * RandomUnit(&rng);
    req.halfspaces = RandomCorridor(&rng, req.start_p, req.goal_p, planes(rng), 0.3, 1.0);

    // WHEN optimised
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0_ms = ThreadCpuMs();
    const OptimizerResult res = optimizer.Solve(req);
    cpu_ms.push_back(ThreadCpuMs() - cpu0_ms);
    const auto t1 = std::chrono::steady_clock::now();
    times_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    iterations.push_back(res.iterations);
    evaluations.push_back(res.num_evaluations);
    eval_share.push_back(res.evaluation_time_s / std::max(res.solve_time_s, 1e-12));
    converged += res.status == OptimizerStatus::kConverged;
    iteration_limit += res.status == OptimizerStatus::kIterationLimit;
    failed += res.status == OptimizerStatus::kFailed;

    // THEN, sampled every 1 ms, it stays inside within 1 cm and within the limits
    ASSERT_NE(res.status, OptimizerStatus::kBadInput);
    EXPECT_NE(res.status, OptimizerStatus::kInfeasible) << "trial " << trial;
    ASSERT_FALSE(res.trajectory.empty()) << "trial " << trial;
    const TrajectoryCheck check = CheckTrajectory(res.trajectory, req.halfspaces, 1e-3);
    EXPECT_LE(check.max_violation_m, 0.01) << "trial " << trial << " " << ToString(res.status);
    EXPECT_LE(check.max_speed_mps, 1.02 * kVMax)
        << "trial " << trial << " " << ToString(res.status);
    EXPECT_LE(check.max_accel_mps2, 1.05 * kAMax)
        << "trial " << trial << " " << ToString(res.status);
    // AND it starts in the given state and ends at rest at the goal
    const TrajectoryState s = res.trajectory.Evaluate(0.0);
    const TrajectoryState e = res.trajectory.Evaluate(res.trajectory.Duration());
    EXPECT_LT((s.p - req.start_p).norm() + (s.v - req.start_v).norm() + (s.a - req.start_a).norm(),
              1e-9);
    EXPECT_LT((e.p - req.goal_p).norm(), 1e-9);
    EXPECT_LT(e.v.norm() + e.a.norm(), 1e-9);
    EXPECT_FALSE(res.goal_clamped);
    EXPECT_LE(res.check.max_violation_m, 0.01);
    worst_violation_m = std::max(worst_violation_m, check.max_violation_m);
  }
  std::printf(
      "[minco] 100 corridors, M = 6, kappa = %d: solve wall p50 %.2f ms p99 %.2f ms max %.2f ms, "
      "thread cpu p50 %.2f ms p99 %.2f ms; "
      "iterations p50 %.0f p99 %.0f; evaluations p50 %.0f; share of time in cost evaluation "
      "p50 %.0f %%; worst max_violation_m %.4f; converged %d, iteration limit %d, failed %d\n",
      config.samples_per_piece, Percentile(times_ms, 0.5), Percentile(times_ms, 0.99),
      Percentile(times_ms, 1.0), Percentile(cpu_ms, 0.5), Percentile(cpu_ms, 0.99),
      Percentile(iterations, 0.5), Percentile(iterations, 0.99), Percentile(evaluations, 0.5),
      100.0 * Percentile(eval_share, 0.5), worst_violation_m, converged, iteration_limit, failed);
}

// A slab |y| <= 0.15 m along x, and a start moving sideways at 0.3 m/s toward its face: with
// enough pieces MINCO brakes within the slab, one quintic piece cannot.
TrajectoryRequest SidewaysIntoASlab() {
  Box slab{Eigen::Vector3d(-1.0, -0.15, -1.0), Eigen::Vector3d(5.0, 0.15, 1.0)};
  TrajectoryRequest req;
  req.start_v = Eigen::Vector3d(0.0, 0.3, 0.0);
  req.goal_p = Eigen::Vector3d(4.0, 0.0, 0.0);
  for (const Halfspace& h : slab.Halfspaces(FaceKind::kWall)) req.halfspaces.push_back(h);
  return req;
}

TEST(TrajectoryOptimizerTest, OnePieceThatLeavesTheRegionIsInfeasibleNotConverged) {
  // GIVEN a start that one piece cannot keep inside the slab
  const TrajectoryRequest req = SidewaysIntoASlab();
  TrajectoryOptimizerConfig one;
  one.num_pieces = 1;
  TrajectoryOptimizer optimizer(one);
  // WHEN solved with one piece
  const OptimizerResult res = optimizer.Solve(req);
  // THEN the trajectory is returned but reported infeasible, with the violation in its check
  ASSERT_FALSE(res.trajectory.empty());
  EXPECT_EQ(res.status, OptimizerStatus::kInfeasible) << ToString(res.status);
  EXPECT_GT(CheckTrajectory(res.trajectory, req.halfspaces, 1e-3).max_violation_m,
            one.feasible_violation_m);
  EXPECT_GT(res.check.max_violation_m, one.feasible_violation_m);
  EXPECT_STREQ(ToString(res.status), "infeasible");
}

TEST(TrajectoryOptimizerTest, SixPiecesBrakeInsideTheSlabAndConverge) {
  // GIVEN the same start, WHEN solved with six pieces
  const TrajectoryRequest req = SidewaysIntoASlab();
  TrajectoryOptimizerConfig six;
  six.num_pieces = 6;
  TrajectoryOptimizer optimizer(six);
  const OptimizerResult res = optimizer.Solve(req);
  // THEN it converges to a trajectory that stays in the slab
  EXPECT_EQ(res.status, OptimizerStatus::kConverged) << ToString(res.status);
  EXPECT_LE(CheckTrajectory(res.trajectory, req.halfspaces, 1e-3).max_violation_m, 0.01);
}

TEST(TrajectoryOptimizerTest, ConvergedMeansWithinTheRegionAndLimits) {
  // GIVEN random corridors 0.05-0.3 m from their segment and starts moving fast toward any
  // side, solved with 1-3 pieces, so that some results cannot stay inside
  std::mt19937_64 rng(909);
  std::uniform_real_distribution<double> length(2.0, 5.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr double kSamplingSlackM = 1e-3;  // the check samples every 10 ms, this one 1 ms
  int infeasible = 0, usable = 0;
  for (int m = 1; m <= 3; ++m) {
    TrajectoryOptimizerConfig config;
    config.num_pieces = m;
    TrajectoryOptimizer optimizer(config);
    for (int trial = 0; trial < 40; ++trial) {
      TrajectoryRequest req;
      req.start_p = RandomVector(&rng, 2.0);
      req.start_v = 0.9 * config.v_max_mps * unit(rng) * RandomUnit(&rng);
      req.start_a = 0.9 * config.a_max_mps2 * unit(rng) * RandomUnit(&rng);
      req.goal_p = req.start_p + length(rng) * RandomUnit(&rng);
      req.halfspaces = RandomCorridor(&rng, req.start_p, req.goal_p, 12, 0.05, 0.3);
      // WHEN solved
      const OptimizerResult res = optimizer.Solve(req);
      ASSERT_NE(res.status, OptimizerStatus::kBadInput);
      if (res.status == OptimizerStatus::kInfeasible) {
        ++infeasible;
        continue;
      }
      // THEN every result not reported infeasible is inside and within the limits
      ++usable;
      const TrajectoryCheck check = CheckTrajectory(res.trajectory, req.halfspaces, 1e-3);
      EXPECT_LE(check.max_violation_m, config.feasible_violation_m + kSamplingSlackM)
          << "M " << m << " trial " << trial << " " << ToString(res.status);
      EXPECT_LE(check.max_speed_mps, (1.0 + config.feasible_speed_fraction) * config.v_max_mps)
          << "M " << m << " trial " << trial << " " << ToString(res.status);
      EXPECT_LE(check.max_accel_mps2, (1.0 + config.feasible_accel_fraction) * config.a_max_mps2)
          << "M " << m << " trial " << trial << " " << ToString(res.status);
    }
  }
  // AND the problems did exercise both outcomes
  EXPECT_GT(infeasible, 0);
  EXPECT_GT(usable, 0);
}

TEST(TrajectoryOptimizerTest, ConvergedIsWithinOnePercentOfATightReSolve) {
  // GIVEN random corridors 0.3-1 m from their segment and moving starts, with 3 and 6 pieces
  std::mt19937_64 rng(1010);
  constexpr int kTrials = 40;
  std::uniform_real_distribution<double> length(3.0, 5.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const int m : {3, 6}) {
    TrajectoryOptimizerConfig config;
    config.num_pieces = m;
    TrajectoryOptimizerConfig tight = config;
    tight.function_tolerance = 0.0;
    tight.gradient_tolerance = 1e-12;
    tight.parameter_tolerance = 1e-15;
    tight.max_iterations = 500;
    TrajectoryOptimizer optimizer(config);
    TrajectoryOptimizer reference(tight);
    int beyond_1pct = 0;
    for (int trial = 0; trial < kTrials; ++trial) {
      TrajectoryRequest req;
      req.start_v = 0.8 * config.v_max_mps * unit(rng) * RandomUnit(&rng);
      req.start_a = 0.5 * config.a_max_mps2 * unit(rng) * RandomUnit(&rng);
      req.goal_p = length(rng) * RandomUnit(&rng);
      req.halfspaces = RandomCorridor(&rng, req.start_p, req.goal_p, 12, 0.3, 1.0);
      // WHEN solved with the default stopping rule, then re-solved tightly from its result
      const OptimizerResult res = optimizer.Solve(req);
      ASSERT_EQ(res.status, OptimizerStatus::kConverged) << "M " << m << " trial " << trial;
      TrajectoryWarmStart warm;
      warm.waypoints.resize(3, m - 1);
      warm.durations.resize(m);
      double t_s = 0.0;
      for (int i = 0; i < m; ++i) {
        warm.durations[i] = res.trajectory.PieceDuration(i);
        t_s += warm.durations[i];
        if (i + 1 < m) warm.waypoints.col(i) = res.trajectory.Position(t_s);
      }
      const OptimizerResult best = reference.Solve(req, &warm);
      ASSERT_FALSE(best.trajectory.empty());
      // THEN no result is 3 % above the tight optimum and at most one in 20 is 1 % above (the
      // bench's minco_pieces stage measures the fraction on more problems)
      EXPECT_LE(res.cost, 1.03 * best.cost) << "M " << m << " trial " << trial;
      beyond_1pct += res.cost > 1.01 * best.cost;
    }
    EXPECT_LE(beyond_1pct, kTrials / 20) << "M " << m;
  }
}

TEST(TrajectoryOptimizerTest, BadInputIsAStatusNotAnException) {
  TrajectoryOptimizer optimizer;
  TrajectoryRequest good;
  good.goal_p = Eigen::Vector3d(2.0, 0.0, 0.0);
  // GIVEN a NaN start, a NaN goal, a degenerate halfspace, and inconsistent warm starts
  TrajectoryRequest nan_start = good;
  nan_start.start_p.y() = std::nan("");
  TrajectoryRequest nan_goal = good;
  nan_goal.goal_p.z() = std::numeric_limits<double>::infinity();
  TrajectoryRequest bad_plane = good;
  bad_plane.halfspaces.push_back(Halfspace{Eigen::Vector3d::Zero(), 1.0, {}});
  TrajectoryWarmStart wrong_size;
  wrong_size.waypoints = Eigen::Matrix3Xd::Zero(3, 4);
  wrong_size.durations = Eigen::VectorXd::Ones(3);
  TrajectoryWarmStart negative;
  negative.waypoints = Eigen::Matrix3Xd::Zero(3, 1);
  negative.durations = Eigen::Vector2d(1.0, -1.0);
  // THEN each returns kBadInput with no trajectory
  for (const OptimizerResult& r :
       {optimizer.Solve(nan_start), optimizer.Solve(nan_goal), optimizer.Solve(bad_plane),
        optimizer.Solve(good, &wrong_size), optimizer.Solve(good, &negative)}) {
    EXPECT_EQ(r.status, OptimizerStatus::kBadInput);
    EXPECT_TRUE(r.trajectory.empty());
  }
  // AND an invalid configuration throws at construction
  TrajectoryOptimizerConfig zero_pieces;
  zero_pieces.num_pieces = 0;
  EXPECT_THROW(TrajectoryOptimizer{zero_pieces}, std::invalid_argument);
  TrajectoryOptimizerConfig zero_speed;
  zero_speed.v_max_mps = 0.0;
  EXPECT_THROW(TrajectoryOptimizer{zero_speed}, std::invalid_argument);
  TrajectoryOptimizerConfig no_window;
  no_window.function_tolerance_window = 0;
  EXPECT_THROW(TrajectoryOptimizer{no_window}, std::invalid_argument);
  TrajectoryOptimizerConfig negative_tolerance;
  negative_tolerance.feasible_violation_m = -0.01;
  EXPECT_THROW(TrajectoryOptimizer{negative_tolerance}, std::invalid_argument);
}

TEST(TrajectoryOptimizerTest, NoHalfspacesReachesTheGoalWithinLimits) {
  // GIVEN no halfspaces and a goal 4 m away
  TrajectoryOptimizer optimizer;
  TrajectoryRequest req;
  req.goal_p = Eigen::Vector3d(4.0, 0.0, 0.0);
  // WHEN solved
  const OptimizerResult res = optimizer.Solve(req);
  // THEN it converges to a rest-to-rest trajectory within the limits
  ASSERT_NE(res.status, OptimizerStatus::kBadInput);
  EXPECT_LT((res.trajectory.Position(res.trajectory.Duration()) - req.goal_p).norm(), 1e-9);
  const TrajectoryCheck check = CheckTrajectory(res.trajectory, {}, 1e-3);
  EXPECT_LE(check.max_speed_mps, 1.02);
  EXPECT_LE(check.max_accel_mps2, 2.1);
  EXPECT_GT(res.trajectory.Duration(), 4.0);
}

TEST(TrajectoryOptimizerTest, GoalOutsideTheHalfspacesIsClampedIn) {
  // GIVEN a box corridor and a goal 0.5 m outside it
  Box box{Eigen::Vector3d::Zero(), Eigen::Vector3d(3.0, 1.0, 1.0)};
  TrajectoryRequest req;
  req.start_p = Eigen::Vector3d(0.5, 0.5, 0.5);
  req.goal_p = Eigen::Vector3d(3.5, 0.5, 0.5);
  for (const Halfspace& h : box.Halfspaces(FaceKind::kWall)) req.halfspaces.push_back(h);
  TrajectoryOptimizer optimizer;
  // WHEN solved
  const OptimizerResult res = optimizer.Solve(req);
  // THEN the goal was projected inside and the trajectory stays in the box
  ASSERT_FALSE(res.trajectory.empty());
  EXPECT_TRUE(res.goal_clamped);
  const Eigen::Vector3d end = res.trajectory.Position(res.trajectory.Duration());
  EXPECT_TRUE(box.Contains(end));
  EXPECT_GT(end.x(), 2.9);
  EXPECT_LE(CheckTrajectory(res.trajectory, req.halfspaces, 1e-3).max_violation_m, 0.01);
}

TEST(TrajectoryOptimizerTest, WarmStartFromPreviousTrajectoryReplansContinuously) {
  // GIVEN a trajectory in a corridor and a replan from its state 0.5 s in
  std::mt19937_64 rng(707);
  TrajectoryRequest req;
  req.start_p = Eigen::Vector3d(5.0, 5.0, 2.0);
  req.goal_p = req.start_p + 4.0 * RandomUnit(&rng);
  req.halfspaces = RandomCorridor(&rng, req.start_p, req.goal_p, 10, 0.5, 1.0);
  TrajectoryOptimizer optimizer;
  const OptimizerResult first = optimizer.Solve(req);
  ASSERT_FALSE(first.trajectory.empty());
  constexpr double kReplan_s = 0.5;
  const TrajectoryState x = first.trajectory.Evaluate(kReplan_s);
  TrajectoryRequest next = req;
  next.start_p = x.p;
  next.start_v = x.v;
  next.start_a = x.a;
  const TrajectoryWarmStart warm =
      TrajectoryWarmStart::FromTrajectory(first.trajectory, kReplan_s, 5, 0.1);
  // WHEN replanned with the warm start
  const OptimizerResult second = optimizer.Solve(next, &warm);
  // THEN the new trajectory continues the old one in p, v, a and stays inside
  ASSERT_FALSE(second.trajectory.empty());
  const TrajectoryState y = second.trajectory.Evaluate(0.0);
  EXPECT_LT((y.p - x.p).norm() + (y.v - x.v).norm() + (y.a - x.a).norm(), 1e-9);
  EXPECT_LE(second.check.max_violation_m, 0.01);
  EXPECT_NEAR(second.trajectory.Duration(), first.trajectory.Duration() - kReplan_s, 0.3);
}

TEST(TrajectoryWarmStartTest, FromPathResamplesByArcLength) {
  // GIVEN an L-shaped path of length 4 m
  const std::vector<Eigen::Vector3d> path = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 0, 0),
                                             Eigen::Vector3d(2, 2, 0)};
  // WHEN cut into 4 pieces at 1 m/s
  const TrajectoryWarmStart w = TrajectoryWarmStart::FromPath(path, 4, 1.0, 0.1);
  // THEN the inner waypoints are 1, 2, 3 m along it and each piece lasts 1 s
  ASSERT_EQ(w.waypoints.cols(), 3);
  EXPECT_TRUE(w.waypoints.col(0).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(w.waypoints.col(1).isApprox(Eigen::Vector3d(2, 0, 0)));
  EXPECT_TRUE(w.waypoints.col(2).isApprox(Eigen::Vector3d(2, 1, 0)));
  EXPECT_TRUE(w.durations.isApprox(Eigen::Vector4d::Ones()));
  EXPECT_TRUE(TrajectoryWarmStart::FromPath({Eigen::Vector3d::Zero()}, 4, 1.0, 0.1).empty());
}

}  // namespace
}  // namespace sprr::planner
