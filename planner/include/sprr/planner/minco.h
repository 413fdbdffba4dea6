#pragma once
// MINCO back end (paper section IV-B/C, eq. 15-20; DESIGN.md section 6), after Wang et al.,
// "Geometrically Constrained Trajectory Optimization for Multicopters", T-RO 2022 (GCOPTER).
//
// Three layers:
//  - BandedSystem: an n x n banded matrix with an in-place LU factorisation without pivoting
//    and forward / adjoint solves, O(n (p + q) q) and O(n (p + q)) for bandwidths p, q.
//  - Minco: the s = 3 map c = M(q, T) from inner waypoints and durations to the coefficients
//    of M quintic pieces, through A(T) c = b(q, start, end), and the propagation of a cost's
//    gradient with respect to c and T back to q and T through the adjoint system.
//  - TrajectoryCost and TrajectoryOptimizer: the penalised problem (eq. 17-20) over
//    x = [q, tau], T = T(tau) a smooth positive map, solved by L-BFGS (Ceres
//    GradientProblemSolver) with analytic gradients.

#include <Eigen/Core>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/planner/trajectory.h"

namespace sprr::planner {

/// A square banded matrix stored by diagonals, with lower bandwidth p and upper bandwidth q:
/// entry (i, j) is stored iff -p <= j - i <= q. Factorize() overwrites it with L and U of
/// A = L U (unit lower L) without pivoting, which suits the MINCO matrix whose rows are
/// ordered so that every pivot is a nonzero constant or a power of T_i.
class BandedSystem {
 public:
  /// Resizes to n x n with bandwidths (lower, upper) and zeroes every entry. Allocates only
  /// when the storage must grow.
  void Reset(int n, int lower, int upper);
  void SetZero();
  int size() const { return n_; }
  /// Entry (i, j); (i, j) must lie inside the band.
  double& operator()(int i, int j) { return data_[Index(i, j)]; }
  double operator()(int i, int j) const { return data_[Index(i, j)]; }
  /// In-place LU. Returns false if a pivot is zero or not finite.
  bool Factorize();
  /// Solves A x = b in place (b is n x 3), after Factorize().
  void Solve(Eigen::Ref<Eigen::MatrixX3d> b) const;
  /// Solves A^T x = b in place, after Factorize().
  void SolveAdjoint(Eigen::Ref<Eigen::MatrixX3d> b) const;

 private:
  int Index(int i, int j) const { return (i - j + upper_) * n_ + j; }

  int n_ = 0;
  int lower_ = 0;
  int upper_ = 0;
  std::vector<double> data_;
};

/// Minimum-jerk (s = 3) MINCO for 3-D trajectories (paper eq. 16). With M pieces of
/// durations T_i, the coefficients c (6M x 3, row 6 i + k multiplies s^k on piece i) solve
/// A(T) c = b: start p, v, a (3 rows); at each of the M - 1 inner joints continuity of jerk
/// and snap, the waypoint position q_i, and continuity of p, v, a (6 rows); end p, v, a
/// (3 rows). A is banded with bandwidths (6, 6), so M(q, T) costs O(M).
///
/// Gradient propagation: for a cost J(c, T), with G = A^{-T} dJ/dc,
/// dJ/dq_i = G row of the waypoint constraint of joint i, and
/// dJ/dT_i (total) = dJ/dT_i - G^T (dA/dT_i) c, where each row of (dA/dT_i) c is the next
/// derivative of piece i at T_i of what that row constrains.
class Minco {
 public:
  static constexpr int kNumCoeffs = Trajectory::kNumCoeffs;

  /// Sets the fixed boundary states (columns p, v, a) and the number of pieces (>= 1).
  /// Allocates only when the number of pieces changes. Returns false on bad input.
  bool Reset(const Eigen::Matrix3d& start_pva, const Eigen::Matrix3d& end_pva, int num_pieces);

  /// Computes c = M(q, T): waypoints is 3 x (M - 1), durations has M entries, each finite and
  /// > 0. Returns false, leaving the coefficients undefined, on bad input or a zero pivot.
  /// Does not allocate.
  bool SetParameters(const Eigen::Ref<const Eigen::Matrix3Xd>& waypoints,
                     const Eigen::Ref<const Eigen::VectorXd>& durations);

  int num_pieces() const { return num_pieces_; }
  const Eigen::MatrixX3d& coeffs() const { return coeffs_; }
  const Eigen::VectorXd& durations() const { return durations_; }

  /// Jerk energy sum_i integral_0^{T_i} ||p_i'''(s)||^2 ds (paper eq. 15a).
  double Energy() const;
  /// Adds the partial gradients of Energy() (paper eq. 18 without rho): to grad_c (6M x 3)
  /// 2 (integral beta''' beta'''^T) c_i, to grad_t (M) ||p_i'''(T_i)||^2.
  void AddEnergyGradient(Eigen::Ref<Eigen::MatrixX3d> grad_c,
                         Eigen::Ref<Eigen::VectorXd> grad_t) const;

  /// Maps the partial gradients dJ/dc (6M x 3) and dJ/dT (M) of a cost through c = M(q, T)
  /// to dJ/dq (3 x (M - 1)) and the total dJ/dT (M), after SetParameters(). grad_t_total may
  /// alias grad_t. Does not allocate.
  void PropagateGradient(const Eigen::Ref<const Eigen::MatrixX3d>& grad_c,
                         const Eigen::Ref<const Eigen::VectorXd>& grad_t,
                         Eigen::Ref<Eigen::Matrix3Xd> grad_q,
                         Eigen::Ref<Eigen::VectorXd> grad_t_total);

  /// Copies the pieces into out. Returns false if there are more than Trajectory::kMaxPieces
  /// or no valid parameters were set.
  bool ToTrajectory(Trajectory* out) const;

 private:
  int num_pieces_ = 0;
  bool valid_ = false;
  Eigen::Matrix3d start_pva_ = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d end_pva_ = Eigen::Matrix3d::Zero();
  Eigen::VectorXd durations_;
  BandedSystem system_;
  Eigen::MatrixX3d coeffs_;
  Eigen::MatrixX3d rhs_;      // b, then c
  Eigen::MatrixX3d adjoint_;  // G = A^{-T} dJ/dc
};

/// Smooth map from an unconstrained tau to a duration T > 0 (GCOPTER): T = tau^2 / 2 + tau + 1
/// for tau > 0 and T = 1 / (tau^2 / 2 - tau + 1) for tau <= 0; C^1, monotone, T(0) = 1 s.
double TauToDuration(double tau);
/// dT/dtau of TauToDuration.
double DurationGradient(double tau);
/// The inverse map; T must be > 0.
double DurationToTau(double duration_s);

/// A trajectory whose start lies outside a halfspace may end up at most this much farther out
/// than its start and still count as inside (it cannot do better at t = 0).
inline constexpr double kStartViolationSlackM = 1e-3;

/// Weights and limits of the back end. Units: cost units are those of the jerk energy
/// (m^2/s^5); rho is cost per second of duration.
struct TrajectoryOptimizerConfig {
  static constexpr int kMaxToleranceWindow = 32;
  int num_pieces = 5;                   ///< M when no warm start is given, 1..kMaxPieces
  double v_max_mps = 1.0;               ///< speed limit v_m of eq. 15d
  double a_max_mps2 = 2.0;              ///< acceleration limit a_m of eq. 15d
  double rho = 64.0;                    ///< time weight of eq. 15a
  double weight_halfspace = 1.0e5;      ///< w_h of the halfspace penalty (eq. 19-20)
  double weight_speed = 1.0e5;          ///< w_v
  double weight_accel = 1.0e5;          ///< w_a
  double margin_m = 0.03;               ///< halfspaces are shrunk by this inside the penalty
  double limit_margin_fraction = 0.03;  ///< v_max and a_max are scaled by (1 - this) inside
                                        ///< the penalty, so that small residual violations
                                        ///< of the soft penalty stay within the limits
  int samples_per_piece = 8;            ///< kappa of eq. 20
  int max_iterations = 200;             ///< L-BFGS iterations
  /// Wall-time cap on one solve (kIterationLimit if hit); 0 = none. Off by default: a cap
  /// makes the result depend on the machine's load, and the same seed must give the same
  /// trial everywhere; max_iterations bounds the solve instead.
  double max_solve_time_s = 0.0;
  int lbfgs_rank = 20;  ///< L-BFGS memory
  /// Converged when J fell by at most this fraction of |J| over the last
  /// function_tolerance_window iterations: J_{k-w} - J_k <= function_tolerance |J_k|.
  double function_tolerance = 1e-4;
  int function_tolerance_window = 5;  ///< w of function_tolerance, 1..kMaxToleranceWindow
  double gradient_tolerance = 1e-5;   ///< max-norm of the gradient that counts as converged
  double parameter_tolerance = 1e-8;  ///< relative step that counts as converged
  double check_dt_s = 0.01;           ///< sampling step of the final violation check
  /// The final check's tolerances: the result is kInfeasible if, sampled every check_dt_s,
  /// it leaves a halfspace by more than feasible_violation_m (or, when the start is already
  /// outside, by more than kStartViolationSlackM beyond the start's violation), or exceeds
  /// v_max or a_max by more than these fractions. The defaults are LocalPlannerConfig's
  /// acceptance, so that a result MINCO calls usable is one the local planner flies; the
  /// penalty's own margins (margin_m, limit_margin_fraction) keep a converged result inside.
  double feasible_violation_m = 0.01;
  double feasible_speed_fraction = 0.02;
  double feasible_accel_fraction = 0.05;
  double min_initial_piece_s = 0.2;     ///< floor on the initial guess's piece durations
  double initial_speed_fraction = 0.5;  ///< straight-line guess: durations from distance /
                                        ///< (this * v_max), so that it starts near feasible
};

/// One planning request: fixed start state, goal state, and the halfspaces
/// {y : n^T y <= offset} the trajectory must stay in (paper eq. 15c, 15e).
struct TrajectoryRequest {
  Eigen::Vector3d start_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d start_v = Eigen::Vector3d::Zero();
  Eigen::Vector3d start_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_v = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_a = Eigen::Vector3d::Zero();
  std::vector<Halfspace> halfspaces;  ///< normals unit length; empty means unconstrained
};

/// An initial guess: inner waypoints (3 x (M - 1)) and durations (M, each > 0), e.g. from
/// the front end's path or from the previous trajectory. Its M overrides config.num_pieces.
struct TrajectoryWarmStart {
  Eigen::Matrix3Xd waypoints;
  Eigen::VectorXd durations;

  /// Resamples a polyline (start first, goal last) at M equal arc lengths, with durations
  /// proportional to length at speed v_mps (each at least min_piece_s). Empty if the path
  /// has fewer than 2 points or M < 1.
  static TrajectoryWarmStart FromPath(const std::vector<Eigen::Vector3d>& path, int num_pieces,
                                      double v_mps, double min_piece_s);
  /// The remainder of traj after t_s, cut into M pieces of equal duration (each at least
  /// min_piece_s). Empty if traj is empty or M < 1.
  static TrajectoryWarmStart FromTrajectory(const Trajectory& traj, double t_s, int num_pieces,
                                            double min_piece_s);
  bool empty() const { return durations.size() == 0; }
};

/// The penalised objective of paper eq. 17-20 over x = [q (3 (M - 1), column by column),
/// tau (M)]:
///   J = sum_i E_i + rho sum_i T_i
///       + sum_i (T_i / kappa) sum_{j=0..kappa} w_j [ sum_h w_h max(n_h^T p - o_h + margin, 0)^3
///           + w_v max(||v||^2 - v_m^2, 0)^3 + w_a max(||a||^2 - a_m^2, 0)^3 ]
/// with p, v, a of piece i at s = (j / kappa) T_i, trapezoid weights w_0 = w_kappa = 1/2 and
/// w_j = 1 otherwise, and v_m, a_m the limits scaled by (1 - limit_margin_fraction).
/// Setup() sizes every buffer; Evaluate() then does not allocate.
class TrajectoryCost {
 public:
  /// Returns false on bad input (M < 1 or > Trajectory::kMaxPieces, non-finite states).
  bool Setup(const TrajectoryRequest& request, const TrajectoryOptimizerConfig& config,
             int num_pieces);

  int num_pieces() const { return minco_.num_pieces(); }
  int num_variables() const { return 4 * minco_.num_pieces() - 3; }

  /// Cost at x = [q, tau] and, if grad is not null, its gradient. Returns false (cost
  /// undefined) if the map fails, e.g. on non-finite x.
  bool Evaluate(const double* x, double* cost, double* grad);

  /// Cost at (q, T) directly and, if the pointers are not null, dJ/dq and dJ/dT (total).
  bool EvaluateQT(const Eigen::Ref<const Eigen::Matrix3Xd>& waypoints,
                  const Eigen::Ref<const Eigen::VectorXd>& durations, double* cost,
                  Eigen::Matrix3Xd* grad_q, Eigen::VectorXd* grad_t);

  /// The MINCO map at the last evaluated point.
  const Minco& minco() const { return minco_; }

  /// Packs (q, T) into x = [q, tau].
  void Pack(const Eigen::Matrix3Xd& waypoints, const Eigen::VectorXd& durations, double* x) const;
  /// Unpacks x = [q, tau] into (q, T); the outputs must already have the right size.
  void Unpack(const double* x, Eigen::Matrix3Xd* waypoints, Eigen::VectorXd* durations) const;

  /// Number of Evaluate() calls since Setup(), for profiling.
  int num_evaluations() const { return num_evaluations_; }

 private:
  // Adds the sampled penalty terms and their partial gradients for the current coefficients.
  // Cost at (q, T); with_gradient leaves dJ/dq and dJ/dT in grad_q_ and grad_t_.
  bool CostAndGradient(const Eigen::Ref<const Eigen::Matrix3Xd>& waypoints,
                       const Eigen::Ref<const Eigen::VectorXd>& durations, double* cost,
                       bool with_gradient);
  double AddPenalty(Eigen::Ref<Eigen::MatrixX3d> grad_c, Eigen::Ref<Eigen::VectorXd> grad_t) const;

  TrajectoryOptimizerConfig config_;
  Minco minco_;
  Eigen::MatrixX3d normals_;      // one unit normal per row: the columns are n_x, n_y, n_z
  Eigen::VectorXd offsets_;       // offset - margin
  Eigen::MatrixX3d abs_normals_;  // |normals_|, for the box test of AddPenalty
  // AddPenalty's scratch: one piece's samples, the box test, the halfspaces it leaves.
  mutable Eigen::Matrix3Xd sample_p_, sample_v_, sample_a_;
  mutable Eigen::VectorXd g_;
  mutable std::vector<int> candidates_;
  double v_limit_sq_ = 0.0;
  double a_limit_sq_ = 0.0;
  Eigen::Matrix3Xd waypoints_;
  Eigen::VectorXd durations_;
  Eigen::MatrixX3d grad_c_;
  Eigen::VectorXd grad_t_;
  Eigen::Matrix3Xd grad_q_;
  int num_evaluations_ = 0;
};

/// How a solve ended. Every status but kBadInput and kInfeasible comes with a trajectory that
/// passed the final check (TrajectoryOptimizerConfig::feasible_*), so kConverged means usable.
enum class OptimizerStatus {
  kConverged,       ///< a convergence tolerance was met
  kIterationLimit,  ///< max_iterations or max_solve_time_s reached; best trajectory found
  kFailed,          ///< the solver stopped without converging (e.g. line search failed), or
                    ///< produced no trajectory
  kBadInput,        ///< NaN / infinite input, M out of range, bad warm start; no trajectory
  kInfeasible,      ///< however the solver stopped, its trajectory breaks a halfspace, v_max or
                    ///< a_max beyond the check's tolerances (OptimizerResult::check says how)
};

const char* ToString(OptimizerStatus status);

struct OptimizerResult {
  OptimizerStatus status = OptimizerStatus::kBadInput;
  Trajectory trajectory;           ///< empty on kBadInput
  int iterations = 0;              ///< L-BFGS iterations
  int num_evaluations = 0;         ///< cost and gradient evaluations
  double cost = 0.0;               ///< final penalised cost J
  double initial_cost = 0.0;       ///< J at the initial guess
  TrajectoryCheck check;           ///< dense check against the request's halfspaces
  bool goal_clamped = false;       ///< the goal lay outside the halfspaces and was projected in
  double solve_time_s = 0.0;       ///< wall time inside the solver
  double evaluation_time_s = 0.0;  ///< of which inside cost and gradient evaluations
};

/// The MINCO back end: minimises TrajectoryCost from a warm start or from a straight line
/// (durations from distance / v_max) with L-BFGS. Never throws in Solve(); bad input is a
/// status. The goal should lie inside the halfspaces; if it does not, it is first projected
/// into their intersection shrunk by margin_m (Dykstra's alternating projections).
class TrajectoryOptimizer {
 public:
  /// Throws std::invalid_argument on an invalid config (non-positive limits, weights < 0,
  /// kappa < 1, M out of range, ...).
  explicit TrajectoryOptimizer(const TrajectoryOptimizerConfig& config = {});

  const TrajectoryOptimizerConfig& config() const { return config_; }

  OptimizerResult Solve(const TrajectoryRequest& request,
                        const TrajectoryWarmStart* warm_start = nullptr);

 private:
  bool ClampGoal(TrajectoryRequest* request);

  TrajectoryOptimizerConfig config_;
  TrajectoryCost cost_;
  TrajectoryRequest request_;  // working copy, reused to avoid reallocation
  std::vector<Eigen::Vector3d> dykstra_increments_;
  std::vector<double> x_;
};

}  // namespace sprr::planner
