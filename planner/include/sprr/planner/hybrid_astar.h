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
  /// Use the obstacle-aware term of the heuristic (GoalDistanceField; see HybridAStar). Off,
  /// h is Pontryagin's alone, which does not see obstacles.
  bool obstacle_aware_heuristic = true;
  /// The field is started at this expansion (>= 1); a search that ends sooner never builds
  /// it. Most searches end within a few expansions (median 5 on the bench), and starting the
  /// field with the first children put 0.1-0.6 ms on them.
  int distance_field_after_expansions = 16;
  /// Factor k on the obstacle-aware term, >= 1. Its 1-D cost ignores the turns a detour
  /// needs, so it underestimates most there. On the bench k = 1.3 cut the p99 of expansions
  /// from 536 (k = 1) to 328 at the same mean path cost; 1.5 and 2 were no better (512, 350)
  /// and gave costlier paths.
  double distance_field_weight = 1.3;
  /// Side of a cell of the distance field, in voxels of the searched map, 1..8. 3 (0.3 m cells
  /// on the 0.1 m default map) settles 3.4x fewer cells than 2 for similar guidance.
  int distance_field_voxels_per_cell = 3;
  /// Cells per axis of the cubic window of the field, 8..256, allocated at construction
  /// (21 bytes a cell: 1.8 MB for 44). 44 cells of 0.3 m leave >= 3.8 m around a 5.5 m search
  /// in x and y; a search whose start and goal do not fit in one window runs without the field.
  int distance_field_window_cells = 44;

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
  /// Goal shots tried (a node within goal_shot_distance_m, one or more time scales).
  int goal_shots_tried = 0;
  /// Cells of the distance field settled (0 when the search ended before it was started).
  int field_cells_settled = 0;
};

/// Lengths of free paths to a goal: grid distances over a window of a voxel map, computed
/// lazily during a search (HybridAStar's obstacle-aware heuristic).
///
/// Grid. Cells are cubes of c = voxels_per_cell voxels of the map (s = c * resolution m); a
/// cell is passable iff any of its voxels is free, so every free path runs through passable
/// cells. The window is W^3 cells (fewer where the map is smaller), centred between start and
/// goal and moved inside the map; outside it nothing is known.
///
/// Distances. D(x) is the 26-connected grid distance (steps of 1, sqrt 2, sqrt 3 cells) from
/// the goal's cell to x's cell through passable cells of the window. It is computed by A*
/// backwards from the goal towards the start's cell, with the obstacle-free grid distance to
/// the start's cell as its heuristic (consistent, so a settled cell's D is exact), and resumed
/// when a cell not yet settled is asked for ("reverse resumable A*", D. Silver, Cooperative
/// Pathfinding, AIIDE 2005). The first query settles the start's cell (the cells of the
/// shortest grid path and few more in the open); later queries settle at most a small budget
/// more and, if their cell is still open, take the bound max(D_free(x), f_min - h(x)), f_min
/// the smallest priority in the open set (every unsettled cell has D + h >= f_min).
///
/// GridDistanceM(x) = s D(x) estimates the length of the shortest free path from x: in open
/// space it exceeds the euclidean length by at most kappa = |(1, sqrt 2 - 1, sqrt 3 -
/// sqrt 2)| = 1.128 (worst direction) plus the offsets of the two points in their cells, so
///   LowerBoundM(x) = max(0, s D(x) / kappa - sqrt(3) s)
/// bounds it from below in open space and, around obstacles, up to corner effects of at most a
/// few cells. Both are 0 where nothing is known: outside the window, in a cell cut off from
/// the goal inside the window, before Reset().
///
/// Memory: 21 bytes per window cell, allocated at construction; Reset() and the queries never
/// allocate. Deterministic. Not thread-safe.
class GoalDistanceField {
 public:
  /// Throws std::invalid_argument unless 1 <= voxels_per_cell <= 8 and 8 <= window_cells <= 256.
  GoalDistanceField(int voxels_per_cell, int window_cells);

  /// Starts a field for a search from start to goal in map (map must outlive the queries).
  /// Cheap: the cells are only touched by queries. Returns false, and the field then knows
  /// nothing, when start and goal are not finite, outside the map box, or farther apart than one
  /// window.
  bool Reset(const perception::VoxelMap& map, const Eigen::Vector3d& start,
             const Eigen::Vector3d& goal);
  /// s D(p), m (see the class comment); p must be finite. Settles cells as needed.
  double GridDistanceM(const Eigen::Vector3d& p);
  /// max(0, s D(p) / kappa - sqrt(3) s), m; p must be finite.
  double LowerBoundM(const Eigen::Vector3d& p) {
    return LowerBoundFromGridM(GridDistanceM(p), cell_m_);
  }
  /// The lower bound from a grid distance grid_m of cells of side cell_m.
  static double LowerBoundFromGridM(double grid_m, double cell_m);
  /// Cells settled since Reset().
  int cells_settled() const { return cells_settled_; }
  /// Side of a cell, m, for the map of the last successful Reset().
  double cell_m() const { return cell_m_; }

 private:
  enum State : std::uint8_t { kBlocked, kUnreached, kOpen, kSettled };
  int Local(const Eigen::Vector3i& cell) const {
    return (cell.z() * dims_.y() + cell.y()) * dims_.x() + cell.x();
  }
  // Makes a cell of this field known (passability, unreached) if it was not.
  void Touch(int index, const Eigen::Vector3i& cell);
  // Settles cells until target is settled, the open set is empty or budget cells are settled.
  void SettleUntil(int target, int budget);
  void HeapPush(int index);
  int HeapPop();
  void HeapSiftUp(int pos);
  void HeapSiftDown(int pos);

  int voxels_per_cell_;
  int window_cells_;
  const perception::VoxelMap* map_ = nullptr;
  bool active_ = false;
  double cell_m_ = 0.0;
  Eigen::Vector3i origin_ = Eigen::Vector3i::Zero();      // window's first cell, in map cells
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();        // window's cells per axis
  Eigen::Vector3i start_cell_ = Eigen::Vector3i::Zero();  // window coordinates
  Eigen::Vector3i goal_cell_ = Eigen::Vector3i::Zero();
  std::uint32_t stamp_ = 0;
  int cells_settled_ = 0;
  std::vector<std::uint32_t> stamps_;  // a cell's fields are valid iff its stamp == stamp_
  std::vector<float> distance_;        // D, cells
  std::vector<float> priority_;        // D + euclidean distance to the start cell, cells
  std::vector<int> heap_pos_;          // position in heap_ while kOpen
  std::vector<std::uint8_t> state_;
  std::vector<int> heap_;
  int heap_size_ = 0;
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
/// Obstacle-aware heuristic. J*(T_h) does not see obstacles: behind a wall the search used to
/// fill the (p, v) cells in front of it before going around (bench: p99 34 ms and 2,473
/// expansions against a median of 0.15 ms and 5). With obstacle_aware_heuristic, from the
/// distance_field_after_expansions-th expansion on (the open nodes are then ranked anew),
///   h(p, v) = max(J*(T_h), k J1(G(p) - s / 2, |v|)),
/// G(p) the GoalDistanceField's grid distance from p to the goal (s its cell), J1(L, u) the
/// same minimum effort-time cost in one dimension from (0, u) to (L, 0) (the path's length
/// taken as a straight line, at the most helpful speed) and k = distance_field_weight. In the
/// open J1 <= J*(T_h) up to the grid's error and the search is as before; behind an obstacle
/// G grows with the detour and the search goes around at once. With k = 1, J1 of a true lower
/// bound of the length would be a lower bound of the cost (the tangential input is at most
/// |u|); G and k > 1 make it an estimate, like heuristic_weight. The field's lower bound
/// L(p) prunes goal shots: a shot of duration T is at most v_max T long, so none with
/// v_max T < L(p) is tried.
/// Measured on the bench and not kept: building the field with the first children (0.1-0.6
/// ms more at the median, which ends within a few expansions); a settle budget of 0 (p99 of
/// expansions 1,584 against about 330); a cell passable only if its centre voxel (or most of
/// it) is free (same expansions, higher p99 time); the speed-free closed form J1(L, 0) =
/// (4/3) sqrt(6) rho^(3/4) sqrt(L) (p99 of expansions 926 and 792 against 243 and 328 at
/// k = 1.15 and 1.3); the time term rho L / v_max alone (below J*(T_h) for 5 m goals, so
/// almost no effect); the conservative L(p) in place of G(p) - s / 2 in J1 (on one
/// wall detour 2,692 expansions against 251).
///
/// Search() does not throw and, once a result object has held a path as long as the new
/// one, does not allocate: the node pool, hash table (open addressing, cleared in O(1) by a
/// search stamp), indexed heap and distance field are allocated at construction, and the result's
/// vectors keep their capacity (a fresh result may grow them, the only place std::bad_alloc could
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
    double T_h_s;    // time of the heuristic's optimum, reused by the goal shot
    double lower_m;  // GoalDistanceField's lower bound at p, m (0: unknown)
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
  // The obstacle-aware term of h for a node at speed |v| at grid distance grid_m from the goal.
  double FieldHeuristic(const Eigen::Vector3d& v, double grid_m) const;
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
  GoalDistanceField field_;
  // Per-search inputs, valid only inside Search().
  const perception::VoxelMap* map_ = nullptr;
  const std::vector<Halfspace>* corridor_ = nullptr;
  Eigen::Vector3d goal_p_ = Eigen::Vector3d::Zero();
};

}  // namespace sprr::planner
