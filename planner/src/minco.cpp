#include "sprr/planner/minco.h"

#include <ceres/first_order_function.h>
#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>
#include <ceres/iteration_callback.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace sprr::planner {
namespace {

constexpr int kBandwidth = 6;      // lower and upper bandwidth of the s = 3 MINCO matrix
constexpr int kRowsPerJoint = 6;   // rows of A per inner joint (and columns per piece)
constexpr int kBoundaryRows = 3;   // p, v, a at each end
constexpr int kWaypointRow = 5;    // offset of the waypoint row inside a joint's 6 rows
constexpr int kMaxDerivative = 5;  // highest nonzero derivative of a quintic

// kFactor[d][k] = k! / (k - d)!: the multiplier of c_k s^(k-d) in the d-th derivative.
constexpr double kFactor[kMaxDerivative + 1][Minco::kNumCoeffs] = {
    {1, 1, 1, 1, 1, 1},   {0, 1, 2, 3, 4, 5},    {0, 0, 2, 6, 12, 20},
    {0, 0, 0, 6, 24, 60}, {0, 0, 0, 0, 24, 120}, {0, 0, 0, 0, 0, 120}};

// Derivative d of piece `piece` of c (rows 6 piece .. 6 piece + 5) at local time s.
Eigen::Vector3d PieceDerivative(const Eigen::MatrixX3d& c, int piece, double s, int d) {
  const int base = Minco::kNumCoeffs * piece;
  Eigen::Vector3d r = kFactor[d][Minco::kNumCoeffs - 1] * c.row(base + Minco::kNumCoeffs - 1);
  for (int k = Minco::kNumCoeffs - 2; k >= d; --k) {
    r = r * s + kFactor[d][k] * c.row(base + k).transpose();
  }
  return r;
}

// Fills row `row` of A with the d-th derivative of the natural basis at s on piece `piece`:
// A(row, 6 piece + k) = kFactor[d][k] s^(k - d).
void FillBasisRow(BandedSystem* a, int row, int piece, double s, int d) {
  double power = 1.0;
  for (int k = d; k < Minco::kNumCoeffs; ++k) {
    (*a)(row, Minco::kNumCoeffs * piece + k) = kFactor[d][k] * power;
    power *= s;
  }
}

bool AllFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

void BandedSystem::Reset(int n, int lower, int upper) {
  n_ = n;
  lower_ = lower;
  upper_ = upper;
  data_.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(lower + upper + 1), 0.0);
}

void BandedSystem::SetZero() { std::fill(data_.begin(), data_.end(), 0.0); }

bool BandedSystem::Factorize() {
  for (int k = 0; k < n_; ++k) {
    const double pivot = (*this)(k, k);
    if (!std::isfinite(pivot) || pivot == 0.0) return false;
    const int i_max = std::min(k + lower_, n_ - 1);
    for (int i = k + 1; i <= i_max; ++i) (*this)(i, k) /= pivot;
    const int j_max = std::min(k + upper_, n_ - 1);
    for (int j = k + 1; j <= j_max; ++j) {
      const double u = (*this)(k, j);
      if (u == 0.0) continue;
      for (int i = k + 1; i <= i_max; ++i) (*this)(i, j) -= (*this)(i, k) * u;
    }
  }
  return true;
}

void BandedSystem::Solve(Eigen::Ref<Eigen::MatrixX3d> b) const {
  for (int j = 0; j < n_; ++j) {
    const int i_max = std::min(j + lower_, n_ - 1);
    for (int i = j + 1; i <= i_max; ++i) {
      const double l = (*this)(i, j);
      if (l != 0.0) b.row(i) -= l * b.row(j);
    }
  }
  for (int j = n_ - 1; j >= 0; --j) {
    b.row(j) /= (*this)(j, j);
    const int i_min = std::max(0, j - upper_);
    for (int i = i_min; i < j; ++i) {
      const double u = (*this)(i, j);
      if (u != 0.0) b.row(i) -= u * b.row(j);
    }
  }
}

void BandedSystem::SolveAdjoint(Eigen::Ref<Eigen::MatrixX3d> b) const {
  // A^T = U^T L^T: first U^T y = b (lower triangular), then L^T x = y (unit upper).
  for (int j = 0; j < n_; ++j) {
    b.row(j) /= (*this)(j, j);
    const int i_max = std::min(j + upper_, n_ - 1);
    for (int i = j + 1; i <= i_max; ++i) {
      const double u = (*this)(j, i);
      if (u != 0.0) b.row(i) -= u * b.row(j);
    }
  }
  for (int j = n_ - 1; j >= 0; --j) {
    const int i_min = std::max(0, j - lower_);
    for (int i = i_min; i < j; ++i) {
      const double l = (*this)(j, i);
      if (l != 0.0) b.row(i) -= l * b.row(j);
    }
  }
}

bool Minco::Reset(const Eigen::Matrix3d& start_pva, const Eigen::Matrix3d& end_pva,
                  int num_pieces) {
  valid_ = false;
  if (num_pieces < 1 || !start_pva.allFinite() || !end_pva.allFinite()) {
    num_pieces_ = 0;
    return false;
  }
  const int n = kNumCoeffs * num_pieces;
  if (num_pieces != num_pieces_ || system_.size() != n) {
    durations_.resize(num_pieces);
    coeffs_.resize(n, 3);
    rhs_.resize(n, 3);
    adjoint_.resize(n, 3);
    system_.Reset(n, kBandwidth, kBandwidth);
  }
  num_pieces_ = num_pieces;
  start_pva_ = start_pva;
  end_pva_ = end_pva;
  return true;
}

bool Minco::SetParameters(const Eigen::Ref<const Eigen::Matrix3Xd>& waypoints,
                          const Eigen::Ref<const Eigen::VectorXd>& durations) {
  valid_ = false;
  const int m = num_pieces_;
  if (m < 1 || waypoints.cols() != m - 1 || durations.size() != m || !waypoints.allFinite()) {
    return false;
  }
  for (int i = 0; i < m; ++i) {
    if (!std::isfinite(durations[i]) || !(durations[i] > 0.0)) return false;
  }
  durations_ = durations;
  system_.SetZero();
  rhs_.setZero();

  for (int d = 0; d < kBoundaryRows; ++d) {
    FillBasisRow(&system_, d, 0, 0.0, d);
    rhs_.row(d) = start_pva_.col(d).transpose();
  }
  for (int i = 0; i + 1 < m; ++i) {
    const double t = durations_[i];
    const int base = kRowsPerJoint * i;
    const int next = kNumCoeffs * (i + 1);
    // Jerk and snap continuity: p_i^(3,4)(T_i) - p_{i+1}^(3,4)(0) = 0.
    FillBasisRow(&system_, base + 3, i, t, 3);
    system_(base + 3, next + 3) = -kFactor[3][3];
    FillBasisRow(&system_, base + 4, i, t, 4);
    system_(base + 4, next + 4) = -kFactor[4][4];
    // Waypoint: p_i(T_i) = q_i.
    FillBasisRow(&system_, base + kWaypointRow, i, t, 0);
    rhs_.row(base + kWaypointRow) = waypoints.col(i).transpose();
    // Continuity of p, v, a: p_i^(d)(T_i) - p_{i+1}^(d)(0) = 0.
    for (int d = 0; d < kBoundaryRows; ++d) {
      FillBasisRow(&system_, base + 6 + d, i, t, d);
      system_(base + 6 + d, next + d) = -kFactor[d][d];
    }
  }
  const int last = m - 1;
  for (int d = 0; d < kBoundaryRows; ++d) {
    const int row = kRowsPerJoint * last + kBoundaryRows + d;
    FillBasisRow(&system_, row, last, durations_[last], d);
    rhs_.row(row) = end_pva_.col(d).transpose();
  }

  if (!system_.Factorize()) return false;
  system_.Solve(rhs_);
  coeffs_ = rhs_;
  valid_ = coeffs_.allFinite();
  return valid_;
}

double Minco::Energy() const {
  double energy = 0.0;
  for (int i = 0; i < num_pieces_; ++i) {
    const double t1 = durations_[i];
    const double t2 = t1 * t1;
    const double t3 = t2 * t1;
    const double t4 = t3 * t1;
    const double t5 = t4 * t1;
    const auto c3 = coeffs_.row(kNumCoeffs * i + 3);
    const auto c4 = coeffs_.row(kNumCoeffs * i + 4);
    const auto c5 = coeffs_.row(kNumCoeffs * i + 5);
    energy += 36.0 * t1 * c3.squaredNorm() + 144.0 * t2 * c3.dot(c4) +
              192.0 * t3 * c4.squaredNorm() + 240.0 * t3 * c3.dot(c5) + 720.0 * t4 * c4.dot(c5) +
              720.0 * t5 * c5.squaredNorm();
  }
  return energy;
}

void Minco::AddEnergyGradient(Eigen::Ref<Eigen::MatrixX3d> grad_c,
                              Eigen::Ref<Eigen::VectorXd> grad_t) const {
  for (int i = 0; i < num_pieces_; ++i) {
    const double t1 = durations_[i];
    const double t2 = t1 * t1;
    const double t3 = t2 * t1;
    const double t4 = t3 * t1;
    const double t5 = t4 * t1;
    const int base = kNumCoeffs * i;
    const Eigen::RowVector3d c3 = coeffs_.row(base + 3);
    const Eigen::RowVector3d c4 = coeffs_.row(base + 4);
    const Eigen::RowVector3d c5 = coeffs_.row(base + 5);
    grad_c.row(base + 3) += 72.0 * t1 * c3 + 144.0 * t2 * c4 + 240.0 * t3 * c5;
    grad_c.row(base + 4) += 144.0 * t2 * c3 + 384.0 * t3 * c4 + 720.0 * t4 * c5;
    grad_c.row(base + 5) += 240.0 * t3 * c3 + 720.0 * t4 * c4 + 1440.0 * t5 * c5;
    grad_t[i] += PieceDerivative(coeffs_, i, t1, 3).squaredNorm();
  }
}

void Minco::PropagateGradient(const Eigen::Ref<const Eigen::MatrixX3d>& grad_c,
                              const Eigen::Ref<const Eigen::VectorXd>& grad_t,
                              Eigen::Ref<Eigen::Matrix3Xd> grad_q,
                              Eigen::Ref<Eigen::VectorXd> grad_t_total) {
  adjoint_ = grad_c;
  system_.SolveAdjoint(adjoint_);
  const int m = num_pieces_;
  for (int i = 0; i + 1 < m; ++i) {
    const int base = kRowsPerJoint * i;
    const double t = durations_[i];
    grad_q.col(i) = adjoint_.row(base + kWaypointRow).transpose();
    // Each row constrains a derivative of piece i at T_i; its T-derivative is the next one.
    const Eigen::Vector3d v = PieceDerivative(coeffs_, i, t, 1);
    const Eigen::Vector3d a = PieceDerivative(coeffs_, i, t, 2);
    const Eigen::Vector3d j = PieceDerivative(coeffs_, i, t, 3);
    const Eigen::Vector3d snap = PieceDerivative(coeffs_, i, t, 4);
    const Eigen::Vector3d crackle = PieceDerivative(coeffs_, i, t, 5);
    const double correction = adjoint_.row(base + 3).dot(snap) +
                              adjoint_.row(base + 4).dot(crackle) + adjoint_.row(base + 5).dot(v) +
                              adjoint_.row(base + 6).dot(v) + adjoint_.row(base + 7).dot(a) +
                              adjoint_.row(base + 8).dot(j);
    grad_t_total[i] = grad_t[i] - correction;
  }
  const int last = m - 1;
  const int base = kRowsPerJoint * last;
  const double t = durations_[last];
  const double correction = adjoint_.row(base + 3).dot(PieceDerivative(coeffs_, last, t, 1)) +
                            adjoint_.row(base + 4).dot(PieceDerivative(coeffs_, last, t, 2)) +
                            adjoint_.row(base + 5).dot(PieceDerivative(coeffs_, last, t, 3));
  grad_t_total[last] = grad_t[last] - correction;
}

bool Minco::ToTrajectory(Trajectory* out) const {
  out->Clear();
  if (!valid_ || num_pieces_ > Trajectory::kMaxPieces) return false;
  for (int i = 0; i < num_pieces_; ++i) {
    const Trajectory::Coeffs c = coeffs_.middleRows<kNumCoeffs>(kNumCoeffs * i).transpose();
    if (!out->AddPiece(durations_[i], c)) {
      out->Clear();
      return false;
    }
  }
  return true;
}

double TauToDuration(double tau) {
  if (tau > 0.0) return (0.5 * tau + 1.0) * tau + 1.0;
  return 1.0 / ((0.5 * tau - 1.0) * tau + 1.0);
}

double DurationGradient(double tau) {
  if (tau > 0.0) return tau + 1.0;
  const double den = (0.5 * tau - 1.0) * tau + 1.0;
  return (1.0 - tau) / (den * den);
}

double DurationToTau(double duration_s) {
  if (duration_s > 1.0) return std::sqrt(2.0 * duration_s - 1.0) - 1.0;
  return 1.0 - std::sqrt(2.0 / duration_s - 1.0);
}

TrajectoryWarmStart TrajectoryWarmStart::FromPath(const std::vector<Eigen::Vector3d>& path,
                                                  int num_pieces, double v_mps,
                                                  double min_piece_s) {
  TrajectoryWarmStart w;
  if (path.size() < 2 || num_pieces < 1 || !(v_mps > 0.0)) return w;
  double length_m = 0.0;
  for (std::size_t k = 1; k < path.size(); ++k) length_m += (path[k] - path[k - 1]).norm();
  w.waypoints.resize(3, num_pieces - 1);
  std::size_t seg = 1;
  double seg_start_m = 0.0;
  for (int i = 1; i < num_pieces; ++i) {
    const double target_m = length_m * i / num_pieces;
    while (seg + 1 < path.size() && seg_start_m + (path[seg] - path[seg - 1]).norm() < target_m) {
      seg_start_m += (path[seg] - path[seg - 1]).norm();
      ++seg;
    }
    const double seg_len_m = (path[seg] - path[seg - 1]).norm();
    const double u =
        seg_len_m > 0.0 ? std::clamp((target_m - seg_start_m) / seg_len_m, 0.0, 1.0) : 0.0;
    w.waypoints.col(i - 1) = path[seg - 1] + u * (path[seg] - path[seg - 1]);
  }
  w.durations =
      Eigen::VectorXd::Constant(num_pieces, std::max(length_m / (num_pieces * v_mps), min_piece_s));
  return w;
}

TrajectoryWarmStart TrajectoryWarmStart::FromTrajectory(const Trajectory& traj, double t_s,
                                                        int num_pieces, double min_piece_s) {
  TrajectoryWarmStart w;
  if (traj.empty() || num_pieces < 1) return w;
  const double t0_s = std::clamp(std::isfinite(t_s) ? t_s : 0.0, 0.0, traj.Duration());
  const double step_s = (traj.Duration() - t0_s) / num_pieces;
  w.waypoints.resize(3, num_pieces - 1);
  for (int i = 1; i < num_pieces; ++i) w.waypoints.col(i - 1) = traj.Position(t0_s + i * step_s);
  w.durations = Eigen::VectorXd::Constant(num_pieces, std::max(step_s, min_piece_s));
  return w;
}

bool TrajectoryCost::Setup(const TrajectoryRequest& request,
                           const TrajectoryOptimizerConfig& config, int num_pieces) {
  config_ = config;
  if (num_pieces < 1 || num_pieces > Trajectory::kMaxPieces || !AllFinite(request.start_p) ||
      !AllFinite(request.start_v) || !AllFinite(request.start_a) || !AllFinite(request.goal_p) ||
      !AllFinite(request.goal_v) || !AllFinite(request.goal_a)) {
    return false;
  }
  Eigen::Matrix3d start_pva;
  start_pva << request.start_p, request.start_v, request.start_a;
  Eigen::Matrix3d end_pva;
  end_pva << request.goal_p, request.goal_v, request.goal_a;
  if (!minco_.Reset(start_pva, end_pva, num_pieces)) return false;

  const int num_h = static_cast<int>(request.halfspaces.size());
  normals_.resize(num_h, 3);
  offsets_.resize(num_h);
  g_.resize(num_h);
  candidates_.reserve(static_cast<std::size_t>(num_h));
  sample_p_.resize(3, config.samples_per_piece + 1);
  sample_v_.resize(3, config.samples_per_piece + 1);
  sample_a_.resize(3, config.samples_per_piece + 1);
  for (int h = 0; h < num_h; ++h) {
    const Halfspace& hs = request.halfspaces[static_cast<std::size_t>(h)];
    const double norm = hs.normal.norm();
    if (!hs.normal.allFinite() || !std::isfinite(hs.offset) || !(norm > 0.0)) return false;
    normals_.row(h) = hs.normal.transpose() / norm;
    offsets_[h] = hs.offset / norm - config.margin_m;
  }
  abs_normals_ = normals_.cwiseAbs();
  const double scale = 1.0 - config.limit_margin_fraction;
  v_limit_sq_ = (scale * config.v_max_mps) * (scale * config.v_max_mps);
  a_limit_sq_ = (scale * config.a_max_mps2) * (scale * config.a_max_mps2);

  waypoints_.resize(3, num_pieces - 1);
  durations_.resize(num_pieces);
  grad_c_.resize(Minco::kNumCoeffs * num_pieces, 3);
  grad_t_.resize(num_pieces);
  grad_q_.resize(3, num_pieces - 1);
  num_evaluations_ = 0;
  return true;
}

void TrajectoryCost::Pack(const Eigen::Matrix3Xd& waypoints, const Eigen::VectorXd& durations,
                          double* x) const {
  const int m = num_pieces();
  Eigen::Map<Eigen::Matrix3Xd>(x, 3, m - 1) = waypoints;
  for (int i = 0; i < m; ++i) x[3 * (m - 1) + i] = DurationToTau(durations[i]);
}

void TrajectoryCost::Unpack(const double* x, Eigen::Matrix3Xd* waypoints,
                            Eigen::VectorXd* durations) const {
  const int m = num_pieces();
  *waypoints = Eigen::Map<const Eigen::Matrix3Xd>(x, 3, m - 1);
  for (int i = 0; i < m; ++i) (*durations)[i] = TauToDuration(x[3 * (m - 1) + i]);
}

bool TrajectoryCost::Evaluate(const double* x, double* cost, double* grad) {
  ++num_evaluations_;
  const int m = num_pieces();
  if (m < 1) return false;
  const int num_q = 3 * (m - 1);
  for (int i = 0; i < m; ++i) durations_[i] = TauToDuration(x[num_q + i]);
  const Eigen::Map<const Eigen::Matrix3Xd> q(x, 3, m - 1);
  if (!CostAndGradient(q, durations_, cost, grad != nullptr)) return false;
  if (grad != nullptr) {
    Eigen::Map<Eigen::Matrix3Xd>(grad, 3, m - 1) = grad_q_;
    for (int i = 0; i < m; ++i) grad[num_q + i] = grad_t_[i] * DurationGradient(x[num_q + i]);
  }
  return true;
}

bool TrajectoryCost::EvaluateQT(const Eigen::Ref<const Eigen::Matrix3Xd>& waypoints,
                                const Eigen::Ref<const Eigen::VectorXd>& durations, double* cost,
                                Eigen::Matrix3Xd* grad_q, Eigen::VectorXd* grad_t) {
  if (!CostAndGradient(waypoints, durations, cost, true)) return false;
  if (grad_q != nullptr) *grad_q = grad_q_;
  if (grad_t != nullptr) *grad_t = grad_t_;
  return true;
}

bool TrajectoryCost::CostAndGradient(const Eigen::Ref<const Eigen::Matrix3Xd>& waypoints,
                                     const Eigen::Ref<const Eigen::VectorXd>& durations,
                                     double* cost, bool with_gradient) {
  if (!minco_.SetParameters(waypoints, durations)) return false;
  grad_c_.setZero();
  grad_t_.setZero();
  double j = minco_.Energy() + config_.rho * durations.sum();
  j += AddPenalty(grad_c_, grad_t_);
  if (!std::isfinite(j)) return false;
  *cost = j;
  if (with_gradient) {
    minco_.AddEnergyGradient(grad_c_, grad_t_);
    grad_t_.array() += config_.rho;
    minco_.PropagateGradient(grad_c_, grad_t_, grad_q_, grad_t_);
  }
  return true;
}

double TrajectoryCost::AddPenalty(Eigen::Ref<Eigen::MatrixX3d> grad_c,
                                  Eigen::Ref<Eigen::VectorXd> grad_t) const {
  constexpr double kEndWeight = 0.5;  // trapezoid rule (eq. 20)
  const int kappa = config_.samples_per_piece;
  const int num_h = static_cast<int>(offsets_.size());
  const Eigen::MatrixX3d& c = minco_.coeffs();
  const double w_h = config_.weight_halfspace;
  const double w_v = config_.weight_speed;
  const double w_a = config_.weight_accel;
  double total = 0.0;
  const Eigen::VectorXd& durations = minco_.durations();
  for (int i = 0; i < num_pieces(); ++i) {
    const double t_i = durations[i];
    const double step = t_i / kappa;
    // The piece's coefficients, row k the 3-vector of s^k, in a fixed-size copy so that the
    // Horner sums below are unrolled.
    const Eigen::Matrix<double, Minco::kNumCoeffs, 3> ci =
        c.middleRows<Minco::kNumCoeffs>(Minco::kNumCoeffs * i);
    // Pass 1: position, velocity and acceleration at every sample, and the samples' box.
    for (int j = 0; j <= kappa; ++j) {
      const double s1 = static_cast<double>(j) / kappa * t_i;
      sample_p_.col(j) =
          (ci.row(0) +
           s1 * (ci.row(1) +
                 s1 * (ci.row(2) + s1 * (ci.row(3) + s1 * (ci.row(4) + s1 * ci.row(5))))))
              .transpose();
      sample_v_.col(j) =
          (ci.row(1) +
           s1 * (2.0 * ci.row(2) +
                 s1 * (3.0 * ci.row(3) + s1 * (4.0 * ci.row(4) + s1 * 5.0 * ci.row(5)))))
              .transpose();
      sample_a_.col(j) = (2.0 * ci.row(2) +
                          s1 * (6.0 * ci.row(3) + s1 * (12.0 * ci.row(4) + s1 * 20.0 * ci.row(5))))
                             .transpose();
    }
    // A halfspace that the whole box satisfies holds at every sample of the piece: only the
    // others are tested sample by sample (most pieces keep well inside most faces).
    candidates_.clear();
    if (num_h > 0) {
      const Eigen::Vector3d lo = sample_p_.rowwise().minCoeff();
      const Eigen::Vector3d hi = sample_p_.rowwise().maxCoeff();
      const Eigen::Vector3d mid = 0.5 * (lo + hi);
      const Eigen::Vector3d half = 0.5 * (hi - lo);
      g_ = normals_.col(0) * mid.x() + normals_.col(1) * mid.y() + normals_.col(2) * mid.z() +
           abs_normals_.col(0) * half.x() + abs_normals_.col(1) * half.y() +
           abs_normals_.col(2) * half.z() - offsets_;
      for (int h = 0; h < num_h; ++h)
        if (g_[h] > 0.0) candidates_.push_back(h);
    }
    // Pass 2: the penalties.
    for (int j = 0; j <= kappa; ++j) {
      const double frac = static_cast<double>(j) / kappa;
      const double s1 = frac * t_i;
      const Eigen::Vector3d p = sample_p_.col(j);
      const Eigen::Vector3d v = sample_v_.col(j);
      const Eigen::Vector3d a = sample_a_.col(j);

      double pen = 0.0;
      Eigen::Vector3d gp = Eigen::Vector3d::Zero();
      Eigen::Vector3d gv = Eigen::Vector3d::Zero();
      Eigen::Vector3d ga = Eigen::Vector3d::Zero();
      bool active = false;
      for (const int h : candidates_) {
        const double g =
            normals_(h, 0) * p.x() + normals_(h, 1) * p.y() + normals_(h, 2) * p.z() - offsets_[h];
        if (g > 0.0) {
          active = true;
          pen += w_h * g * g * g;
          gp += (3.0 * w_h * g * g) * normals_.row(h).transpose();
        }
      }
      const double gv_viol = v.squaredNorm() - v_limit_sq_;
      if (gv_viol > 0.0) {
        active = true;
        pen += w_v * gv_viol * gv_viol * gv_viol;
        gv += (6.0 * w_v * gv_viol * gv_viol) * v;
      }
      const double ga_viol = a.squaredNorm() - a_limit_sq_;
      if (ga_viol > 0.0) {
        active = true;
        pen += w_a * ga_viol * ga_viol * ga_viol;
        ga += (6.0 * w_a * ga_viol * ga_viol) * a;
      }
      if (!active) continue;
      const double s2 = s1 * s1;
      const double s3 = s2 * s1;
      const double s4 = s3 * s1;
      const double s5 = s4 * s1;
      Eigen::Matrix<double, 6, 1> b0, b1, b2;
      b0 << 1.0, s1, s2, s3, s4, s5;
      b1 << 0.0, 1.0, 2.0 * s1, 3.0 * s2, 4.0 * s3, 5.0 * s4;
      b2 << 0.0, 0.0, 2.0, 6.0 * s1, 12.0 * s2, 20.0 * s3;
      const Eigen::Vector3d jerk =
          (6.0 * ci.row(3) + s1 * (24.0 * ci.row(4) + s1 * 60.0 * ci.row(5))).transpose();
      const double omega = (j == 0 || j == kappa) ? kEndWeight : 1.0;
      const double weight = omega * step;
      total += weight * pen;
      grad_c.middleRows<Minco::kNumCoeffs>(Minco::kNumCoeffs * i) +=
          weight * (b0 * gp.transpose() + b1 * gv.transpose() + b2 * ga.transpose());
      grad_t[i] += omega * pen / kappa + weight * frac * (gp.dot(v) + gv.dot(a) + ga.dot(jerk));
    }
  }
  return total;
}

const char* ToString(OptimizerStatus status) {
  switch (status) {
    case OptimizerStatus::kConverged:
      return "converged";
    case OptimizerStatus::kIterationLimit:
      return "iteration_limit";
    case OptimizerStatus::kFailed:
      return "failed";
    case OptimizerStatus::kBadInput:
      return "bad_input";
    case OptimizerStatus::kInfeasible:
      return "infeasible";
  }
  return "unknown";
}

namespace {

// Forwards Ceres' evaluations to a TrajectoryCost owned by the optimizer.
class CeresCost final : public ceres::FirstOrderFunction {
 public:
  explicit CeresCost(TrajectoryCost* cost) : cost_(cost) {}
  bool Evaluate(const double* x, double* cost, double* grad) const override {
    return cost_->Evaluate(x, cost, grad);
  }
  int NumParameters() const override { return cost_->num_variables(); }

 private:
  TrajectoryCost* cost_;
};

// The stopping rule on J: converged once J fell by at most tolerance |J| over the last
// `window` iterations. One iteration's decrease (Ceres' function_tolerance) stops L-BFGS
// after any single short step, which its curved penalty valleys produce often.
class RelativeDecreaseRule final : public ceres::IterationCallback {
 public:
  RelativeDecreaseRule(double tolerance, int window) : tolerance_(tolerance), window_(window) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    const int k = summary.iteration;
    costs_[static_cast<std::size_t>(k % kSlots)] = summary.cost;
    if (k < window_) return ceres::SOLVER_CONTINUE;
    const double decrease = costs_[static_cast<std::size_t>((k - window_) % kSlots)] - summary.cost;
    return decrease <= tolerance_ * std::abs(summary.cost) ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
                                                           : ceres::SOLVER_CONTINUE;
  }

 private:
  static constexpr int kSlots = TrajectoryOptimizerConfig::kMaxToleranceWindow + 1;
  double tolerance_;
  int window_;
  std::array<double, kSlots> costs_{};
};

constexpr double kDykstraTolerance_m = 1e-7;
constexpr int kDykstraMaxSweeps = 200;
constexpr double kGoalMovedTolerance_m = 1e-9;

// Dykstra's projection of y onto { z : n_h^T z <= o_h - margin_m for all h }; returns the
// largest remaining violation.
double ProjectIntoHalfspaces(const std::vector<Halfspace>& hs, double margin_m,
                             std::vector<Eigen::Vector3d>* increments, Eigen::Vector3d* y) {
  increments->assign(hs.size(), Eigen::Vector3d::Zero());
  double worst = 0.0;
  for (int sweep = 0; sweep < kDykstraMaxSweeps; ++sweep) {
    for (std::size_t h = 0; h < hs.size(); ++h) {
      const Eigen::Vector3d z = *y + (*increments)[h];
      const double excess = hs[h].normal.dot(z) - (hs[h].offset - margin_m);
      const Eigen::Vector3d projected =
          excess > 0.0 ? Eigen::Vector3d(z - excess * hs[h].normal) : z;
      (*increments)[h] = z - projected;
      *y = projected;
    }
    worst = 0.0;
    for (const Halfspace& h : hs) worst = std::max(worst, h.SignedDistance(*y) + margin_m);
    if (worst <= kDykstraTolerance_m) break;
  }
  return worst;
}

}  // namespace

TrajectoryOptimizer::TrajectoryOptimizer(const TrajectoryOptimizerConfig& config)
    : config_(config) {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("TrajectoryOptimizerConfig: ") + what);
  };
  require(config.num_pieces >= 1 && config.num_pieces <= Trajectory::kMaxPieces,
          "num_pieces must be in [1, Trajectory::kMaxPieces]");
  require(config.v_max_mps > 0.0 && std::isfinite(config.v_max_mps), "v_max_mps must be > 0");
  require(config.a_max_mps2 > 0.0 && std::isfinite(config.a_max_mps2), "a_max_mps2 must be > 0");
  require(config.rho >= 0.0 && std::isfinite(config.rho), "rho must be >= 0");
  require(
      config.weight_halfspace >= 0.0 && config.weight_speed >= 0.0 && config.weight_accel >= 0.0,
      "penalty weights must be >= 0");
  require(config.margin_m >= 0.0, "margin_m must be >= 0");
  require(config.limit_margin_fraction >= 0.0 && config.limit_margin_fraction < 1.0,
          "limit_margin_fraction must be in [0, 1)");
  require(config.samples_per_piece >= 1, "samples_per_piece must be >= 1");
  require(config.max_iterations >= 1, "max_iterations must be >= 1");
  require(config.max_solve_time_s >= 0.0, "max_solve_time_s must be >= 0");
  require(config.lbfgs_rank >= 1, "lbfgs_rank must be >= 1");
  require(config.function_tolerance >= 0.0 && config.gradient_tolerance >= 0.0 &&
              config.parameter_tolerance >= 0.0,
          "tolerances must be >= 0");
  require(config.function_tolerance_window >= 1 &&
              config.function_tolerance_window <= TrajectoryOptimizerConfig::kMaxToleranceWindow,
          "function_tolerance_window must be in [1, kMaxToleranceWindow]");
  require(config.check_dt_s > 0.0, "check_dt_s must be > 0");
  require(config.feasible_violation_m >= 0.0 && config.feasible_speed_fraction >= 0.0 &&
              config.feasible_accel_fraction >= 0.0,
          "feasible_violation_m and feasible_*_fraction must be >= 0");
  require(config.min_initial_piece_s > 0.0, "min_initial_piece_s must be > 0");
  require(config.initial_speed_fraction > 0.0, "initial_speed_fraction must be > 0");
}

bool TrajectoryOptimizer::ClampGoal(TrajectoryRequest* request) {
  const Eigen::Vector3d goal = request->goal_p;
  Eigen::Vector3d y = goal;
  if (ProjectIntoHalfspaces(request->halfspaces, config_.margin_m, &dykstra_increments_, &y) >
      kDykstraTolerance_m) {
    // The shrunk region is empty or too thin: settle for the halfspaces themselves.
    y = goal;
    ProjectIntoHalfspaces(request->halfspaces, 0.0, &dykstra_increments_, &y);
  }
  if ((y - goal).norm() <= kGoalMovedTolerance_m) return false;
  request->goal_p = y;
  return true;
}

OptimizerResult TrajectoryOptimizer::Solve(const TrajectoryRequest& request,
                                           const TrajectoryWarmStart* warm_start) {
  OptimizerResult result;
  try {
    int m = config_.num_pieces;
    const bool warm = warm_start != nullptr && !warm_start->empty();
    if (warm) {
      m = static_cast<int>(warm_start->durations.size());
      if (m > Trajectory::kMaxPieces || warm_start->waypoints.cols() != m - 1 ||
          !warm_start->waypoints.allFinite() || !warm_start->durations.allFinite() ||
          !(warm_start->durations.array() > 0.0).all()) {
        return result;
      }
    }
    for (const Halfspace& h : request.halfspaces) {
      if (!h.normal.allFinite() || !std::isfinite(h.offset) || !(h.normal.norm() > 0.0)) {
        return result;
      }
    }
    request_ = request;
    for (Halfspace& h : request_.halfspaces) {
      const double norm = h.normal.norm();
      h.normal /= norm;
      h.offset /= norm;
    }
    if (!request_.goal_p.allFinite()) return result;
    result.goal_clamped = ClampGoal(&request_);
    if (!cost_.Setup(request_, config_, m)) return result;

    x_.assign(static_cast<std::size_t>(cost_.num_variables()), 0.0);
    if (warm) {
      cost_.Pack(warm_start->waypoints, warm_start->durations, x_.data());
    } else {
      const Eigen::Vector3d delta = request_.goal_p - request_.start_p;
      Eigen::Matrix3Xd waypoints(3, m - 1);
      for (int i = 1; i < m; ++i) {
        waypoints.col(i - 1) = request_.start_p + (static_cast<double>(i) / m) * delta;
      }
      const Eigen::VectorXd durations = Eigen::VectorXd::Constant(
          m, std::max(delta.norm() / (m * config_.initial_speed_fraction * config_.v_max_mps),
                      config_.min_initial_piece_s));
      cost_.Pack(waypoints, durations, x_.data());
    }

    double initial_cost = 0.0;
    if (!cost_.Evaluate(x_.data(), &initial_cost, nullptr)) return result;
    result.initial_cost = initial_cost;

    ceres::GradientProblemSolver::Options options;
    options.line_search_direction_type = ceres::LBFGS;
    options.line_search_type = ceres::WOLFE;
    // Scale L-BFGS's initial inverse Hessian by y's / y'y (Nocedal & Wright eq. 7.20): with
    // Ceres' default (identity) the first trial step of every iteration is badly sized, and
    // the Wolfe line search spent most evaluations bracketing it. Measured on sprr_bench:
    // `minco` p50 1.01 -> 0.77 ms, converged 94.5 -> 97.5 %; `replan_cycle` back end p50
    // 1.78 -> 0.68 ms.
    options.use_approximate_eigenvalue_bfgs_scaling = true;
    options.max_lbfgs_rank = config_.lbfgs_rank;
    options.max_num_iterations = config_.max_iterations;
    if (config_.max_solve_time_s > 0.0)
      options.max_solver_time_in_seconds = config_.max_solve_time_s;
    options.function_tolerance = 0.0;  // RelativeDecreaseRule instead
    RelativeDecreaseRule decrease_rule(config_.function_tolerance,
                                       config_.function_tolerance_window);
    options.callbacks.push_back(&decrease_rule);
    options.gradient_tolerance = config_.gradient_tolerance;
    options.parameter_tolerance = config_.parameter_tolerance;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;

    ceres::GradientProblem problem(new CeresCost(&cost_));
    ceres::GradientProblemSolver::Summary summary;
    ceres::Solve(options, problem, x_.data(), &summary);

    switch (summary.termination_type) {
      case ceres::CONVERGENCE:
      case ceres::USER_SUCCESS:
        result.status = OptimizerStatus::kConverged;
        break;
      case ceres::NO_CONVERGENCE:
        result.status = OptimizerStatus::kIterationLimit;
        break;
      default:
        result.status = OptimizerStatus::kFailed;
        break;
    }
    result.iterations = std::max(0, static_cast<int>(summary.iterations.size()) - 1);
    result.num_evaluations = cost_.num_evaluations();
    result.solve_time_s = summary.total_time_in_seconds;
    result.evaluation_time_s =
        summary.cost_evaluation_time_in_seconds + summary.gradient_evaluation_time_in_seconds;

    double final_cost = 0.0;
    if (!cost_.Evaluate(x_.data(), &final_cost, nullptr) ||
        !cost_.minco().ToTrajectory(&result.trajectory)) {
      result.status = OptimizerStatus::kFailed;
      result.trajectory.Clear();
      return result;
    }
    result.cost = final_cost;
    result.check = CheckTrajectory(result.trajectory, request_.halfspaces, config_.check_dt_s);
    double start_violation_m = 0.0;
    for (const Halfspace& h : request_.halfspaces)
      start_violation_m = std::max(start_violation_m, h.SignedDistance(request_.start_p));
    const double allowed_violation_m =
        std::max(config_.feasible_violation_m, start_violation_m + kStartViolationSlackM);
    if (!(result.check.max_violation_m <= allowed_violation_m) ||
        !(result.check.max_speed_mps <=
          (1.0 + config_.feasible_speed_fraction) * config_.v_max_mps) ||
        !(result.check.max_accel_mps2 <=
          (1.0 + config_.feasible_accel_fraction) * config_.a_max_mps2))
      result.status = OptimizerStatus::kInfeasible;
  } catch (...) {
    result.status = OptimizerStatus::kFailed;
    result.trajectory.Clear();
  }
  return result;
}

}  // namespace sprr::planner
