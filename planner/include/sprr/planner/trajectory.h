#pragma once
// A piecewise-quintic 3-D trajectory: the output of the MINCO back end (paper eq. 16,
// DESIGN.md section 6) and what a drone follows. Piece i is p_i(s) = C_i beta(s) for the local
// time s in [0, T_i], with beta(s) = (1, s, ..., s^5)^T and C_i a 3 x 6 coefficient matrix.
// Storage is fixed-capacity, so copying a Trajectory and evaluating it never allocate.

#include <Eigen/Core>
#include <array>
#include <vector>

#include "sprr/perception/geometry.h"

namespace sprr::planner {

/// Position, velocity, acceleration and jerk at one instant (world frame, SI units).
struct TrajectoryState {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d j = Eigen::Vector3d::Zero();
};

class Trajectory {
 public:
  /// Most pieces a trajectory holds; the back end uses M <= 6.
  static constexpr int kMaxPieces = 16;
  /// Coefficients per axis and piece (degree 5, N = 2s - 1 with s = 3).
  static constexpr int kNumCoeffs = 6;
  using Coeffs = Eigen::Matrix<double, 3, kNumCoeffs>;  ///< column k multiplies s^k

  /// An empty trajectory: zero pieces, zero duration, evaluates to the zero state.
  Trajectory() = default;

  /// Removes every piece.
  void Clear() { num_pieces_ = 0; }
  /// Appends a piece of duration_s > 0 (finite) with local-time coefficients. Returns false,
  /// changing nothing, when full or when the duration or coefficients are not finite.
  bool AddPiece(double duration_s, const Coeffs& coeffs);

  int num_pieces() const { return num_pieces_; }
  bool empty() const { return num_pieces_ == 0; }
  /// Total duration T = sum_i T_i (s).
  double Duration() const { return num_pieces_ == 0 ? 0.0 : end_time_s_[num_pieces_ - 1]; }
  double PieceDuration(int i) const { return duration_s_[i]; }
  const Coeffs& PieceCoeffs(int i) const { return coeffs_[i]; }

  /// State at time t_s since the start; t_s is clamped into [0, Duration()], so before the
  /// start it is the start state and after the end the end state (with its v, a, j).
  TrajectoryState Evaluate(double t_s) const;
  Eigen::Vector3d Position(double t_s) const;
  Eigen::Vector3d Velocity(double t_s) const;
  Eigen::Vector3d Acceleration(double t_s) const;
  Eigen::Vector3d Jerk(double t_s) const;

  /// Jerk energy integral_0^T ||p'''(t)||^2 dt (paper eq. 15a without the time term).
  double JerkEnergy() const;

 private:
  // Index of the piece containing t_s (already clamped) and the local time in it.
  int Locate(double t_s, double* local_s) const;

  int num_pieces_ = 0;
  std::array<double, kMaxPieces> duration_s_{};
  std::array<double, kMaxPieces> end_time_s_{};
  std::array<Coeffs, kMaxPieces> coeffs_{};
};

/// Dense check of a trajectory against limits, for a caller to decide before flying it.
struct TrajectoryCheck {
  double max_violation_m = 0.0;  ///< max over samples and halfspaces of n^T p - offset, >= 0
  double max_speed_mps = 0.0;
  double max_accel_mps2 = 0.0;
};

/// Samples traj every dt_s (and at its end) and reports the worst halfspace violation
/// max(n^T p(t) - offset, 0), the largest speed and the largest acceleration norm. A
/// non-positive dt_s is replaced by 1 ms. Does not allocate.
TrajectoryCheck CheckTrajectory(const Trajectory& traj, const std::vector<Halfspace>& halfspaces,
                                double dt_s);

}  // namespace sprr::planner
