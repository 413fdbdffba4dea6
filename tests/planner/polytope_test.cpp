#include "sprr/planner/polytope.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <utility>
#include <vector>

// Counts heap allocations while g_count_allocations is set, to check that Clip() does not
// allocate once warm.
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_count_allocations.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
// Not inlined, so that the compiler does not pair the free() with a new-expression.
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace sprr::planner {
namespace {

using Eigen::Vector3d;

constexpr double kTight = 1e-12;
constexpr double kGeomTol = 1e-9;
// Slack on top of kPlaneTolerance for rounding in checks of planarity and containment.
constexpr double kCheckTol = Polytope::kPlaneTolerance + 1e-11;

Box UnitCube() { return Box{Vector3d::Zero(), Vector3d::Ones()}; }

Halfspace Plane(const Vector3d& normal, double offset, FaceLabel label) {
  Halfspace h;
  h.normal = normal.normalized();
  h.offset = offset / normal.norm();
  h.label = label;
  return h;
}

Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vector3d n;
  do {
    n = Vector3d(g(rng), g(rng), g(rng));
  } while (n.norm() < 1e-3);
  return n.normalized();
}

// Independent check that p is a closed convex B-rep: finite vertices all used, faces with >= 3
// vertices, planar within tol_m, every vertex inside every face plane within tol_m, every
// directed edge matched by its reverse exactly once, V - E + F = 2, volume >= 0.
::testing::AssertionResult IsValidPolytope(const Polytope& p, double tol_m) {
  if (p.empty()) {
    if (!p.vertices().empty()) return ::testing::AssertionFailure() << "empty with vertices";
    return ::testing::AssertionSuccess();
  }
  const auto& v = p.vertices();
  const int nv = static_cast<int>(v.size());
  std::vector<int> used(nv, 0);
  std::vector<std::pair<int, int>> edges;
  for (int f = 0; f < p.num_faces(); ++f) {
    const FaceView fv = p.face(f);
    if (fv.size < 3) return ::testing::AssertionFailure() << "face " << f << " has " << fv.size;
    if (std::abs(fv.plane->normal.norm() - 1.0) > 1e-12) {
      return ::testing::AssertionFailure() << "face " << f << " normal not unit";
    }
    for (int k = 0; k < fv.size; ++k) {
      const int a = fv.loop[k];
      const int b = fv.loop[(k + 1) % fv.size];
      if (a < 0 || a >= nv) return ::testing::AssertionFailure() << "bad index " << a;
      ++used[a];
      const double d = fv.plane->SignedDistance(v[a]);
      if (std::abs(d) > tol_m) {
        return ::testing::AssertionFailure() << "face " << f << " not planar: " << d;
      }
      edges.emplace_back(a, b);
    }
  }
  for (int i = 0; i < nv; ++i) {
    if (!v[i].allFinite()) return ::testing::AssertionFailure() << "vertex not finite";
    if (used[i] < 3) {
      return ::testing::AssertionFailure() << "vertex " << i << " on " << used[i] << " faces";
    }
    for (int f = 0; f < p.num_faces(); ++f) {
      const double d = p.face(f).plane->SignedDistance(v[i]);
      if (d > tol_m) return ::testing::AssertionFailure() << "vertex outside face: " << d;
    }
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i + 1 < edges.size(); ++i) {
    if (edges[i] == edges[i + 1]) return ::testing::AssertionFailure() << "duplicate edge";
  }
  for (const auto& e : edges) {
    if (e.first == e.second) return ::testing::AssertionFailure() << "degenerate edge";
    if (!std::binary_search(edges.begin(), edges.end(), std::make_pair(e.second, e.first))) {
      return ::testing::AssertionFailure() << "edge without twin";
    }
  }
  const int ne = static_cast<int>(edges.size()) / 2;
  if (nv - ne + p.num_faces() != 2) {
    return ::testing::AssertionFailure()
           << "Euler: V " << nv << " E " << ne << " F " << p.num_faces();
  }
  if (!(p.Volume() >= 0.0)) return ::testing::AssertionFailure() << "negative volume";
  return ::testing::AssertionSuccess();
}

// Brute-force reference: every feasible intersection point of three planes, deduplicated.
std::vector<Vector3d> BruteForceVertices(const std::vector<Halfspace>& planes) {
  std::vector<Vector3d> out;
  const int n = static_cast<int>(planes.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      for (int k = j + 1; k < n; ++k) {
        Eigen::Matrix3d a;
        a.row(0) = planes[i].normal.transpose();
        a.row(1) = planes[j].normal.transpose();
        a.row(2) = planes[k].normal.transpose();
        if (std::abs(a.determinant()) < 1e-9) continue;
        const Vector3d x =
            a.fullPivLu().solve(Vector3d(planes[i].offset, planes[j].offset, planes[k].offset));
        bool feasible = true;
        for (const Halfspace& h : planes) feasible = feasible && h.SignedDistance(x) <= 1e-9;
        if (!feasible) continue;
        bool duplicate = false;
        for (const Vector3d& y : out) duplicate = duplicate || (x - y).norm() < 1e-7;
        if (!duplicate) out.push_back(x);
      }
    }
  }
  return out;
}

struct Polygon {
  double area = 0.0;
  Vector3d centroid = Vector3d::Zero();
  int size = 0;
};

// Reference face of a plane: the brute-force vertices on it, sorted by angle about their mean,
// area and centroid by the shoelace formula on the fan from the mean.
Polygon BruteForceFace(const Halfspace& h, const std::vector<Vector3d>& vertices) {
  std::vector<Vector3d> on;
  for (const Vector3d& x : vertices) {
    if (std::abs(h.SignedDistance(x)) < 1e-8) on.push_back(x);
  }
  Polygon poly;
  poly.size = static_cast<int>(on.size());
  if (on.size() < 3) return poly;
  Vector3d mean = Vector3d::Zero();
  for (const Vector3d& x : on) mean += x;
  mean /= static_cast<double>(on.size());
  const Vector3d u = h.normal.unitOrthogonal();
  const Vector3d w = h.normal.cross(u);
  std::sort(on.begin(), on.end(), [&](const Vector3d& a, const Vector3d& b) {
    return std::atan2((a - mean).dot(w), (a - mean).dot(u)) <
           std::atan2((b - mean).dot(w), (b - mean).dot(u));
  });
  for (std::size_t k = 0; k < on.size(); ++k) {
    const Vector3d& a = on[k];
    const Vector3d& b = on[(k + 1) % on.size()];
    const double t = 0.5 * h.normal.dot((a - mean).cross(b - mean));
    poly.area += t;
    poly.centroid += t * (mean + a + b) / 3.0;
  }
  poly.centroid /= poly.area;
  return poly;
}

// Dykstra's alternating projections onto the halfspaces: converges to the Euclidean
// projection of p onto their intersection.
Vector3d Dykstra(const std::vector<Halfspace>& planes, const Vector3d& p) {
  Vector3d x = p;
  std::vector<Vector3d> y(planes.size(), Vector3d::Zero());
  for (int sweep = 0; sweep < 1000000; ++sweep) {
    double change_sq = 0.0;  // the iteration is at its fixed point when no increment moves
    for (std::size_t i = 0; i < planes.size(); ++i) {
      const Vector3d z = x + y[i];
      const double d = planes[i].SignedDistance(z);
      const Vector3d x_new = d > 0.0 ? Vector3d(z - d * planes[i].normal) : z;
      const Vector3d y_new = z - x_new;
      change_sq += (y_new - y[i]).squaredNorm() + (x_new - x).squaredNorm();
      x = x_new;
      y[i] = y_new;
    }
    if (change_sq < 1e-30) break;
  }
  return x;
}

// A random polytope: the box cut by `count` random planes at 0.3..1.5 m from an interior point.
std::vector<Halfspace> RandomCase(std::mt19937_64& rng, const Box& box, int count) {
  std::vector<Halfspace> planes;
  for (const Halfspace& h : box.Halfspaces(FaceKind::kWall)) planes.push_back(h);
  std::uniform_real_distribution<double> off(0.3, 1.5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const Vector3d center = box.Center() + Vector3d(jitter(rng), jitter(rng), jitter(rng));
  for (int i = 0; i < count; ++i) {
    Halfspace h;
    h.normal = RandomUnit(rng);
    h.offset = h.normal.dot(center) + off(rng);
    h.label = {FaceKind::kObstacle, i};
    planes.push_back(h);
  }
  return planes;
}

Polytope Build(const Box& box, const std::vector<Halfspace>& planes) {
  Polytope p;
  p.SetBox(box);
  for (std::size_t i = 6; i < planes.size(); ++i) p.Clip(planes[i]);
  return p;
}

TEST(PolytopeTest, UnitCubeHasExactGeometry) {
  // GIVEN the unit cube
  Polytope p;
  p.SetBox(UnitCube());
  // THEN it has 8 vertices, 6 unit faces labelled as Box::Halfspaces, volume 1
  ASSERT_TRUE(IsValidPolytope(p, kTight));
  EXPECT_EQ(p.vertices().size(), 8u);
  ASSERT_EQ(p.num_faces(), 6);
  const auto walls = UnitCube().Halfspaces(FaceKind::kWall);
  for (int f = 0; f < 6; ++f) {
    const int i = p.FindFace(walls[f].label);
    ASSERT_EQ(i, f);
    EXPECT_TRUE(p.face(i).plane->normal.isApprox(walls[f].normal));
    EXPECT_NEAR(p.FaceArea(i), 1.0, kTight);
    const int axis = f / 2;
    Vector3d c = Vector3d::Constant(0.5);
    c[axis] = f % 2;
    EXPECT_TRUE(p.FaceCentroid(i).isApprox(c, kTight)) << p.FaceCentroid(i).transpose();
  }
  EXPECT_NEAR(p.Volume(), 1.0, kTight);
  EXPECT_TRUE(p.Centroid().isApprox(Vector3d::Constant(0.5), kTight));
}

TEST(PolytopeTest, BoxKeepsKindAndSize) {
  // GIVEN a 25 x 25 x 5 sensing box
  Polytope p;
  p.SetBox(Box::DefaultWorld(), FaceKind::kSensing);
  // THEN volume and face labels follow the box
  EXPECT_NEAR(p.Volume(), 3125.0, 1e-9);
  EXPECT_EQ(p.FindFace({FaceKind::kSensing, 5}), 5);
  EXPECT_EQ(p.FindFace({FaceKind::kWall, 5}), -1);
  EXPECT_NEAR(p.FaceArea(p.FindFace({FaceKind::kSensing, 4})), 625.0, 1e-9);
  EXPECT_NEAR(p.FaceArea(p.FindFace({FaceKind::kSensing, 0})), 125.0, 1e-9);
}

TEST(PolytopeTest, CubeCutThroughCentreByDiagonalPlane) {
  // GIVEN the unit cube WHEN cut by x + y + z <= 1.5 (through the centre)
  Polytope p;
  p.SetBox(UnitCube());
  const FaceLabel cap_label{FaceKind::kPeer, 3};
  ASSERT_TRUE(p.Clip(Plane(Vector3d::Ones(), 1.5, cap_label)));
  ASSERT_TRUE(IsValidPolytope(p, kTight));
  // THEN half the cube is left: 4 cube corners + 6 edge midpoints, 7 faces
  EXPECT_NEAR(p.Volume(), 0.5, kTight);
  EXPECT_EQ(p.vertices().size(), 10u);
  ASSERT_EQ(p.num_faces(), 7);
  // the cap is a regular hexagon of side sqrt(1/2): area 3 sqrt(3) / 4, centred at the centre
  const int cap = p.FindFace(cap_label);
  ASSERT_GE(cap, 0);
  EXPECT_EQ(p.face(cap).size, 6);
  EXPECT_NEAR(p.FaceArea(cap), 3.0 * std::sqrt(3.0) / 4.0, kTight);
  EXPECT_TRUE(p.FaceCentroid(cap).isApprox(Vector3d::Constant(0.5), kTight));
  // the low walls lose a corner triangle of 1/8: area 7/8, centroid 19/42 in-plane
  // the high walls keep a triangle of 1/8 with centroid (1, 1/6, 1/6) and permutations
  for (int axis = 0; axis < 3; ++axis) {
    const int low = p.FindFace({FaceKind::kWall, 2 * axis});
    const int high = p.FindFace({FaceKind::kWall, 2 * axis + 1});
    ASSERT_GE(low, 0);
    ASSERT_GE(high, 0);
    EXPECT_NEAR(p.FaceArea(low), 7.0 / 8.0, kTight);
    EXPECT_NEAR(p.FaceArea(high), 1.0 / 8.0, kTight);
    Vector3d c_low = Vector3d::Constant(19.0 / 42.0);
    c_low[axis] = 0.0;
    Vector3d c_high = Vector3d::Constant(1.0 / 6.0);
    c_high[axis] = 1.0;
    EXPECT_TRUE(p.FaceCentroid(low).isApprox(c_low, kTight)) << p.FaceCentroid(low).transpose();
    EXPECT_TRUE(p.FaceCentroid(high).isApprox(c_high, kTight));
  }
  // cell centroid by inclusion-exclusion of simplices: (35/96, 35/96, 35/96)
  EXPECT_TRUE(p.Centroid().isApprox(Vector3d::Constant(35.0 / 96.0), kTight))
      << p.Centroid().transpose();
}

TEST(PolytopeTest, CubeCutThroughThreeVerticesLeavesCornerTetrahedron) {
  // GIVEN the unit cube WHEN cut by x + y + z <= 1 (through three cube vertices)
  Polytope p;
  p.SetBox(UnitCube());
  ASSERT_TRUE(p.Clip(Plane(Vector3d::Ones(), 1.0, {FaceKind::kObstacle, 0})));
  ASSERT_TRUE(IsValidPolytope(p, kTight));
  // THEN the corner tetrahedron is left: no new vertex, volume 1/6, centroid 1/4
  EXPECT_EQ(p.vertices().size(), 4u);
  EXPECT_EQ(p.num_faces(), 4);
  EXPECT_NEAR(p.Volume(), 1.0 / 6.0, kTight);
  EXPECT_TRUE(p.Centroid().isApprox(Vector3d::Constant(0.25), kTight));
  const int cap = p.FindFace({FaceKind::kObstacle, 0});
  EXPECT_NEAR(p.FaceArea(cap), std::sqrt(3.0) / 2.0, kTight);
  EXPECT_TRUE(p.FaceCentroid(cap).isApprox(Vector3d::Constant(1.0 / 3.0), kTight));
  const int low_x = p.FindFace({FaceKind::kWall, 0});
  EXPECT_NEAR(p.FaceArea(low_x), 0.5, kTight);
  EXPECT_TRUE(p.FaceCentroid(low_x).isApprox(Vector3d(0.0, 1.0 / 3.0, 1.0 / 3.0), kTight));
  // the high walls touch the tetrahedron only in a vertex: dropped
  for (int f : {1, 3, 5}) EXPECT_EQ(p.FindFace({FaceKind::kWall, f}), -1);
}

TEST(PolytopeTest, CubeCutThroughTwoEdgesLeavesPrism) {
  // GIVEN the unit cube WHEN cut by x + y <= 1 (through the edges x=1,y=0 and x=0,y=1)
  Polytope p;
  p.SetBox(UnitCube());
  ASSERT_TRUE(p.Clip(Plane(Vector3d(1, 1, 0), 1.0, {FaceKind::kPeer, 1})));
  ASSERT_TRUE(IsValidPolytope(p, kTight));
  // THEN a triangular prism: 6 vertices, 5 faces, volume 1/2, centroid (1/3, 1/3, 1/2)
  EXPECT_EQ(p.vertices().size(), 6u);
  EXPECT_EQ(p.num_faces(), 5);
  EXPECT_NEAR(p.Volume(), 0.5, kTight);
  EXPECT_TRUE(p.Centroid().isApprox(Vector3d(1.0 / 3.0, 1.0 / 3.0, 0.5), kTight));
  const int cap = p.FindFace({FaceKind::kPeer, 1});
  EXPECT_NEAR(p.FaceArea(cap), std::sqrt(2.0), kTight);
  EXPECT_TRUE(p.FaceCentroid(cap).isApprox(Vector3d::Constant(0.5), kTight));
  const int bottom = p.FindFace({FaceKind::kWall, 4});
  EXPECT_NEAR(p.FaceArea(bottom), 0.5, kTight);
  EXPECT_TRUE(p.FaceCentroid(bottom).isApprox(Vector3d(1.0 / 3.0, 1.0 / 3.0, 0.0), kTight));
  EXPECT_EQ(p.FindFace({FaceKind::kWall, 1}), -1);
  EXPECT_EQ(p.FindFace({FaceKind::kWall, 3}), -1);
}

TEST(PolytopeTest, PlaneTouchingOnlyAnEdgeOrVertex) {
  // GIVEN the unit cube
  Polytope p;
  p.SetBox(UnitCube());
  // WHEN a plane touches it along an edge with the cube inside THEN nothing changes
  EXPECT_TRUE(p.Clip(Plane(Vector3d(1, 1, 0), 2.0, {FaceKind::kPeer, 1})));
  EXPECT_EQ(p.num_faces(), 6);
  EXPECT_EQ(p.FindFace({FaceKind::kPeer, 1}), -1);
  // WHEN it touches only a vertex with the cube inside THEN nothing changes
  EXPECT_TRUE(p.Clip(Plane(Vector3d::Ones(), 3.0, {FaceKind::kPeer, 2})));
  EXPECT_EQ(p.num_faces(), 6);
  EXPECT_NEAR(p.Volume(), 1.0, kTight);
  // WHEN it keeps only an edge (zero volume) THEN the polytope is empty
  EXPECT_FALSE(p.Clip(Plane(Vector3d(1, 1, 0), 0.0, {FaceKind::kPeer, 3})));
  EXPECT_TRUE(p.empty());
}

TEST(PolytopeTest, PlaneOnAFaceKeepsTheOldLabel) {
  // GIVEN the unit cube WHEN clipped by the plane of its +x face, labelled as a peer
  Polytope p;
  p.SetBox(UnitCube());
  EXPECT_TRUE(p.Clip(Plane(Vector3d::UnitX(), 1.0, {FaceKind::kPeer, 7})));
  // THEN nothing changes and the face keeps its wall label
  ASSERT_TRUE(IsValidPolytope(p, kTight));
  EXPECT_EQ(p.num_faces(), 6);
  EXPECT_EQ(p.FindFace({FaceKind::kPeer, 7}), -1);
  EXPECT_EQ(p.FindFace({FaceKind::kWall, 1}), 1);
  // also within the on-plane tolerance
  EXPECT_TRUE(p.Clip(
      Plane(Vector3d::UnitX(), 1.0 - 0.5 * Polytope::kPlaneTolerance, {FaceKind::kPeer, 8})));
  EXPECT_EQ(p.FindFace({FaceKind::kPeer, 8}), -1);
  EXPECT_NEAR(p.Volume(), 1.0, kTight);
}

TEST(PolytopeTest, PlaneOppositeToAFaceEmptiesThePolytope) {
  // GIVEN the unit cube WHEN clipped by x >= 1 (opposite to the +x face: a flat sliver)
  Polytope p;
  p.SetBox(UnitCube());
  EXPECT_FALSE(p.Clip(Plane(-Vector3d::UnitX(), -1.0, {FaceKind::kPeer, 7})));
  // THEN it is empty, with zero volume
  EXPECT_TRUE(p.empty());
  EXPECT_EQ(p.Volume(), 0.0);
  EXPECT_TRUE(p.vertices().empty());
}

TEST(PolytopeTest, ParallelPlaneReplacesFaceWithNewLabel) {
  // GIVEN the unit cube WHEN clipped by x <= 0.5 labelled peer 3
  Polytope p;
  p.SetBox(UnitCube());
  ASSERT_TRUE(p.Clip(Plane(Vector3d::UnitX(), 0.5, {FaceKind::kPeer, 3})));
  ASSERT_TRUE(IsValidPolytope(p, kTight));
  // THEN the +x wall is gone, the new face carries the halfspace's label and plane,
  // and the other walls keep theirs
  EXPECT_EQ(p.FindFace({FaceKind::kWall, 1}), -1);
  const int cap = p.FindFace({FaceKind::kPeer, 3});
  ASSERT_GE(cap, 0);
  EXPECT_TRUE(p.face(cap).plane->normal.isApprox(Vector3d::UnitX()));
  EXPECT_NEAR(p.face(cap).plane->offset, 0.5, kTight);
  EXPECT_NEAR(p.FaceArea(cap), 1.0, kTight);
  for (int f : {0, 2, 3, 4, 5}) EXPECT_GE(p.FindFace({FaceKind::kWall, f}), 0);
  EXPECT_NEAR(p.FaceArea(p.FindFace({FaceKind::kWall, 2})), 0.5, kTight);
  EXPECT_NEAR(p.Volume(), 0.5, kTight);
  EXPECT_TRUE(p.Centroid().isApprox(Vector3d(0.25, 0.5, 0.5), kTight));
  EXPECT_EQ(p.vertices().size(), 8u);
}

TEST(PolytopeTest, LabelsSurviveSuccessiveCuts) {
  // GIVEN a sensing box cut by two peer bisectors and an obstacle plane
  Polytope p;
  p.SetBox(Box{Vector3d::Zero(), Vector3d(4, 4, 2)}, FaceKind::kSensing);
  const Halfspace a = Plane(Vector3d(1, 0.2, 0), 3.0, {FaceKind::kPeer, 2});
  const Halfspace b = Plane(Vector3d(-0.1, 1, 0.1), 3.0, {FaceKind::kPeer, 5});
  const Halfspace c = Plane(Vector3d(0.3, 0.3, 1), 1.8, {FaceKind::kObstacle, 0});
  for (const Halfspace& h : {a, b, c}) ASSERT_TRUE(p.Clip(h));
  ASSERT_TRUE(IsValidPolytope(p, kGeomTol));
  // THEN each face's label names the plane it lies on
  for (const Halfspace& h : {a, b, c}) {
    const int i = p.FindFace(h.label);
    ASSERT_GE(i, 0);
    EXPECT_TRUE(p.face(i).plane->normal.isApprox(h.normal));
    EXPECT_NEAR(p.face(i).plane->offset, h.offset, kTight);
  }
  for (int f = 0; f < p.num_faces(); ++f) {
    const FaceView fv = p.face(f);
    for (int k = 0; k < fv.size; ++k) {
      EXPECT_NEAR(fv.plane->SignedDistance(p.vertices()[fv.loop[k]]), 0.0, kGeomTol);
    }
  }
  EXPECT_EQ(p.FindFace({FaceKind::kSensing, 0}), 0);
}

TEST(PolytopeTest, CutAwayEntirelyIsEmpty) {
  // GIVEN the unit cube WHEN clipped by x <= -1
  Polytope p;
  p.SetBox(UnitCube());
  EXPECT_FALSE(p.Clip(Plane(Vector3d::UnitX(), -1.0, {FaceKind::kPeer, 1})));
  // THEN it is empty and stays empty; queries report emptiness
  EXPECT_TRUE(p.empty());
  EXPECT_EQ(p.num_faces(), 0);
  EXPECT_EQ(p.Volume(), 0.0);
  EXPECT_TRUE(p.Centroid().hasNaN());
  EXPECT_FALSE(p.Contains(Vector3d::Constant(0.5)));
  EXPECT_TRUE(p.ClosestPoint(Vector3d::Zero()).hasNaN());
  EXPECT_FALSE(p.Clip(Plane(Vector3d::UnitX(), 10.0, {FaceKind::kPeer, 2})));
  // AND SetBox makes it usable again
  p.SetBox(UnitCube());
  EXPECT_NEAR(p.Volume(), 1.0, kTight);
}

TEST(PolytopeTest, DegenerateHalfspacesAreNoOps) {
  // GIVEN the unit cube
  Polytope p;
  p.SetBox(UnitCube());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Halfspace h;
  // WHEN clipped by NaN, infinite or zero normals, or a non-finite offset
  h.normal = Vector3d(nan, 0, 0);
  EXPECT_TRUE(p.Clip(h));
  h.normal = Vector3d(inf, 1, 0);
  EXPECT_TRUE(p.Clip(h));
  h.normal = Vector3d::Zero();
  EXPECT_TRUE(p.Clip(h));
  h.normal = Vector3d::UnitX();
  h.offset = nan;
  EXPECT_TRUE(p.Clip(h));
  h.offset = -inf;
  EXPECT_TRUE(p.Clip(h));
  // THEN nothing changes
  EXPECT_EQ(p.num_faces(), 6);
  EXPECT_NEAR(p.Volume(), 1.0, kTight);
  // WHEN clipped by a non-unit normal THEN it is normalised with its offset
  h.normal = Vector3d(2, 0, 0);
  h.offset = 1.0;
  EXPECT_TRUE(p.Clip(h));
  EXPECT_NEAR(p.Volume(), 0.5, kTight);
  // AND an invalid box is empty
  p.SetBox(Box{Vector3d::Zero(), Vector3d(1, 0, 1)});
  EXPECT_TRUE(p.empty());
  EXPECT_EQ(p.face(0).plane, nullptr);
  EXPECT_EQ(p.FaceArea(0), 0.0);
}

TEST(PolytopeTest, MatchesBruteForceOnRandomCases) {
  // GIVEN random boxes cut by 3..12 random planes
  std::mt19937_64 rng(20240601);
  const Box box{Vector3d(-1, 0, 0.5), Vector3d(3, 3, 2.5)};
  int faces_checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const auto planes = RandomCase(rng, box, 3 + trial % 10);
    const Polytope p = Build(box, planes);
    ASSERT_FALSE(p.empty());
    ASSERT_TRUE(IsValidPolytope(p, kGeomTol));
    // THEN the vertices equal the feasible triple intersections
    const auto ref = BruteForceVertices(planes);
    ASSERT_EQ(p.vertices().size(), ref.size()) << "trial " << trial;
    for (const Vector3d& x : p.vertices()) {
      double best = 1e9;
      for (const Vector3d& y : ref) best = std::min(best, (x - y).norm());
      EXPECT_LT(best, 1e-9);
    }
    // AND each plane's face has the area and centroid of its sorted brute-force vertices
    double volume = 0.0;
    Vector3d moment = Vector3d::Zero();
    for (const Halfspace& h : planes) {
      const Polygon ref_face = BruteForceFace(h, ref);
      const int i = p.FindFace(h.label);
      if (ref_face.size < 3) {
        EXPECT_EQ(i, -1);
        continue;
      }
      ASSERT_GE(i, 0);
      EXPECT_EQ(p.face(i).size, ref_face.size);
      EXPECT_NEAR(p.FaceArea(i), ref_face.area, 1e-9);
      EXPECT_LT((p.FaceCentroid(i) - ref_face.centroid).norm(), 1e-9);
      ++faces_checked;
      // divergence theorem: V = sum b_f A_f / 3, int x dV = sum b_f A_f c_f / 4
      volume += h.offset * ref_face.area / 3.0;
      moment += h.offset * ref_face.area * ref_face.centroid / 4.0;
    }
    // AND volume and centroid match the divergence theorem on the brute-force faces
    EXPECT_NEAR(p.Volume(), volume, 1e-9);
    EXPECT_LT((p.Centroid() - moment / volume).norm(), 1e-9);
  }
  EXPECT_GT(faces_checked, 300);
}

TEST(PolytopeTest, VolumeMatchesMonteCarlo) {
  // GIVEN random polytopes
  std::mt19937_64 rng(7);
  const Box box{Vector3d::Zero(), Vector3d(2, 2, 2)};
  for (int trial = 0; trial < 4; ++trial) {
    const auto planes = RandomCase(rng, box, 8);
    const Polytope p = Build(box, planes);
    // WHEN sampling the box uniformly and testing the halfspaces directly
    constexpr int kSamples = 200000;
    std::uniform_real_distribution<double> u(0.0, 2.0);
    int hits = 0;
    Vector3d sum = Vector3d::Zero();
    for (int s = 0; s < kSamples; ++s) {
      const Vector3d x(u(rng), u(rng), u(rng));
      bool inside = true;
      for (const Halfspace& h : planes) inside = inside && h.Contains(x);
      if (inside) {
        ++hits;
        sum += x;
      }
    }
    // THEN volume and centroid agree within the sampling error (5 sigma)
    const double frac = static_cast<double>(hits) / kSamples;
    const double sigma = box.Volume() * std::sqrt(frac * (1.0 - frac) / kSamples);
    EXPECT_NEAR(p.Volume(), box.Volume() * frac, 5.0 * sigma);
    EXPECT_LT((p.Centroid() - sum / hits).norm(), 0.02);
  }
}

TEST(PolytopeTest, ContainsMatchesHalfspaces) {
  // GIVEN random polytopes and random points around them
  std::mt19937_64 rng(99);
  const Box box{Vector3d::Zero(), Vector3d(3, 2, 2)};
  std::uniform_real_distribution<double> u(-0.5, 3.5);
  int inside_count = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const auto planes = RandomCase(rng, box, 6);
    const Polytope p = Build(box, planes);
    for (int s = 0; s < 500; ++s) {
      const Vector3d x(u(rng), u(rng), u(rng));
      double worst = -1e9;
      for (const Halfspace& h : planes) worst = std::max(worst, h.SignedDistance(x));
      if (std::abs(worst) < 1e-6) continue;
      // THEN Contains agrees with the halfspace description
      EXPECT_EQ(p.Contains(x), worst < 0.0);
      inside_count += worst < 0.0;
    }
  }
  EXPECT_GT(inside_count, 100);
}

TEST(PolytopeTest, ClosestPointMatchesDykstra) {
  // GIVEN random polytopes and random points inside and outside
  std::mt19937_64 rng(4242);
  const Box box{Vector3d::Zero(), Vector3d(3, 3, 2)};
  std::uniform_real_distribution<double> u(-2.0, 5.0);
  for (int trial = 0; trial < 25; ++trial) {
    const auto planes = RandomCase(rng, box, 2 + trial % 8);
    const Polytope p = Build(box, planes);
    for (int s = 0; s < 20; ++s) {
      const Vector3d x(u(rng), u(rng), u(rng));
      const Vector3d c = p.ClosestPoint(x);
      // THEN it is the Euclidean projection found by Dykstra's alternating projections
      EXPECT_LT((c - Dykstra(planes, x)).norm(), 1e-7)
          << "trial " << trial << " x " << x.transpose();
      EXPECT_TRUE(p.Contains(c, 1e-9));
      if (p.Contains(x, 0.0)) {
        EXPECT_EQ(c, x);
      }
      for (const Vector3d& v : p.vertices()) EXPECT_LE((c - x).norm(), (v - x).norm() + 1e-12);
    }
  }
}

// A plane chosen to stress the clipper on the current polytope p: through or near vertices,
// through edges, nearly parallel to faces or nearly on them, or cutting off a tiny sliver.
Halfspace StressPlane(std::mt19937_64& rng, const Polytope& p, int label_id) {
  static constexpr double kJitter[] = {0.0,   1e-12, -1e-12, 1e-10, -1e-10, 1e-9,
                                       -1e-9, 2e-9,  -2e-9,  1e-8,  -1e-8,  1e-6};
  std::uniform_int_distribution<int> kind_dist(0, 5);
  std::uniform_int_distribution<int> jitter_dist(0, 11);
  const auto& v = p.vertices();
  std::uniform_int_distribution<int> vertex_dist(0, static_cast<int>(v.size()) - 1);
  std::uniform_int_distribution<int> face_dist(0, p.num_faces() - 1);
  const Vector3d centre = p.Centroid();
  const double jitter = kJitter[jitter_dist(rng)];
  Halfspace h;
  h.label = {FaceKind::kObstacle, label_id};
  switch (kind_dist(rng)) {
    case 0: {  // through (or near) a vertex
      const Vector3d& a = v[vertex_dist(rng)];
      h.normal = RandomUnit(rng);
      if (h.normal.dot(centre - a) > 0.0) h.normal = -h.normal;
      h.offset = h.normal.dot(a) + jitter;
      break;
    }
    case 1: {  // through (or near) an edge
      const FaceView f = p.face(face_dist(rng));
      std::uniform_int_distribution<int> k_dist(0, f.size - 1);
      const int k = k_dist(rng);
      const Vector3d& a = v[f.loop[k]];
      const Vector3d& b = v[f.loop[(k + 1) % f.size]];
      const Vector3d e = (b - a).normalized();
      Vector3d n = RandomUnit(rng);
      n = (n - n.dot(e) * e).normalized();
      if (n.dot(centre - a) > 0.0) n = -n;
      h.normal = n;
      h.offset = n.dot(a) + jitter;
      break;
    }
    case 2: {  // nearly parallel to a face, slightly inside it
      const FaceView f = p.face(face_dist(rng));
      std::uniform_real_distribution<double> tilt_exp(-12.0, -4.0);
      h.normal = (f.plane->normal + std::pow(10.0, tilt_exp(rng)) * RandomUnit(rng)).normalized();
      double max_d = -1e9;
      for (const Vector3d& x : v) max_d = std::max(max_d, h.normal.dot(x));
      h.offset = max_d - std::abs(jitter) - 1e-9;
      break;
    }
    case 3: {  // cut off a tiny sliver
      h.normal = RandomUnit(rng);
      double max_d = -1e9;
      for (const Vector3d& x : v) max_d = std::max(max_d, h.normal.dot(x));
      h.offset = max_d - std::abs(jitter) * 3.0 - 1e-11;
      break;
    }
    case 4: {  // nearly the plane of a face, on either side of it
      const FaceView f = p.face(face_dist(rng));
      std::uniform_real_distribution<double> tilt_exp(-14.0, -6.0);
      h.normal = (f.plane->normal + std::pow(10.0, tilt_exp(rng)) * RandomUnit(rng)).normalized();
      h.offset = f.plane->offset + jitter;
      break;
    }
    default: {  // a generic cut near the centre
      h.normal = RandomUnit(rng);
      std::uniform_real_distribution<double> depth(0.0, 0.5);
      h.offset = h.normal.dot(centre) + depth(rng);
      break;
    }
  }
  return h;
}

TEST(PolytopeTest, RobustUnderDegenerateClips) {
  // GIVEN thousands of clips through or near vertices and edges, nearly parallel to faces,
  // or shaving off slivers
  std::mt19937_64 rng(123456789);
  const Box boxes[] = {UnitCube(), Box::DefaultWorld()};
  int clips = 0;
  int cutting_clips = 0;
  for (int run = 0; run < 200; ++run) {
    Polytope p;
    p.SetBox(boxes[run % 2]);
    std::vector<Halfspace> applied;
    for (int step = 0; step < 40 && !p.empty(); ++step) {
      const Halfspace h = StressPlane(rng, p, step);
      const auto before = p.vertices().size();
      const double volume_before = p.Volume();
      double area_before = 0.0;
      for (int f = 0; f < p.num_faces(); ++f) area_before += p.FaceArea(f);
      const bool non_empty = p.Clip(h);
      ++clips;
      cutting_clips += p.vertices().size() != before;
      applied.push_back(h);
      // THEN the result is a valid closed convex polytope inside every applied halfspace
      ASSERT_EQ(non_empty, !p.empty());
      ASSERT_TRUE(IsValidPolytope(p, kCheckTol)) << "run " << run << " step " << step;
      for (const Vector3d& x : p.vertices()) {
        for (const Halfspace& a : applied) ASSERT_LE(a.SignedDistance(x), kCheckTol);
      }
      // (faces are planar only within the tolerance, so volumes are exact to tol * area)
      EXPECT_LE(p.Volume(), volume_before + kCheckTol * area_before);
    }
  }
  EXPECT_GT(cutting_clips, 2000);
  std::printf("[ stress   ] %d clips, %d changed the polytope\n", clips, cutting_clips);
}

// The SPRR workload of DESIGN.md s.3: 25 x 25 x 5 box, 6 sensing walls, 6 peer bisectors,
// `obstacles` obstacle planes at 0.3..3 m around the drone.
std::vector<Halfspace> SprrPlanes(std::mt19937_64& rng, const Vector3d& x, int obstacles) {
  std::vector<Halfspace> planes;
  const Box sensing{x.array() - 6.0, x.array() + 6.0};
  for (const Halfspace& h : sensing.Halfspaces(FaceKind::kSensing)) planes.push_back(h);
  std::uniform_real_distribution<double> dist(1.0, 8.0);
  for (int i = 0; i < 6; ++i) {
    const Vector3d peer = x + dist(rng) * RandomUnit(rng);
    Halfspace h;
    h.normal = (peer - x).normalized();
    h.offset = h.normal.dot(0.5 * (x + peer));
    h.label = {FaceKind::kPeer, i};
    planes.push_back(h);
  }
  std::uniform_real_distribution<double> obstacle_dist(0.3, 3.0);
  for (int i = 0; i < obstacles; ++i) {
    Halfspace h;
    h.normal = RandomUnit(rng);
    h.offset = h.normal.dot(x) + obstacle_dist(rng);
    h.label = {FaceKind::kObstacle, i};
    planes.push_back(h);
  }
  return planes;
}

void RunSprrCell(Polytope& p, const std::vector<Halfspace>& planes, double* sink) {
  p.SetBox(Box::DefaultWorld());
  for (const Halfspace& h : planes) p.Clip(h);
  double s = p.Volume() + p.Centroid().sum();
  for (int f = 0; f < p.num_faces(); ++f) s += p.FaceArea(f) + p.FaceCentroid(f).sum();
  *sink += s;
}

TEST(PolytopeTest, ClipDoesNotAllocateOnceWarm) {
  // GIVEN a polytope that has clipped the same workload twice
  std::mt19937_64 rng(5);
  const auto planes = SprrPlanes(rng, Vector3d(12, 12, 2.5), 18);
  Polytope p;
  double sink = 0.0;
  RunSprrCell(p, planes, &sink);
  RunSprrCell(p, planes, &sink);
  // WHEN it runs SetBox, 30 clips and the queries again
  g_allocations = 0;
  g_count_allocations = true;
  RunSprrCell(p, planes, &sink);
  g_count_allocations = false;
  // THEN no heap allocation happens
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_TRUE(std::isfinite(sink));
  EXPECT_FALSE(p.empty());
}

}  // namespace
}  // namespace sprr::planner
