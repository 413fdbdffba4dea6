#pragma once
// Safety-Priority Reachable Regions (paper section III-A/B, eq. 5-9; DESIGN.md section 4).
//
// The SPRR of a drone a among peers P is the polytope
//   R_a = Q  ∩  S(x_a)  ∩  { bisector halfspaces against every b in P }  ∩  { obstacle halfspaces }
// where S(x_a) is a's sensing box (the map beyond it is unknown, so the region stops there),
// the bisector of a against b is (x_b - x_a)^T y <= (x_b - x_a)^T (x_a + x_b) / 2 (eq. 6), and the
// obstacle halfspaces are paper Alg. 1 / eq. 8 (perception/obstacle_halfspaces.h).
//
// Buffering: a bisector between two pursuers is moved toward a by r_s (a buffered Voronoi
// cell), so two pursuers each inside their own region are always more than 2 r_s apart. A
// bisector between a pursuer and the evader is never buffered: the evader's region keeps its
// Voronoi meaning (its volume and its shared faces drive eq. 13), and capture needs pursuers to
// get within r_c < 2 r_s of the evader.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/obstacle_halfspaces.h"
#include "sprr/planner/polytope.h"

namespace sprr::planner {

enum class Role : std::uint8_t { kPursuer, kEvader };

/// What a drone knows of another (or of itself) when it builds a region. World frame, m.
struct AgentPosition {
  int id = 0;
  Role role = Role::kPursuer;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// How far the drone may be from `position` (m): a stale sample's age times v_max
  /// (DESIGN.md section 7). A peer's bisector moves this much further toward the builder, so
  /// the region excludes every place the peer may be. 0 for a fresh sample.
  double uncertainty_m = 0.0;
  /// The drone's velocity as it last reported it (m/s, world frame); zero when unknown. Regions
  /// ignore it; the look-ahead evaders (strategy.h) extrapolate with it.
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
};

struct SprrParams {
  Box world = Box::DefaultWorld();  ///< Q
  /// The planning radius every halfspace keeps free: the paper's r_s, plus whatever margin the
  /// caller keeps for what its motion layer cannot promise exactly (agents: r_s + margin).
  double r_plan_m = 0.3;
  double sensing_range_m = 6.0;  ///< half-width of the sensing box
  int max_obstacle_halfspaces = 256;
  /// Buffer pursuer-pursuer bisectors by r_s. Off gives the plain Voronoi partition of eq. 4-5
  /// (the cells then tile Q), for tests and plots; never off for flight.
  bool buffer_pursuers = true;
  /// A drone at most this far outside its region (tracking error) still gets a usable region
  /// and is steered back in; farther out the status is kSelfOutside.
  double outside_tolerance_m = 0.0;
};

enum class SprrStatus : std::uint8_t {
  kOk,
  kInvalidInput,        ///< a non-finite position or bad parameters; the region is empty
  kOutsideWorld,        ///< the drone is outside Q; the region is empty
  kCoincidentPeer,      ///< a peer sits on the drone (no bisector exists); the region is empty
  kTooCloseToObstacle,  ///< the drone is within r_s of an obstacle point
  kSelfOutside,         ///< the region is not empty but does not contain the drone
  kEmpty,               ///< the halfspaces leave nothing
  kObstacleBudget,      ///< the obstacle loop hit max_obstacle_halfspaces (region still safe)
};

const char* ToString(SprrStatus status);

/// A drone's region: every halfspace that bounds it (walls, sensing box, peers, obstacles) and
/// the polytope they cut from Q. Reuse one per drone: it keeps its storage between cycles.
struct Region {
  SprrStatus status = SprrStatus::kEmpty;
  Eigen::Vector3d owner = Eigen::Vector3d::Zero();
  std::vector<Halfspace> halfspaces;
  Polytope polytope;
  perception::ObstacleResult obstacles;  ///< the obstacle halfspaces and their support points

  /// Whether the region can be used to move in (it is non-empty and holds its owner).
  bool usable() const { return status == SprrStatus::kOk || status == SprrStatus::kObstacleBudget; }
};

/// Builds SPRRs over one map. Cheap to copy; holds only a pointer to the map.
class SprrBuilder {
 public:
  /// map must outlive the builder. Throws std::invalid_argument on invalid params.
  SprrBuilder(const perception::KdTree* map, const SprrParams& params);

  const SprrParams& params() const { return params_; }

  /// The SPRR of self among others (others must not contain self). Never throws.
  SprrStatus Build(const AgentPosition& self, const std::vector<AgentPosition>& others,
                   Region* out) const;

  /// The bisector halfspace of a against b (a's side), buffered by r_s when both are pursuers
  /// and moved toward a by b's uncertainty_m. Returns false when the two coincide.
  bool Bisector(const AgentPosition& a, const AgentPosition& b, Halfspace* out) const;

 private:
  const perception::KdTree* map_;
  SprrParams params_;
};

}  // namespace sprr::planner
