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

#include "sprr/planner/sprr.h"

namespace sprr::planner {

enum class PursuerMethod : std::uint8_t { kSprr, kBvcG, kBEcbvc };
enum class EvaderPolicy : std::uint8_t { kGreedy, kMoveToCentroid, kPotentialField };

const char* ToString(PursuerMethod method);
const char* ToString(EvaderPolicy policy);
/// Parses "sprr", "bvc-g", "b-ecbvc" / "gp", "mcp", "pfp" (case-insensitive); false if unknown.
bool Parse(const std::string& text, PursuerMethod* out);
bool Parse(const std::string& text, EvaderPolicy* out);

/// Why a goal was chosen; for logs, tests and plots.
enum class GoalKind : std::uint8_t {
  kSharedFace,       ///< SPRR: centroid of the face shared with the evader's region (eq. 13)
  kChaseEvader,      ///< no shared face: head for the evader itself
  kStrike,           ///< SPRR closing rule: the nearest pursuer heads for the evader
  kMakeRoom,         ///< SPRR closing rule: another close pursuer backs off to closing_radius_m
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
  /// SPRR's closing rule (0 turns it off): see SprrPursuerGoal. The default suits r_c = 0.4 m
  /// and planning radii up to 0.36 m.
  double closing_radius_m = 0.5;
};

/// Everything a pursuer's method looks at. Positions in the world frame, m.
struct PursuerView {
  int self_id = 0;
  Eigen::Vector3d self = Eigen::Vector3d::Zero();
  const Region* own = nullptr;            ///< the pursuer's own (buffered) SPRR
  const Region* evader_region = nullptr;  ///< the evader's SPRR as this pursuer computes it
  Eigen::Vector3d evader = Eigen::Vector3d::Zero();
  /// All pursuers (self included), ordered by id: B-ECBVC assigns slots over the team.
  const std::vector<AgentPosition>* team = nullptr;
};

/// Eq. 13: head for C_si; when no face is shared, head for the evader (DESIGN.md s.4). The goal
/// is not clipped: the trajectory layer keeps the drone in its region.
///
/// Closing rule (ours, not the paper's): eq. 13 closes the ring evenly, and pursuers kept
/// 2 r_plan apart by their buffered cells cannot all come nearer to a point than the
/// circumradius of a regular tetrahedron of that edge, 0.612 x 2 r_plan (0.44 m for
/// r_plan = 0.36 m, above r_c = 0.4 m): an evenly closed ring can hold the evader just outside
/// capture for the rest of the mission. So once pursuers are within closing_radius_m of the
/// evader, the nearest of them (ties to the lower id) heads for the evader itself and every
/// other one within that radius backs off to it along its bearing from the evader. With the
/// others at 0.5 m, a pursuer 2 r_plan from each of them reaches 0.38 m of the evader.
Goal SprrPursuerGoal(const PursuerView& view, const PursuitParams& params = {});

/// Whether eq. 13 alone can bring a pursuer within r_capture_m of the evader: four pursuers
/// whose buffered cells keep them 2 r_plan_m apart come no nearer to it than the circumradius
/// of a regular tetrahedron of that edge. Where it cannot, the closing rule is needed.
bool EvenRingCaptures(double r_plan_m, double r_capture_m);

/// BVC-G (our reading of Wang et al. 2023, paper ref. [13]): the point of the pursuer's own
/// buffered cell with obstacle halfspaces that is closest to the evader.
Goal BvcGreedyGoal(const PursuerView& view);

/// B-ECBVC (our reading of Tian et al. 2021, paper ref. [12]): encircle, then capture. While the
/// evader lies outside the convex hull of the pursuers, each pursuer heads for its slot on a
/// sphere of radius R around the evader (slots spread by a Fibonacci lattice, assigned to
/// pursuers by bearing, greedily on the smallest angle first, ties by id); once the evader is
/// inside the hull, every pursuer heads for the evader. Every goal is projected onto the
/// pursuer's own buffered cell.
Goal BEcbvcGoal(const PursuerView& view, const PursuitParams& params);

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
};

/// Everything the evader's policy looks at.
struct EvaderView {
  Eigen::Vector3d self = Eigen::Vector3d::Zero();
  const Region* own = nullptr;  ///< the evader's SPRR
  const std::vector<AgentPosition>* pursuers = nullptr;
  Box world = Box::DefaultWorld();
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

Goal EvaderGoal(EvaderPolicy policy, const EvaderView& view, const EvasionParams& params);

}  // namespace sprr::planner
