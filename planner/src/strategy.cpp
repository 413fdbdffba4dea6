#include "sprr/planner/strategy.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <limits>
#include <string>

namespace sprr::planner {
namespace {

// The endgame keeps a holder in while it is within its hold distance plus this (m).
constexpr double kHoldMarginM = 0.1;
// Shared faces smaller than this carry no usable gradient (m^2).
constexpr double kMinSharedAreaM2 = 1e-9;
// Convex-hull facets and sides are decided with this tolerance (m).
constexpr double kHullTolM = 1e-9;
// B-ECBVC assigns at most this many pursuers to slots (a scenario has at most 31).
constexpr int kMaxTeam = 32;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Goal Make(const Eigen::Vector3d& point, GoalKind kind) { return Goal{point, kind, point, false}; }
Goal Hold(const Eigen::Vector3d& at) { return Make(at, GoalKind::kHold); }
Goal Projected(const Polytope& cell, const Eigen::Vector3d& aim, GoalKind kind) {
  return Goal{cell.ClosestPoint(aim), kind, aim, true};
}

bool OwnUsable(const PursuerView& v) { return v.own != nullptr && v.own->usable(); }

// Unit vectors spread evenly on the sphere (Fibonacci lattice), n of them.
Eigen::Vector3d FibonacciDirection(int k, int n) {
  const double golden_angle = M_PI * (3.0 - std::sqrt(5.0));
  const double z = 1.0 - 2.0 * (k + 0.5) / n;
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  const double phi = golden_angle * k;
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// Whether p lies strictly inside the convex hull of the n points at(0..n-1): every supporting
// plane through three of them has p strictly on the inner side (O(n^4), n <= 22 here).
template <typename At>
bool InsideHull(int n, const At& at, const Eigen::Vector3d& p) {
  if (n < 4) return false;
  bool any_facet = false;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      for (int k = j + 1; k < n; ++k) {
        const Eigen::Vector3d& a = at(i);
        Eigen::Vector3d normal = (at(j) - a).cross(at(k) - a);
        const double norm = normal.norm();
        if (!(norm > kHullTolM)) continue;
        normal /= norm;
        // A supporting plane has every point on one side; orient it outward.
        int above = 0, below = 0;
        for (int q = 0; q < n; ++q) {
          const double s = normal.dot(at(q) - a);
          if (s > kHullTolM) ++above;
          if (s < -kHullTolM) ++below;
        }
        if (above > 0 && below > 0) continue;
        if (above == 0 && below == 0) return false;  // every point on one plane: flat hull
        if (above > 0) normal = -normal;
        any_facet = true;
        if (normal.dot(p - a) >= -kHullTolM) return false;
      }
    }
  }
  return any_facet;
}

// B-ECBVC's encirclement test: the evader inside the hull of the pursuers and of its own
// projections onto the walls of Q nearer than radius_m.
bool Enclosed(const PursuerView& view, const std::vector<AgentPosition>& team, double radius_m) {
  std::array<Eigen::Vector3d, kMaxTeam + 6> points;
  int n = 0;
  for (const AgentPosition& p : team) points[static_cast<std::size_t>(n++)] = p.position;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double wall : {view.world.min[axis], view.world.max[axis]}) {
      if (!(std::abs(view.evader[axis] - wall) < radius_m)) continue;
      Eigen::Vector3d on_wall = view.evader;
      on_wall[axis] = wall;
      points[static_cast<std::size_t>(n++)] = on_wall;
    }
  }
  return InsideHull(
      n, [&](int i) -> const Eigen::Vector3d& { return points[static_cast<std::size_t>(i)]; },
      view.evader);
}

}  // namespace

const char* ToString(PursuerMethod method) {
  switch (method) {
    case PursuerMethod::kSprr:
      return "sprr";
    case PursuerMethod::kBvcG:
      return "bvc-g";
    case PursuerMethod::kBEcbvc:
      return "b-ecbvc";
  }
  return "unknown";
}

const char* ToString(EvaderPolicy policy) {
  switch (policy) {
    case EvaderPolicy::kGreedy:
      return "gp";
    case EvaderPolicy::kMoveToCentroid:
      return "mcp";
    case EvaderPolicy::kPotentialField:
      return "pfp";
    case EvaderPolicy::kLookahead:
      return "lookahead";
    case EvaderPolicy::kCover:
      return "cover";
  }
  return "unknown";
}

bool Parse(const std::string& text, PursuerMethod* out) {
  const std::string t = Lower(text);
  if (t == "sprr")
    *out = PursuerMethod::kSprr;
  else if (t == "bvc-g" || t == "bvcg")
    *out = PursuerMethod::kBvcG;
  else if (t == "b-ecbvc" || t == "becbvc")
    *out = PursuerMethod::kBEcbvc;
  else
    return false;
  return true;
}

bool Parse(const std::string& text, EvaderPolicy* out) {
  const std::string t = Lower(text);
  if (t == "gp" || t == "greedy")
    *out = EvaderPolicy::kGreedy;
  else if (t == "mcp" || t == "centroid")
    *out = EvaderPolicy::kMoveToCentroid;
  else if (t == "pfp" || t == "potential")
    *out = EvaderPolicy::kPotentialField;
  else if (t == "lookahead" || t == "la")
    *out = EvaderPolicy::kLookahead;
  else if (t == "cover")
    *out = EvaderPolicy::kCover;
  else
    return false;
  return true;
}

SharedFace FindSharedFace(const Region& evader_region, int pursuer_id) {
  SharedFace face;
  if (evader_region.polytope.empty()) return face;
  const int i = evader_region.polytope.FindFace({FaceKind::kPeer, pursuer_id});
  if (i < 0) return face;
  face.area_m2 = evader_region.polytope.FaceArea(i);
  if (!(face.area_m2 > kMinSharedAreaM2)) return face;
  face.exists = true;
  face.centroid = evader_region.polytope.FaceCentroid(i);
  return face;
}

Eigen::Vector3d VolumeGradient(const SharedFace& face, const Eigen::Vector3d& x_i,
                               const Eigen::Vector3d& x_e) {
  if (!face.exists) return Eigen::Vector3d::Zero();
  const double d = (x_i - x_e).norm();
  if (!(d > 0.0)) return Eigen::Vector3d::Zero();
  return face.area_m2 * (x_i - face.centroid) / d;
}

bool EndgameGoal(const PursuerView& view, const PursuitParams& params, Goal* out) {
  if (!(params.closing_radius_m > 0.0) || view.team == nullptr) return false;
  const Eigen::Vector3d offset = view.self - view.evader;
  const double distance = offset.norm();
  if (!(distance > 0.0)) return false;
  // The striker: the pursuer nearest to the evader, ties to the lower id (self included).
  int striker_id = view.self_id;
  double striker_d = distance;
  Eigen::Vector3d striker_p = view.self;
  for (const AgentPosition& mate : *view.team) {
    if (mate.id == view.self_id) continue;
    const double d = (mate.position - view.evader).norm();
    if (d < striker_d || (d == striker_d && mate.id < striker_id))
      striker_id = mate.id, striker_d = d, striker_p = mate.position;
  }
  if (!(striker_d < params.closing_radius_m)) return false;
  if (striker_id == view.self_id) {
    *out = Make(view.evader, GoalKind::kStrike);
    return true;
  }
  // A holder stays in while it is nearer than its hold distance (plus a margin), so that
  // standing where the rule sent it does not take it out of the rule on the next cycle.
  const Eigen::Vector3d u = offset / distance;
  const double cos_theta =
      striker_d > 0.0 ? std::clamp(u.dot(striker_p - view.evader) / striker_d, -1.0, 1.0) : 0.0;
  const double hold_m = EndgameHoldDistance(cos_theta, params.strike_m, params.gap_m);
  if (!(distance < std::max(params.closing_radius_m, hold_m) + kHoldMarginM)) return false;
  *out = Make(view.evader + u * hold_m, GoalKind::kMakeRoom);
  return true;
}

double EndgameHoldDistance(double cos_theta, double strike_m, double gap_m) {
  const double sin2 = std::max(0.0, 1.0 - cos_theta * cos_theta);
  return strike_m * cos_theta +
         std::sqrt(std::max(0.0, gap_m * gap_m - strike_m * strike_m * sin2));
}

PursuitParams EndgameParams(double r_plan_m, double r_capture_m, PursuitParams base) {
  base.strike_m = kStrikeShare * r_capture_m;
  base.gap_m = 2.0 * r_plan_m;
  // Take part from the hold distance of an even four-ring (the tetrahedron's angle): just
  // outside the radius where such a ring stalls (EvenRingCaptures).
  constexpr double kCosTetrahedronAngle = -1.0 / 3.0;
  base.closing_radius_m =
      EvenRingCaptures(r_plan_m, r_capture_m)
          ? 0.0
          : EndgameHoldDistance(kCosTetrahedronAngle, base.strike_m, base.gap_m);
  return base;
}

Goal SprrPursuerGoal(const PursuerView& view, const PursuitParams& params) {
  if (!OwnUsable(view)) return Hold(view.self);
  if (view.evader_region != nullptr) {
    const SharedFace face = FindSharedFace(*view.evader_region, view.self_id);
    if (face.exists) {
      const bool press = (view.self - view.evader).norm() < params.press_radius_m;
      const double share = press ? params.press_share : 0.0;
      return Make(face.centroid + share * (view.evader - face.centroid), GoalKind::kSharedFace);
    }
  }
  return Make(view.evader, GoalKind::kChaseEvader);
}

Goal BvcGreedyGoal(const PursuerView& view) {
  if (!OwnUsable(view)) return Hold(view.self);
  return Projected(view.own->polytope, view.evader, GoalKind::kClosestToEvader);
}

bool InsideConvexHull(const std::vector<AgentPosition>& points, const Eigen::Vector3d& p) {
  return InsideHull(
      static_cast<int>(points.size()),
      [&](int i) -> const Eigen::Vector3d& { return points[static_cast<std::size_t>(i)].position; },
      p);
}

Goal BEcbvcGoal(const PursuerView& view, const PursuitParams& params) {
  if (!OwnUsable(view) || view.team == nullptr) return Hold(view.self);
  const std::vector<AgentPosition>& team = *view.team;
  const int n = static_cast<int>(team.size());
  if (n < 1 || n > kMaxTeam) return Hold(view.self);
  const Polytope& cell = view.own->polytope;
  if (Enclosed(view, team, params.encircle_radius_m)) {
    return Projected(cell, view.evader, GoalKind::kClosestToEvader);
  }

  // Greedy assignment by bearing: repeatedly give the (pursuer, slot) pair with the smallest
  // angle, ties broken by pursuer then slot index, so every pursuer computes the same answer.
  std::array<double, kMaxTeam * kMaxTeam> cosine{};
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d bearing = team[static_cast<std::size_t>(i)].position - view.evader;
    const double norm = bearing.norm();
    bearing = norm > 0.0 ? Eigen::Vector3d(bearing / norm) : Eigen::Vector3d::UnitX();
    for (int k = 0; k < n; ++k)
      cosine[static_cast<std::size_t>(i * n + k)] = bearing.dot(FibonacciDirection(k, n));
  }
  std::array<bool, kMaxTeam> pursuer_done{}, slot_done{};
  for (int round = 0; round < n; ++round) {
    int best_i = -1, best_k = -1;
    double best = -std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (pursuer_done[static_cast<std::size_t>(i)]) continue;
      for (int k = 0; k < n; ++k) {
        if (slot_done[static_cast<std::size_t>(k)]) continue;
        const double c = cosine[static_cast<std::size_t>(i * n + k)];
        if (c > best) best = c, best_i = i, best_k = k;
      }
    }
    pursuer_done[static_cast<std::size_t>(best_i)] = true;
    slot_done[static_cast<std::size_t>(best_k)] = true;
    if (team[static_cast<std::size_t>(best_i)].id == view.self_id) {
      // Encircling never takes a pursuer farther out than it is: the slot sphere is R or the
      // pursuer's own distance, whichever is smaller.
      const double radius_m = std::min(params.encircle_radius_m, (view.self - view.evader).norm());
      const Eigen::Vector3d slot = view.evader + radius_m * FibonacciDirection(best_k, n);
      return Projected(cell, slot, GoalKind::kEncircleSlot);
    }
  }
  return Hold(view.self);  // self is not in the team list
}

bool EvenRingCaptures(double r_plan_m, double r_capture_m) {
  const double circumradius_per_edge = std::sqrt(6.0) / 4.0;
  return circumradius_per_edge * 2.0 * r_plan_m < r_capture_m;
}

Goal PursuerGoal(PursuerMethod method, const PursuerView& view, const PursuitParams& params) {
  if (!OwnUsable(view)) return Hold(view.self);
  Goal endgame;
  if (EndgameGoal(view, params, &endgame)) return endgame;
  switch (method) {
    case PursuerMethod::kSprr:
      return SprrPursuerGoal(view, params);
    case PursuerMethod::kBvcG:
      return BvcGreedyGoal(view);
    case PursuerMethod::kBEcbvc:
      return BEcbvcGoal(view, params);
  }
  return Hold(view.self);
}

Goal GreedyEvaderGoal(const EvaderView& view, const EvasionParams& params) {
  if (view.pursuers == nullptr || view.pursuers->empty()) return Hold(view.self);
  const AgentPosition* nearest = nullptr;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : *view.pursuers) {
    const double d = (p.position - view.self).norm();
    if (d < best) best = d, nearest = &p;
  }
  if (!(best > 0.0)) return Hold(view.self);
  const Eigen::Vector3d away = (view.self - nearest->position) / best;
  return Make(view.self + params.v_max_mps * params.lookahead_s * away, GoalKind::kEvasion);
}

Goal CentroidEvaderGoal(const EvaderView& view) {
  if (view.own == nullptr || !view.own->usable()) return Hold(view.self);
  return Make(view.own->polytope.Centroid(), GoalKind::kEvasion);
}

Goal PotentialFieldEvaderGoal(const EvaderView& view, const EvasionParams& params) {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  if (view.pursuers != nullptr) {
    for (const auto& p : *view.pursuers) {
      const Eigen::Vector3d d = view.self - p.position;
      const double d2 = d.squaredNorm();
      if (d2 > 0.0) force += params.pfp_pursuer_gain * d / d2;
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    const double to_min = view.self[axis] - view.world.min[axis];
    const double to_max = view.world.max[axis] - view.self[axis];
    if (to_min > 0.0 && to_min < params.pfp_range_m) force[axis] += params.pfp_wall_gain / to_min;
    if (to_max > 0.0 && to_max < params.pfp_range_m) force[axis] -= params.pfp_wall_gain / to_max;
  }
  if (view.own != nullptr) {
    for (const Eigen::Vector3d& o : view.own->obstacles.support_points) {
      const Eigen::Vector3d d = view.self - o;
      const double d2 = d.squaredNorm();
      if (d2 > 0.0 && d2 < params.pfp_range_m * params.pfp_range_m)
        force += params.pfp_obstacle_gain * d / d2;
    }
  }
  const double norm = force.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return Hold(view.self);
  return Make(view.self + params.v_max_mps * params.lookahead_s * force / norm, GoalKind::kEvasion);
}

namespace {

// Clearance of p from Q's walls and from the obstacle points that bound the region (m).
double Room(const EvaderView& view, const Eigen::Vector3d& p) {
  double room = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis)
    room = std::min({room, p[axis] - view.world.min[axis], view.world.max[axis] - p[axis]});
  if (view.own != nullptr)
    for (const Eigen::Vector3d& o : view.own->obstacles.support_points)
      room = std::min(room, (p - o).norm());
  return room;
}

// The look-ahead policies' search (strategy.h); `cover` adds occlusion and room.
Goal PredictiveEscape(const EvaderView& view, const EvasionParams& params, bool cover) {
  if (view.own == nullptr || !view.own->usable() || view.pursuers == nullptr ||
      view.pursuers->empty() || params.escape_directions < 1 || params.predict_steps < 1 ||
      !(params.predict_horizon_s > 0.0))
    return Hold(view.self);
  const double v = params.v_max_mps;
  const double reach_m = v * params.predict_horizon_s;
  const double speed = view.self_velocity.norm();
  const Eigen::Vector3d heading =
      speed > 1e-6 ? Eigen::Vector3d(view.self_velocity / speed) : Eigen::Vector3d::Zero();
  const perception::VoxelMap* voxels = cover ? view.voxels : nullptr;

  const auto score = [&](const Eigen::Vector3d& g) {
    const Eigen::Vector3d step = g - view.self;
    const double length = step.norm();
    double worst = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= params.predict_steps; ++k) {
      const double t = params.predict_horizon_s * k / params.predict_steps;
      const double along = length > 0.0 ? std::min(1.0, v * t / length) : 0.0;
      const Eigen::Vector3d x = view.self + along * step;
      for (const AgentPosition& p : *view.pursuers) {
        Eigen::Vector3d vel = p.velocity;
        const double vn = vel.norm();
        if (vn > v) vel *= v / vn;
        double gap = (x - (p.position + vel * t)).norm();
        if (voxels != nullptr && !voxels->IsSegmentFree(p.position, x))
          gap *= params.cover_occlusion_factor;
        worst = std::min(worst, gap - params.pursuer_turn_share * v * t);
      }
    }
    if (cover)
      worst -= params.cover_room_weight * std::max(0.0, params.cover_room_m - Room(view, g));
    if (length > 0.0) worst += params.keep_heading_bonus_m * heading.dot(step / length);
    return worst;
  };

  const Polytope& cell = view.own->polytope;
  Eigen::Vector3d best_point = view.self;
  double best = score(view.self);
  for (int k = 0; k < params.escape_directions; ++k) {
    const Eigen::Vector3d g =
        cell.ClosestPoint(view.self + reach_m * FibonacciDirection(k, params.escape_directions));
    if (!g.allFinite()) continue;
    const double s = score(g);
    if (s > best) best = s, best_point = g;
  }
  return Make(best_point, GoalKind::kEvasion);
}

}  // namespace

Goal LookaheadEvaderGoal(const EvaderView& view, const EvasionParams& params) {
  return PredictiveEscape(view, params, false);
}

Goal CoverEvaderGoal(const EvaderView& view, const EvasionParams& params) {
  return PredictiveEscape(view, params, true);
}

Goal EvaderGoal(EvaderPolicy policy, const EvaderView& view, const EvasionParams& params) {
  switch (policy) {
    case EvaderPolicy::kGreedy:
      return GreedyEvaderGoal(view, params);
    case EvaderPolicy::kMoveToCentroid:
      return CentroidEvaderGoal(view);
    case EvaderPolicy::kPotentialField:
      return PotentialFieldEvaderGoal(view, params);
    case EvaderPolicy::kLookahead:
      return LookaheadEvaderGoal(view, params);
    case EvaderPolicy::kCover:
      return CoverEvaderGoal(view, params);
  }
  return Hold(view.self);
}

}  // namespace sprr::planner
