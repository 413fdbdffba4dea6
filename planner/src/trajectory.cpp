#include "sprr/planner/trajectory.h"

#include <algorithm>
#include <cmath>

namespace sprr::planner {
namespace {

constexpr double kDefaultCheckDt_s = 1e-3;

// Derivative d (0..3) of the quintic with coefficient columns c at local time s, by Horner's
// rule on the differentiated coefficients.
Eigen::Vector3d Derivative(const Trajectory::Coeffs& c, double s, int d) {
  // factor[d][k] = k! / (k - d)!, the multiplier of c_k in the d-th derivative.
  static constexpr double kFactor[4][Trajectory::kNumCoeffs] = {
      {1, 1, 1, 1, 1, 1}, {0, 1, 2, 3, 4, 5}, {0, 0, 2, 6, 12, 20}, {0, 0, 0, 6, 24, 60}};
  Eigen::Vector3d r = kFactor[d][Trajectory::kNumCoeffs - 1] * c.col(Trajectory::kNumCoeffs - 1);
  for (int k = Trajectory::kNumCoeffs - 2; k >= d; --k) r = r * s + kFactor[d][k] * c.col(k);
  return r;
}

}  // namespace

bool Trajectory::AddPiece(double duration_s, const Coeffs& coeffs) {
  if (num_pieces_ >= kMaxPieces || !std::isfinite(duration_s) || !(duration_s > 0.0) ||
      !coeffs.allFinite()) {
    return false;
  }
  duration_s_[num_pieces_] = duration_s;
  end_time_s_[num_pieces_] = Duration() + duration_s;
  coeffs_[num_pieces_] = coeffs;
  ++num_pieces_;
  return true;
}

int Trajectory::Locate(double t_s, double* local_s) const {
  // NaN compares false everywhere and so lands at the start.
  if (!(t_s > 0.0)) {
    *local_s = 0.0;
    return 0;
  }
  for (int i = 0; i < num_pieces_; ++i) {
    if (t_s <= end_time_s_[i] || i == num_pieces_ - 1) {
      const double start_s = end_time_s_[i] - duration_s_[i];
      *local_s = std::clamp(t_s - start_s, 0.0, duration_s_[i]);
      return i;
    }
  }
  *local_s = 0.0;
  return 0;
}

TrajectoryState Trajectory::Evaluate(double t_s) const {
  TrajectoryState x;
  if (num_pieces_ == 0) return x;
  double s = 0.0;
  const Coeffs& c = coeffs_[Locate(t_s, &s)];
  x.p = Derivative(c, s, 0);
  x.v = Derivative(c, s, 1);
  x.a = Derivative(c, s, 2);
  x.j = Derivative(c, s, 3);
  return x;
}

Eigen::Vector3d Trajectory::Position(double t_s) const {
  if (num_pieces_ == 0) return Eigen::Vector3d::Zero();
  double s = 0.0;
  const int i = Locate(t_s, &s);
  return Derivative(coeffs_[i], s, 0);
}

Eigen::Vector3d Trajectory::Velocity(double t_s) const {
  if (num_pieces_ == 0) return Eigen::Vector3d::Zero();
  double s = 0.0;
  const int i = Locate(t_s, &s);
  return Derivative(coeffs_[i], s, 1);
}

Eigen::Vector3d Trajectory::Acceleration(double t_s) const {
  if (num_pieces_ == 0) return Eigen::Vector3d::Zero();
  double s = 0.0;
  const int i = Locate(t_s, &s);
  return Derivative(coeffs_[i], s, 2);
}

Eigen::Vector3d Trajectory::Jerk(double t_s) const {
  if (num_pieces_ == 0) return Eigen::Vector3d::Zero();
  double s = 0.0;
  const int i = Locate(t_s, &s);
  return Derivative(coeffs_[i], s, 3);
}

double Trajectory::JerkEnergy() const {
  double energy = 0.0;
  for (int i = 0; i < num_pieces_; ++i) {
    const double t1 = duration_s_[i];
    const double t2 = t1 * t1;
    const double t3 = t2 * t1;
    const double t4 = t3 * t1;
    const double t5 = t4 * t1;
    const auto c3 = coeffs_[i].col(3);
    const auto c4 = coeffs_[i].col(4);
    const auto c5 = coeffs_[i].col(5);
    energy += 36.0 * t1 * c3.squaredNorm() + 144.0 * t2 * c3.dot(c4) +
              192.0 * t3 * c4.squaredNorm() + 240.0 * t3 * c3.dot(c5) + 720.0 * t4 * c4.dot(c5) +
              720.0 * t5 * c5.squaredNorm();
  }
  return energy;
}

TrajectoryCheck CheckTrajectory(const Trajectory& traj, const std::vector<Halfspace>& halfspaces,
                                double dt_s) {
  TrajectoryCheck check;
  if (traj.empty()) return check;
  const double step_s = (std::isfinite(dt_s) && dt_s > 0.0) ? dt_s : kDefaultCheckDt_s;
  const double duration_s = traj.Duration();
  const long num_steps = static_cast<long>(std::ceil(duration_s / step_s));
  for (long k = 0; k <= num_steps; ++k) {
    const double t_s = std::min(static_cast<double>(k) * step_s, duration_s);
    const TrajectoryState x = traj.Evaluate(t_s);
    for (const Halfspace& h : halfspaces) {
      check.max_violation_m = std::max(check.max_violation_m, h.SignedDistance(x.p));
    }
    check.max_speed_mps = std::max(check.max_speed_mps, x.v.norm());
    check.max_accel_mps2 = std::max(check.max_accel_mps2, x.a.norm());
  }
  return check;
}

}  // namespace sprr::planner
