#pragma once
// Hybrid-A* front end over double-integrator motion primitives (paper section IV-A, eq. 14;
// DESIGN.md section 6). It finds a dynamically feasible, collision-free path from the
// drone's (p, v) to a goal at rest; the MINCO back end uses it as a warm start.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/perception/voxel_map.h"

namespace sprr::planner {

/// Parameters of the search. Validate() (called by the HybridAStar constructor) throws
/// std::invalid_argument naming the field and its value when one is out of range.
struct HybridAStarConfig {
  /// Per-axis acceleration bound of the inputs, m/s^2, > 0 (DESIGN.md s.1).
  double a_max_mps2 = 2.0;
  /// Speed bound |v| <= v_max along every primitive and the goal shot, m/s, > 0.
  double v_max_mps = 1.0;
  /// r: each axis takes the inputs {-a_max, -(r-1)/r a_max, ..., a_max}, 2r + 1 of them, so
  /// (2r + 1)^3 primitives per node. 1..4. With r = 2 (125 primitives) and tau = 0.3 s a step
  /// changes the velocity by 0, 0.3 or 0.6 m/s per axis, so v_max = 1 m/s is reached in two
  /// steps and a primitive is at most 0.3 m long (about one closed-set cell). Measured on
  /// 5 m searches among pillars and a wall detour: r = 1 (jumps of 0.6 m/s only) was faster
  /// at the median but had a 1.5x p99 and needed 2.5x the expansions and a 45 % slower path
  /// around the wall; tau = 0.4-0.5 s had a 1.5-2x p99 and 2.5x the wall expansions; r = 1
  /// with tau = 0.5 s could not leave a start moving at 0.2 m/s (velocities 0.2 + k m/s).
  int accel_steps_per_side = 2;
  /// tau: duration of a primitive, s, in (0, 5]. See accel_steps_per_side.
  double tau_s = 0.3;
  /// rho: weight of time in the cost J = int ||u||^2 dt + rho T (eq. 14), (m/s^2)^2, > 0.
  double rho = 1.0;
  /// f = g + w h; w = 1 is plain A*, w > 1 trades optimality (by at most a factor w) for
  /// fewer expansions. >= 1.
  double heuristic_weight = 3.0;
  /// Size of a closed-set cell in position, m, > 0. Two states in the same (p, v) cell are
  /// the same search node.
  double position_cell_m = 0.2;
  /// Size of a closed-set cell in velocity, m/s, > 0, and v_max / velocity_cell <= 14.
  /// The default v_max splits each axis into [-v_max, 0) and [0, v_max): nodes are told
  /// apart by the direction of motion per axis. Finer cells (0.5, 0.3) multiply the states a
  /// search fills behind an obstacle (the heuristic does not see obstacles) and made the
  /// cluttered-map p99 3-5x longer.
  double velocity_cell_mps = 1.0;
  /// Node budget: the pool, the hash table and the open heap are sized from it once, at
  /// construction. 1 .. 10'000'000.
  int max_nodes = 50000;
  /// The analytic goal shot is tried from nodes this close to the goal, m, >= 0. 5 m covers a
  /// local search from its start node, where an unobstructed shot ends it at once (p50 of a
  /// 5 m search 0.08 ms against 0.6 ms with 3 m); shots from farther are slower (their T is
  /// stretched to meet v_max): paths took 10.3 s on average against 8.5 s with 3 m.
  double goal_shot_distance_m = 5.0;
  /// Curves are checked as chords between samples so close in time that the curve deviates
  /// from its chord by at most this (|a| dt^2 / 8), m, > 0. The path's clearance to the
  /// points is > r_s - max_chord_deviation_m.
  double max_chord_deviation_m = 1e-3;

  void Validate() const;
};

enum class HybridAStarStatus : std::uint8_t {
  kSuccess,           ///< path found, ends at the goal at rest
  kNoPath,            ///< the open set ran empty: the goal is unreachable (e.g. enclosed)
  kStartInCollision,  ///< start outside the map box, in an occupied voxel or outside the corridor
  kGoalInCollision,   ///< goal outside the map box, in an occupied voxel or outside the corridor
  kBudgetExhausted,   ///< max_nodes nodes were created without reaching the goal
  kInvalidInput,      ///< non-finite input, null result, or a map too large for the cell keys
};

const char* ToString(HybridAStarStatus status);

/// A knot of the path: the state at time t_s (from the start of the path).
struct PathState {
  double t_s = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
};

/// One piece of the path, a cubic p(s) = p0 + v0 s + a0 s^2 / 2 + jerk s^3 / 6 for
/// s = t - t0 in [0, duration]. Motion primitives have jerk = 0; the goal shot has the
/// linear input u(s) = a0 + jerk s of the minimum effort-time solution.
struct PathSegment {
  double t0_s = 0.0;
  double duration_s = 0.0;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d v0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d a0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d jerk = Eigen::Vector3d::Zero();

  Eigen::Vector3d Position(double s) const;
  Eigen::Vector3d Velocity(double s) const;
  Eigen::Vector3d Acceleration(double s) const;
};

/// The found path: pieces and knots (states.size() == segments.size() + 1 when not empty).
struct HybridAStarPath {
  std::vector<PathSegment> segments;
  std::vector<PathState> states;

  bool empty() const { return states.empty(); }
  double Duration() const { return states.empty() ? 0.0 : states.back().t_s; }
  /// The state at t_s, clamped to [0, Duration()]. The path must not be empty.
  PathState Sample(double t_s) const;
  /// Replaces *out by the positions at 0, dt, 2 dt, ... and at Duration() (always included,
  /// also for an empty-duration path). dt_s must be > 0; does nothing for an empty path.
  /// Reuses out's storage.
  void SamplePositions(double dt_s, std::vector<Eigen::Vector3d>* out) const;
  void Clear() {
    segments.clear();
    states.clear();
  }
};

struct HybridAStarResult {
  HybridAStarStatus status = HybridAStarStatus::kInvalidInput;
  HybridAStarPath path;
  /// Cost of the path, sum of (||u||^2 + rho) tau over primitives plus the goal shot's J(T).
  double cost_total = 0.0;
  /// h at the start, J*(T_h) from (p0, v0) to (goal, 0): a lower bound of cost_total.
  double heuristic_start = 0.0;
  int nodes_expanded = 0;
  int nodes_created = 0;
  int goal_shots_tried = 0;
};

/// Hybrid-A* search (paper IV-A).
///
/// Nodes hold a continuous state (p, v). Expanding a node applies every input u of the
/// per-axis grid for tau seconds: p' = p + v tau + u tau^2 / 2, v' = v + u tau, at edge cost
/// (||u||^2 + rho) tau. A child is kept if |v'| <= v_max (|v|^2 is convex along a
/// constant-input primitive, so the end speed bounds the whole primitive when the start
/// speed does), it stays inside every corridor halfspace (exact maximum of the quadratic
/// n^T p(t)), and its curve is free in the voxel map (chords between samples checked by
/// exact voxel traversal). Nodes are identified by their (p, v) cell in a hash table; a
/// child landing in the cell of an open node with a lower g replaces its state.
/// Nodes within goal_shot_distance_m of the goal try the goal shot: the minimum
/// effort-time cubic of the heuristic, with T = T_h and, if that fails, with T stretched by
/// 1.5, 2 and 3 (slower, gentler, and from a moving state another way), checked for speed
/// (exact maxima), per-axis acceleration (linear in t, so checked at the ends), corridor
/// (exact maxima) and collisions. The search ends when a shot succeeds, so every path ends exactly
/// at the goal at rest, and cost_total >= heuristic_start always holds.
///
/// Heuristic (Pontryagin). Per axis, minimise int_0^T u^2 dt subject to p'' = u with
/// p(0) = p0, v(0) = v0, p(T) = p1, v(T) = v1. H = u^2 + l1 v + l2 u; l1' = -dH/dp = 0 and
/// l2' = -dH/dv = -l1, so l2 is linear in t and u = -l2 / 2 = alpha t + beta. With
/// dp = p1 - p0 - v0 T and dv = v1 - v0 the boundary conditions
///   alpha T^2 / 2 + beta T = dv,  alpha T^3 / 6 + beta T^2 / 2 = dp
/// give alpha = (6 dv T - 12 dp) / T^3, beta = (6 dp - 2 dv T) / T^2 and
///   J*(T) = sum_axes (alpha^2 T^3 / 3 + alpha beta T^2 + beta^2 T) + rho T
///         = A / T^3 - B / T^2 + C / T + rho T,
/// A = 12 |D|^2, B = 12 D^T (v0 + v1), C = 4 (|v0|^2 + v0^T v1 + |v1|^2), D = p1 - p0.
/// dJ*/dT = 0 (equivalently H(T) = 0 for free final time) is the quartic
///   rho T^4 - C T^2 + 2 B T - 3 A = 0.
/// It is solved robustly: the critical points of the quartic are the roots of the depressed
/// cubic T^3 - C / (2 rho) T + B / (2 rho) (closed form), they split [0, T_bound] (Fujiwara's
/// bound on the quartic's roots) into monotone intervals, and each sign change is refined by
/// Newton steps safeguarded by bisection to full precision (A > 0 gives f(0) < 0, so a
/// positive root always exists). T_h is the positive root with the smallest J*; h = J*(T_h).
/// With A = C = 0 (at the goal, at rest) h = 0 and T_h = 0.
///
/// Search() does not throw and, once a result object has held a path as long as the new
/// one, does not allocate: the node pool, hash table (open addressing, cleared in O(1) by a
/// search stamp) and indexed heap are allocated at construction, and the result's vectors
/// keep their capacity (a fresh result may grow them, the only place std::bad_alloc could
/// come from). Not thread-safe: one instance per thread.
class HybridAStar {
 public:
  /// Throws std::invalid_argument if config.Validate() does.
  explicit HybridAStar(const HybridAStarConfig& config);

  const HybridAStarConfig& config() const { return config_; }

  /// Searches from (start_p, start_v) to (goal_p, 0) in map, staying inside every halfspace
  /// of corridor (empty: no extra constraint; e.g. the drone's own SPRR). Fills *result and
  /// returns result->status. A start speed above v_max is accepted; every child must then
  /// meet the limit.
  HybridAStarStatus Search(const perception::VoxelMap& map, const Eigen::Vector3d& start_p,
                           const Eigen::Vector3d& start_v, const Eigen::Vector3d& goal_p,
                           const std::vector<Halfspace>& corridor, HybridAStarResult* result);
  HybridAStarStatus Search(const perception::VoxelMap& map, const Eigen::Vector3d& start_p,
                           const Eigen::Vector3d& start_v, const Eigen::Vector3d& goal_p,
                           HybridAStarResult* result);

  /// The input u(t) = alpha t + beta (per axis) of the minimum-effort solution for a fixed T.
  struct EffortPolynomial {
    Eigen::Vector3d alpha = Eigen::Vector3d::Zero();
    Eigen::Vector3d beta = Eigen::Vector3d::Zero();
  };
  /// alpha, beta of the fixed-T minimum-effort input from (p0, v0) to (p1, v1); T > 0.
  static EffortPolynomial OptimalInput(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                                       const Eigen::Vector3d& p1, const Eigen::Vector3d& v1,
                                       double T_s);
  /// J*(T) = min effort for the fixed T plus rho T; T > 0.
  static double EffortTimeCost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                               const Eigen::Vector3d& p1, const Eigen::Vector3d& v1, double rho,
                               double T_s);
  /// min_T J*(T) = J*(T_h); writes T_h to *T_opt_s when not null. rho > 0.
  static double MinimumEffortTimeCost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                                      const Eigen::Vector3d& p1, const Eigen::Vector3d& v1,
                                      double rho, double* T_opt_s);

 private:
  struct Node {
    Eigen::Vector3d p;
    Eigen::Vector3d v;
    double g;
    double f;
    double T_h_s;  // time of the heuristic's optimum, reused by the goal shot
    std::uint64_t key;
    int parent;
    int input;     // primitive index from the parent, -1 for the start
    int heap_pos;  // -1 when not in the open heap
    bool closed;
  };
  struct HashEntry {
    std::uint64_t key;
    int node;
    std::uint32_t stamp;  // entry valid iff stamp == stamp_
  };
  struct Primitive {
    Eigen::Vector3d u;
    double cost;
  };

  std::uint64_t Key(const Eigen::Vector3d& p, const Eigen::Vector3d& v) const;
  int Find(std::uint64_t key) const;
  void Insert(std::uint64_t key, int node);
  void HeapPush(int node);
  int HeapPop();
  void HeapSiftUp(int pos);
  void HeapSiftDown(int pos);
  bool HeapLess(int a, int b) const;

  // Checks one cubic piece (jerk may be zero) against speed, acceleration, corridor, map.
  bool SegmentFeasible(const PathSegment& segment, bool check_accel) const;
  // Tries the goal shot from node; on success fills *shot and *shot_cost.
  bool TryGoalShot(const Node& node, PathSegment* shot, double* shot_cost) const;
  void BuildPath(int last, const PathSegment& shot, HybridAStarResult* result) const;

  HybridAStarConfig config_;
  double inv_position_cell_ = 1.0;
  double inv_velocity_cell_ = 1.0;
  std::vector<Primitive> primitives_;
  std::vector<Node> nodes_;
  std::vector<HashEntry> table_;
  std::uint64_t table_mask_ = 0;
  std::uint32_t stamp_ = 0;
  std::vector<int> heap_;
  int heap_size_ = 0;
  int num_nodes_ = 0;
  // Per-search inputs, valid only inside Search().
  const perception::VoxelMap* map_ = nullptr;
  const std::vector<Halfspace>* corridor_ = nullptr;
  Eigen::Vector3d goal_p_ = Eigen::Vector3d::Zero();
};

}  // namespace sprr::planner
