#include "sprr/planner/sprr.h"

#include <cmath>
#include <stdexcept>

namespace sprr::planner {
namespace {

// Two drones closer than this have no usable bisector.
constexpr double kCoincidentDistanceM = 1e-6;
// A drone that the motion layer put on its region's boundary sits there up to rounding: it
// still counts as inside, and as clear of the obstacle that boundary comes from.
constexpr double kBoundaryTolM = 1e-6;

}  // namespace

const char* ToString(SprrStatus status) {
  switch (status) {
    case SprrStatus::kOk:
      return "ok";
    case SprrStatus::kInvalidInput:
      return "invalid input";
    case SprrStatus::kOutsideWorld:
      return "outside Q";
    case SprrStatus::kCoincidentPeer:
      return "coincident peer";
    case SprrStatus::kTooCloseToObstacle:
      return "too close to an obstacle";
    case SprrStatus::kSelfOutside:
      return "drone outside its own region";
    case SprrStatus::kEmpty:
      return "empty region";
    case SprrStatus::kObstacleBudget:
      return "obstacle halfspace budget reached";
  }
  return "unknown";
}

SprrBuilder::SprrBuilder(const perception::KdTree* map, const SprrParams& params)
    : map_(map), params_(params) {
  if (map_ == nullptr) throw std::invalid_argument("SprrBuilder: map is null");
  if (!params_.world.Valid()) throw std::invalid_argument("SprrBuilder: world box Q is empty");
  if (!(params_.r_plan_m > 0.0)) throw std::invalid_argument("SprrBuilder: r_plan_m must be > 0");
  if (!(params_.sensing_range_m > params_.r_plan_m))
    throw std::invalid_argument("SprrBuilder: sensing_range_m must exceed r_plan_m");
  if (!(params_.outside_tolerance_m >= 0.0))
    throw std::invalid_argument("SprrBuilder: outside_tolerance_m must be >= 0");
  if (params_.max_obstacle_halfspaces < 1)
    throw std::invalid_argument("SprrBuilder: max_obstacle_halfspaces must be >= 1");
}

bool SprrBuilder::Bisector(const AgentPosition& a, const AgentPosition& b, Halfspace* out) const {
  const Eigen::Vector3d d = b.position - a.position;
  const double dist = d.norm();
  if (!(dist > kCoincidentDistanceM)) return false;
  out->normal = d / dist;
  out->offset = out->normal.dot(0.5 * (a.position + b.position));
  if (params_.buffer_pursuers && a.role == Role::kPursuer && b.role == Role::kPursuer)
    out->offset -= params_.r_plan_m;
  if (b.uncertainty_m > 0.0) out->offset -= b.uncertainty_m;
  out->label = {FaceKind::kPeer, b.id};
  return true;
}

SprrStatus SprrBuilder::Build(const AgentPosition& self, const std::vector<AgentPosition>& others,
                              Region* out) const {
  out->owner = self.position;
  out->halfspaces.clear();
  out->polytope.SetBox(params_.world, FaceKind::kWall);

  const auto fail = [out](SprrStatus status) {
    out->status = status;
    out->halfspaces.clear();
    out->obstacles.halfspaces.clear();
    out->obstacles.support_points.clear();
    out->polytope.Clear();  // an unusable region must not be flown in
    return status;
  };

  if (!self.position.allFinite()) return fail(SprrStatus::kInvalidInput);
  for (const auto& o : others) {
    if (!o.position.allFinite() || !std::isfinite(o.uncertainty_m))
      return fail(SprrStatus::kInvalidInput);
  }
  if (!params_.world.Contains(self.position)) return fail(SprrStatus::kOutsideWorld);

  for (const Halfspace& h : params_.world.Halfspaces(FaceKind::kWall)) out->halfspaces.push_back(h);
  const Box sensing = perception::SensingBox(self.position, params_.sensing_range_m);
  for (const Halfspace& h : sensing.Halfspaces(FaceKind::kSensing)) {
    // A sensing wall beyond Q's wall adds nothing.
    const Halfspace& wall = out->halfspaces[static_cast<std::size_t>(h.label.id)];
    if (h.offset < wall.offset) out->halfspaces.push_back(h);
  }

  for (const auto& o : others) {
    Halfspace h;
    if (!Bisector(self, o, &h)) return fail(SprrStatus::kCoincidentPeer);
    out->halfspaces.push_back(h);
  }

  perception::ObstacleHalfspaceParams op;
  op.r_safe_m = params_.r_plan_m;
  op.sensing_range_m = params_.sensing_range_m;
  op.max_halfspaces = params_.max_obstacle_halfspaces;
  const perception::ObstacleStatus obstacle_status =
      perception::ComputeObstacleHalfspaces(*map_, self.position, op, &out->obstacles);
  if (obstacle_status == perception::ObstacleStatus::kInvalidInput)
    return fail(SprrStatus::kInvalidInput);
  out->halfspaces.insert(out->halfspaces.end(), out->obstacles.halfspaces.begin(),
                         out->obstacles.halfspaces.end());

  // Q is the starting box; its six walls are already the polytope's faces.
  for (std::size_t k = 6; k < out->halfspaces.size(); ++k) {
    if (!out->polytope.Clip(out->halfspaces[k])) break;
  }

  if (obstacle_status == perception::ObstacleStatus::kTooClose &&
      out->obstacles.nearest_m < params_.r_plan_m - kBoundaryTolM) {
    out->status = SprrStatus::kTooCloseToObstacle;
  } else if (out->polytope.empty()) {
    out->status = SprrStatus::kEmpty;
  } else if (!out->polytope.Contains(self.position, kBoundaryTolM + params_.outside_tolerance_m)) {
    out->status = SprrStatus::kSelfOutside;
  } else if (obstacle_status == perception::ObstacleStatus::kBudgetReached) {
    out->status = SprrStatus::kObstacleBudget;
  } else {
    out->status = SprrStatus::kOk;
  }
  return out->status;
}

}  // namespace sprr::planner
