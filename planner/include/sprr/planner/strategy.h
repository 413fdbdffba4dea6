#pragma once
// Where each drone heads: the SPRR capture law (paper eq. 10-13), the evader policies of
// paper Exp1 (GP, MCP, PFP) and the two baseline pursuer methods of paper Exp2 (BVC-G,
// B-ECBVC), as DESIGN.md section 5 reads them. Every function returns a goal point; the
// caller moves toward it inside the drone's own region (kinematically, or through the
// trajectory planner). None of them throws or allocates.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sprr/perception/voxel_map.h"
#include "sprr/planner/sprr.h"

namespace sprr::planner {

enum class PursuerMethod : std::uint8_t { kSprr, kBvcG, kBEcbvc };
enum class EvaderPolicy : std::uint8_t {
  kGreedy,          ///< GP, paper Exp1
  kMoveToCentroid,  ///< MCP, paper Exp1
  kPotentialField,  ///< PFP, paper Exp1
  kLookahead,       ///< ours: predicts the pursuers, keeps the largest predicted distance
  kCover,           ///< ours: kLookahead that also hides behind obstacles and shuns corners
};

const char* ToString(PursuerMethod method);
const char* ToString(EvaderPolicy policy);
/// Parses "sprr", "bvc-g", "b-ecbvc" / "gp", "mcp", "pfp", "lookahead", "cover"
/// (case-insensitive); false if unknown.
bool Parse(const std::string& text, PursuerMethod* out);
bool Parse(const std::string& text, EvaderPolicy* out);

/// Why a goal was chosen; for logs, tests and plots.
enum class GoalKind : std::uint8_t {
  kSharedFace,       ///< SPRR: centroid of the face shared with the evader's region (eq. 13)
  kChaseEvader,      ///< no shared face: head for the evader itself
  kStrike,           ///< endgame: the nearest pursuer heads for the evader
  kMakeRoom,         ///< endgame: another close pursuer holds clear of the striker's way
  kClosestToEvader,  ///< BVC-G: point of the own region closest to the evader
  kEncircleSlot,     ///< B-ECBVC: slot on the sphere around the evader, projected
  kEvasion,          ///< an evader policy's goal
  kHold,             ///< nothing to do (no usable input): stay where you are
};

struct Goal {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  GoalKind kind = GoalKind::kHold;
  /// What the method aims at before it projects onto the drone's own cell: the evader for
  /// BVC-G, the slot for B-ECBVC; equal to point for the others. A route around obstacles
  /// (route.h) leads to the aim, and its visible point is then projected the same way.
  Eigen::Vector3d aim = Eigen::Vector3d::Zero();
  bool projected = false;  ///< point is the projection of aim onto the own cell
};

/// The face of the evader's region on its bisector with pursuer `pursuer_id`.
struct SharedFace {
  bool exists = false;
  double area_m2 = 0.0;                                ///< A_i
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< C_si
};

SharedFace FindSharedFace(const Region& evader_region, int pursuer_id);

/// dV_e/dx_i = A_i (x_i - C_si) / ||x_i - x_e|| (DESIGN.md s.4, the 3-D reading of eq. 12);
/// zero when pursuer i shares no face with the evader.
Eigen::Vector3d VolumeGradient(const SharedFace& face, const Eigen::Vector3d& x_i,
                               const Eigen::Vector3d& x_e);

struct PursuitParams {
  double encircle_radius_m = 2.0;  ///< B-ECBVC: radius R of the encirclement sphere
  /// The endgame (EndgameGoal): pursuers within closing_radius_m of the evader take part (0
  /// turns it off); the striker aims to come within strike_m of it, and no holder's buffered
  /// cell may stand in its way: pursuers keep gap_m = 2 r_plan apart. DroneConfigFor sets
  /// them from the planning radius (EndgameParams).
  double closing_radius_m = 0.0;
  double strike_m = 0.38;
  double gap_m = 0.72;
  /// SPRR's pressing (SprrPursuerGoal): within this of the evader (m) ...
  double press_radius_m = 3.0;
  /// ... the goal moves this share of the way from C_si to the evader (0 is eq. 13 alone).
  double press_share = 0.5;
};

/// Everything a pursuer's method looks at. Positions in the world frame, m.
struct PursuerView {
  int self_id = 0;
  Eigen::Vector3d self = Eigen::Vector3d::Zero();
  Box world = Box::DefaultWorld();  ///< Q: B-ECBVC counts its walls in the encirclement
  const Region* own = nullptr;            ///< the pursuer's own (buffered) SPRR
  const Region* evader_region = nullptr;  ///< the evader's SPRR as this pursuer computes it
  Eigen::Vector3d evader = Eigen::Vector3d::Zero();
  /// All pursuers (self included), ordered by id: B-ECBVC assigns slots over the team.
  const std::vector<AgentPosition>* team = nullptr;
};

/// Eq. 13: head for C_si; when no face is shared, head for the evader (DESIGN.md s.4). The goal
/// is not clipped: the trajectory layer keeps the drone in its region.
///
/// Pressing (ours, not the paper's): within params.press_radius_m of the evader the goal is
///   C_si + s (x_e - C_si),      s = params.press_share,
/// part of the way from the face centroid to the evader. Eq. 13 alone shrinks the evader's
/// region, and an evader that plans slides along the faces of a ring that only shrinks it
/// (full fidelity, 4 pursuers, 10 starts: look-ahead evaders caught in 57 and 49 s on
/// average, uncaught counted at t_limit); pressing halfway took that to 39 and 30 s, while
/// against MCP, which sits at its region's centroid, it cost 28 -> 37 s (README, "Evaders
/// that plan").
Goal SprrPursuerGoal(const PursuerView& view, const PursuitParams& params = {});

/// Whether four pursuers closing evenly can capture: pursuers whose buffered cells keep them
/// 2 r_plan_m apart come no nearer to a point than the circumradius of a regular tetrahedron
/// of that edge, 0.612 x 2 r_plan. Where this is false the endgame is needed.
bool EvenRingCaptures(double r_plan_m, double r_capture_m);

/// Where a holder stands in the endgame (ours). With the striker's bearing from the evader u_s
/// and the holder's u_h at angle theta, a striker at distance r on u_s and a holder at R on
/// u_h are sqrt(r^2 + R^2 - 2 r R cos(theta)) apart; the holder keeps its buffered cell out of
/// the striker's way to r = strike_m when that is at least gap_m = 2 r_plan:
///   R(theta) = r cos(theta) + sqrt(gap^2 - r^2 sin(theta)^2).
/// R is 0.50 m at the tetrahedron's 109.5 degrees (r_plan = 0.36 m, r = 0.38 m), 0.61 m at 90
/// degrees and 0.34 m opposite the striker: holders on the far side close in as far as they
/// can, and that is where the evader flees. It depends only on the two bearings, so the rule
/// holds for any team size.
double EndgameHoldDistance(double cos_theta, double strike_m, double gap_m);

/// The endgame's parameters for a planning radius: strike to kStrikeShare r_c, starting once a
/// pursuer is within R(109.5 degrees), the hold distance of an even four-ring (0.50 m at
/// r_plan = 0.36 m). closing_radius_m is 0 (off) where four pursuers closing evenly capture
/// anyway (EvenRingCaptures).
PursuitParams EndgameParams(double r_plan_m, double r_capture_m, PursuitParams base = {});
inline constexpr double kStrikeShare = 0.95;

/// The endgame (ours, not the paper's; applied on top of every method by PursuerGoal, so
/// that methods differ only in how they bring pursuers there). An evenly closed ring can hold
/// the evader just outside r_c for the rest of the mission (EvenRingCaptures), so once the
/// pursuer nearest to the evader (ties to the lower id) is within params.closing_radius_m of
/// it, that striker heads for the evader itself (kStrike), and every other pursuer nearer
/// than max(closing_radius_m, R(theta)) + 0.1 m stands on its bearing at R(theta) =
/// EndgameHoldDistance (kMakeRoom): clear of the striker's way, and still in the rule where
/// it stands. Returns false (and leaves *out alone) when the rule does not apply.
bool EndgameGoal(const PursuerView& view, const PursuitParams& params, Goal* out);

/// BVC-G (our reading of Wang et al. 2023, paper ref. [13]): the point of the pursuer's own
/// buffered cell with obstacle halfspaces that is closest to the evader.
Goal BvcGreedyGoal(const PursuerView& view);

/// B-ECBVC (our reading of Tian et al. 2021, paper ref. [12]): encircle, then capture. While the
/// evader is not enclosed, each pursuer heads for its slot on a sphere around the evader of
/// radius R, or of its own distance to the evader when that is smaller, so that encircling
/// never backs a pursuer off (slots spread by a Fibonacci lattice, assigned to pursuers by
/// bearing, greedily on the smallest angle first, ties by id); once it is enclosed, every pursuer heads for the
/// evader. Every goal is projected onto the pursuer's own buffered cell. The method was
/// published in the plane, where the walls of the arena take part in the encirclement; our 3-D
/// reading keeps that: the evader is enclosed when it lies inside the convex hull of the
/// pursuers together with its own projections onto the walls of Q nearer than R (a wall
/// blocks every escape through it). Counting only the pursuers, four of them in a 5 m tall box
/// almost never hold the evader inside their tetrahedron, and the method then never captures.
Goal BEcbvcGoal(const PursuerView& view, const PursuitParams& params);

/// The method's goal, or the endgame's where it applies (EndgameGoal).
Goal PursuerGoal(PursuerMethod method, const PursuerView& view, const PursuitParams& params);

/// True if p lies strictly inside the convex hull of points (false for a flat or tiny hull).
bool InsideConvexHull(const std::vector<AgentPosition>& points, const Eigen::Vector3d& p);

struct EvasionParams {
  double v_max_mps = 1.0;
  double lookahead_s = 1.0;        ///< GP and PFP turn a direction into a goal this far ahead
  double pfp_pursuer_gain = 1.0;   ///< k_e
  double pfp_obstacle_gain = 0.3;  ///< k_o
  double pfp_wall_gain = 0.3;      ///< k_w
  double pfp_range_m = 2.0;        ///< walls and obstacle points farther than this are ignored
  /// Look-ahead policies (LookaheadEvaderGoal, CoverEvaderGoal).
  double predict_horizon_s = 3.0;   ///< how far ahead the pursuers are predicted
  int predict_steps = 6;            ///< instants sampled over the horizon
  int escape_directions = 64;       ///< candidate escape directions (Fibonacci lattice)
  /// Each pursuer may close up to this share of v_max t beyond its extrapolated motion: it may
  /// turn toward the evader at any moment.
  double pursuer_turn_share = 0.5;
  double keep_heading_bonus_m = 0.05;  ///< tie-breaker for the current heading (no dithering)
  /// kCover: a pursuer whose straight line to the evader's predicted point crosses an obstacle
  /// counts as this much farther (it must fly around).
  double cover_occlusion_factor = 1.5;
  double cover_room_m = 1.5;        ///< kCover: escape room wanted around the end point
  double cover_room_weight = 0.5;   ///< kCover: score lost per metre of room missing
};

/// Everything the evader's policy looks at.
struct EvaderView {
  Eigen::Vector3d self = Eigen::Vector3d::Zero();
  Eigen::Vector3d self_velocity = Eigen::Vector3d::Zero();  ///< look-ahead policies' heading
  const Region* own = nullptr;  ///< the evader's SPRR
  const std::vector<AgentPosition>* pursuers = nullptr;
  Box world = Box::DefaultWorld();
  /// kCover: the occupancy grid it checks lines of sight on; without it nothing is occluded.
  const perception::VoxelMap* voxels = nullptr;
};

/// GP: away from the nearest pursuer, (x_e - x_n) / ||x_e - x_n||.
Goal GreedyEvaderGoal(const EvaderView& view, const EvasionParams& params);
/// MCP: the centroid of the evader's own SPRR.
Goal CentroidEvaderGoal(const EvaderView& view);
/// PFP (after Fang et al. 2022, paper ref. [19]; the paper's printed formula is garbled). The
/// direction is the normalised sum
///   F = sum_i k_e (x_e - x_i) / ||x_e - x_i||^2                       (pursuers)
///     + sum_w k_w n_w / d_w              for walls of Q with d_w < range  (n_w inward)
///     + sum_k k_o (x_e - o_k) / ||x_e - o_k||^2   for o_k < range away
/// where o_k are the support points of the evader's obstacle halfspaces (Alg. 1): one point per
/// obstacle direction, so a dense cloud does not outweigh the pursuers by its point count.
Goal PotentialFieldEvaderGoal(const EvaderView& view, const EvasionParams& params);

/// Look-ahead evasion (ours; an evader that plans, to test the pursuit beyond the paper's
/// scripted policies). Candidate escapes are the own region's points nearest to
/// x_e + v_max H u for `escape_directions` unit vectors u spread evenly on the sphere, and
/// staying put. The evader flies to a candidate g in a straight line at v_max,
///   x(t) = x_e + (g - x_e) min(1, v_max t / ||g - x_e||),
/// and each pursuer i is extrapolated from its reported velocity (capped at v_max),
///   p_i(t) = x_i + v_i t,
/// with the pessimism that it may turn toward the evader at any moment: the predicted gap is
///   d_i(t) = ||x(t) - p_i(t)|| - s v_max t            (s = pursuer_turn_share).
/// The score of g is min over i and over `predict_steps` instants t in (0, H] of d_i(t), plus
/// keep_heading_bonus_m times the cosine between g - x_e and the evader's velocity; the
/// policy picks the best score (ties to the earlier candidate). The candidates lie in the
/// region, so every goal is a safe straight flight. O(directions x steps x pursuers).
Goal LookaheadEvaderGoal(const EvaderView& view, const EvasionParams& params);
/// kLookahead plus the map: the distance ||x(t) - p_i(t)|| is multiplied by
/// cover_occlusion_factor (before s v_max t is taken off) while the straight line from pursuer
/// i's position to x(t) crosses an occupied voxel of view.voxels (the pursuer must fly around
/// the obstacle), and the score loses cover_room_weight per metre by
/// which the clearance of g from Q's walls and the region's obstacle support points falls
/// short of cover_room_m (a cornered evader is a caught evader).
Goal CoverEvaderGoal(const EvaderView& view, const EvasionParams& params);

Goal EvaderGoal(EvaderPolicy policy, const EvaderView& view, const EvasionParams& params);

}  // namespace sprr::planner
