#include "sprr/planner/polytope.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace sprr::planner {
namespace {

// Below this norm a clipping normal carries no direction and the clip is a no-op.
constexpr double kMinNormalNorm = 1e-12;
// Growth of the on-plane tolerance between attempts of a topologically inconsistent clip.
constexpr double kRetryToleranceGrowth = 100.0;
constexpr int kClipAttempts = 3;
// Passes of edge-midpoint removal (each removal can expose another); far more than seen.
constexpr int kMidpointPasses = 8;
// Box vertex i has coordinate axis a at max if bit a of i is set. Loops are counter-clockwise
// seen from outside, in the face order of Box::Halfspaces (-x, +x, -y, +y, -z, +z).
constexpr int kBoxLoops[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};

Eigen::Vector3d NaNVector() {
  return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
}

// Side of a vertex of signed distance d: +1 outside, -1 inside, 0 on the plane (|d| <= tol_m);
// on_side replaces 0 in the fallback attempts that count on-plane vertices as out or in.
int Side(double d, double tol_m, int on_side) {
  return d > tol_m ? 1 : (d < -tol_m ? -1 : on_side);
}

Eigen::Vector3d ClosestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double length_sq = ab.squaredNorm();
  if (length_sq <= 0.0) return a;
  const double t = std::clamp((p - a).dot(ab) / length_sq, 0.0, 1.0);
  return a + t * ab;
}

}  // namespace

void Polytope::Clear() {
  vertices_.clear();
  faces_.clear();
  loops_.clear();
}

void Polytope::SetBox(const Box& box, FaceKind kind) {
  Clear();
  if (!box.Valid()) return;
  for (int i = 0; i < 8; ++i) {
    vertices_.emplace_back((i & 1) ? box.max.x() : box.min.x(), (i & 2) ? box.max.y() : box.min.y(),
                           (i & 4) ? box.max.z() : box.min.z());
  }
  const auto planes = box.Halfspaces(kind);
  for (int f = 0; f < 6; ++f) {
    faces_.push_back(Face{planes[f], static_cast<int>(loops_.size()), 4});
    for (int k = 0; k < 4; ++k) loops_.push_back(kBoxLoops[f][k]);
  }
}

bool Polytope::Clip(const Halfspace& h_in) {
  if (empty()) return false;
  const double norm = h_in.normal.norm();
  if (!std::isfinite(norm) || norm < kMinNormalNorm || !std::isfinite(h_in.offset)) {
    return true;
  }
  Halfspace h = h_in;
  h.normal /= norm;
  h.offset /= norm;

  const int n = static_cast<int>(vertices_.size());
  scratch_distance_.resize(n);
  double max_d = -std::numeric_limits<double>::infinity();
  double min_d = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double d = h.SignedDistance(vertices_[i]);
    scratch_distance_[i] = d;
    max_d = std::max(max_d, d);
    min_d = std::min(min_d, d);
  }

  double tol_m = kPlaneTolerance;
  for (int attempt = 0; attempt < kClipAttempts; ++attempt, tol_m *= kRetryToleranceGrowth) {
    if (max_d <= tol_m) return true;  // every vertex inside or on: nothing to cut
    if (min_d >= -tol_m) {            // nothing strictly inside: at most a flat sliver is left
      Clear();
      return false;
    }
    for (int on_side : {0, 1, -1}) {
      if (ClipCut(h, tol_m, on_side)) return true;
    }
  }
  return true;  // inconsistent even with the largest tolerance: keep the valid polytope
}

bool Polytope::ClipCut(const Halfspace& h, double tol_m, int on_side) {
  const int n = static_cast<int>(vertices_.size());
  const std::vector<double>& dist = scratch_distance_;
  scratch_map_.assign(n, -1);
  scratch_vertices_.clear();
  scratch_faces_.clear();
  scratch_loops_.clear();
  scratch_cap_.clear();
  scratch_uses_.clear();
  scratch_cut_.clear();
  scratch_dropped_edges_.clear();
  int cap_edges = 0;
  int cap_start = -1;

  scratch_side_.resize(n);
  for (int i = 0; i < n; ++i)
    scratch_side_[i] = static_cast<signed char>(Side(dist[i], tol_m, on_side));
  const auto side = [&](int v) { return static_cast<int>(scratch_side_[v]); };
  const auto kept = [&](int v) {
    if (scratch_map_[v] < 0) {
      scratch_map_[v] = static_cast<int>(scratch_vertices_.size());
      scratch_vertices_.push_back(vertices_[v]);
      scratch_cap_.push_back(-1);
      scratch_uses_.push_back(0);
    }
    return scratch_map_[v];
  };
  const auto cut = [&](int inside, int outside) {
    for (const CutEdge& e : scratch_cut_) {
      if (e.inside == inside && e.outside == outside) return e.vertex;
    }
    // In [0, 1] unless an on-plane vertex is counted as out or in (then clamped onto it).
    const double t = std::clamp(dist[inside] / (dist[inside] - dist[outside]), 0.0, 1.0);
    const int vertex = static_cast<int>(scratch_vertices_.size());
    scratch_vertices_.push_back(vertices_[inside] + t * (vertices_[outside] - vertices_[inside]));
    scratch_cap_.push_back(-1);
    scratch_uses_.push_back(0);
    scratch_cut_.push_back(CutEdge{inside, outside, vertex});
    return vertex;
  };
  const auto emit = [&](int vertex) {
    scratch_loops_.push_back(vertex);
    ++scratch_uses_[vertex];
  };
  const auto add_cap_edge = [&](int from, int to) {
    if (from == to || scratch_cap_[from] >= 0) return false;
    scratch_cap_[from] = to;
    ++cap_edges;
    cap_start = from;
    return true;
  };

  for (const Face& f : faces_) {
    const int* loop = loops_.data() + f.begin;
    const int m = f.size;
    bool has_inside = false;
    bool has_outside = false;
    for (int k = 0; k < m; ++k) {
      const int s = side(loop[k]);
      has_inside = has_inside || s < 0;
      has_outside = has_outside || s > 0;
    }
    const int begin = static_cast<int>(scratch_loops_.size());
    if (!has_outside) {
      // Untouched (this includes a tiny face with every vertex on the plane).
      for (int k = 0; k < m; ++k) emit(kept(loop[k]));
      scratch_faces_.push_back(Face{f.plane, begin, m});
      continue;
    }
    if (!has_inside) {
      // The face lies in the closed outer side and is dropped; its on-plane edges border
      // the cap, which runs along them in the same direction, unless the face across the edge
      // is dropped too (then the edge is gone; see below).
      for (int k = 0, u = loop[m - 1]; k < m; u = loop[k++]) {
        const int w = loop[k];
        if (side(u) == 0 && side(w) == 0) scratch_dropped_edges_.emplace_back(u, w);
      }
      continue;
    }
    int leave = -1;  // last kept point before the run of outside vertices
    int enter = -1;  // first kept point after it
    int runs = 0;
    for (int k = 0; k < m; ++k) {
      const int u = loop[k];
      const int w = k + 1 < m ? loop[k + 1] : loop[0];
      const int su = side(u);
      const int sw = side(w);
      if (su <= 0) emit(kept(u));
      if (su < 0 && sw > 0) {
        leave = cut(u, w);
        emit(leave);
        ++runs;
      } else if (su == 0 && sw > 0) {
        leave = kept(u);
        ++runs;
      } else if (su > 0 && sw < 0) {
        enter = cut(w, u);
        emit(enter);
      } else if (su > 0 && sw == 0) {
        enter = kept(w);
      }
    }
    if (runs > 1) return false;
    // The face's new edge leave -> enter is shared with the cap, which runs enter -> leave.
    if (runs == 1 && (enter < 0 || !add_cap_edge(enter, leave))) return false;
    const int size = static_cast<int>(scratch_loops_.size()) - begin;
    if (size < 3) return false;
    scratch_faces_.push_back(Face{f.plane, begin, size});
  }

  // An on-plane edge between two dropped faces appears once in each direction: skip both.
  for (std::size_t i = 0; i < scratch_dropped_edges_.size(); ++i) {
    const auto [u, w] = scratch_dropped_edges_[i];
    bool twin_dropped = false;
    for (std::size_t j = 0; j < scratch_dropped_edges_.size() && !twin_dropped; ++j) {
      twin_dropped = scratch_dropped_edges_[j].first == w && scratch_dropped_edges_[j].second == u;
    }
    if (!twin_dropped && !add_cap_edge(kept(u), kept(w))) return false;
  }
  if (cap_edges < 3) return false;
  const int cap_begin = static_cast<int>(scratch_loops_.size());
  int v = cap_start;
  for (int k = 0; k < cap_edges; ++k) {
    if (v < 0 || (k > 0 && v == cap_start)) return false;
    emit(v);
    v = scratch_cap_[v];
  }
  if (v != cap_start) return false;
  scratch_faces_.push_back(Face{h, cap_begin, cap_edges});
  if (scratch_faces_.size() < 4) return false;
  const bool has_midpoints =
      std::any_of(scratch_uses_.begin(), scratch_uses_.end(), [](int u) { return u < 3; });
  if (has_midpoints && !RemoveEdgeMidpoints()) return false;

  std::swap(vertices_, scratch_vertices_);
  std::swap(faces_, scratch_faces_);
  std::swap(loops_, scratch_loops_);
  return true;
}

bool Polytope::RemoveEdgeMidpoints() {
  // A vertex on only two faces (left when a plane passes within tolerance of a vertex whose
  // other faces it removes) lies on their common edge. Dropping it keeps both loops planar
  // and the B-rep closed. A face that shrinks below 3 vertices (a zero-area triangle with such
  // a vertex) is dropped: its two remaining edges join the faces on either side of it.
  std::vector<int>& uses = scratch_uses_;
  const int n = static_cast<int>(scratch_vertices_.size());
  bool done = false;
  for (int pass = 0; pass < kMidpointPasses && !done; ++pass) {
    std::fill(uses.begin(), uses.end(), 0);
    for (const Face& f : scratch_faces_) {
      for (int k = 0; k < f.size; ++k) ++uses[scratch_loops_[f.begin + k]];
    }
    done = std::none_of(uses.begin(), uses.end(), [](int u) { return u > 0 && u < 3; });
    if (done) break;
    int write = 0;
    int kept_faces = 0;
    for (const Face& f : scratch_faces_) {
      const int begin = write;
      for (int k = 0; k < f.size; ++k) {
        const int v = scratch_loops_[f.begin + k];
        if (uses[v] >= 3) scratch_loops_[write++] = v;
      }
      if (write - begin < 3) {
        write = begin;
        continue;
      }
      scratch_faces_[kept_faces++] = Face{f.plane, begin, write - begin};
    }
    scratch_faces_.resize(kept_faces);
    scratch_loops_.resize(write);
  }
  if (!done || scratch_faces_.size() < 4) return false;
  // New vertex indices, in scratch_cap_ (the cap chain is no longer needed).
  std::vector<int>& remap = scratch_cap_;
  int next = 0;
  for (int v = 0; v < n; ++v) {
    if (uses[v] == 0) {
      remap[v] = -1;
    } else {
      scratch_vertices_[next] = scratch_vertices_[v];
      remap[v] = next++;
    }
  }
  scratch_vertices_.resize(next);
  for (int& v : scratch_loops_) v = remap[v];
  return true;
}

FaceView Polytope::face(int i) const {
  if (i < 0 || i >= num_faces()) return FaceView{nullptr, nullptr, 0};
  const Face& f = faces_[i];
  return FaceView{&f.plane, loops_.data() + f.begin, f.size};
}

int Polytope::FindFace(const FaceLabel& label) const {
  for (int i = 0; i < num_faces(); ++i) {
    if (faces_[i].plane.label == label) return i;
  }
  return -1;
}

double Polytope::Volume() const {
  if (empty()) return 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : vertices_) c += v;
  c /= static_cast<double>(vertices_.size());
  double six_volume = 0.0;
  for (const Face& f : faces_) {
    const int* loop = loops_.data() + f.begin;
    const Eigen::Vector3d a = vertices_[loop[0]] - c;
    for (int k = 1; k + 1 < f.size; ++k) {
      six_volume += a.dot((vertices_[loop[k]] - c).cross(vertices_[loop[k + 1]] - c));
    }
  }
  return std::max(0.0, six_volume / 6.0);
}

Eigen::Vector3d Polytope::Centroid() const {
  if (empty()) return NaNVector();
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : vertices_) c += v;
  c /= static_cast<double>(vertices_.size());
  double six_volume = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();  // sum of 6 vol * (centroid - c) * 4
  for (const Face& f : faces_) {
    const int* loop = loops_.data() + f.begin;
    const Eigen::Vector3d a = vertices_[loop[0]] - c;
    for (int k = 1; k + 1 < f.size; ++k) {
      const Eigen::Vector3d b = vertices_[loop[k]] - c;
      const Eigen::Vector3d d = vertices_[loop[k + 1]] - c;
      const double w = a.dot(b.cross(d));
      six_volume += w;
      moment += w * (a + b + d);
    }
  }
  if (!(six_volume > 0.0)) return c;
  return c + moment / (4.0 * six_volume);
}

double Polytope::FaceArea(int i) const {
  if (i < 0 || i >= num_faces()) return 0.0;
  const Face& f = faces_[i];
  const int* loop = loops_.data() + f.begin;
  const Eigen::Vector3d& a = vertices_[loop[0]];
  double twice_area = 0.0;
  for (int k = 1; k + 1 < f.size; ++k) {
    twice_area += f.plane.normal.dot((vertices_[loop[k]] - a).cross(vertices_[loop[k + 1]] - a));
  }
  return 0.5 * twice_area;
}

Eigen::Vector3d Polytope::FaceCentroid(int i) const {
  if (i < 0 || i >= num_faces()) return NaNVector();
  const Face& f = faces_[i];
  const int* loop = loops_.data() + f.begin;
  const Eigen::Vector3d& a = vertices_[loop[0]];
  double twice_area = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();  // sum of 2 area * (centroid - a) * 3
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k = 0; k < f.size; ++k) mean += vertices_[loop[k]];
  mean /= static_cast<double>(f.size);
  for (int k = 1; k + 1 < f.size; ++k) {
    const Eigen::Vector3d b = vertices_[loop[k]] - a;
    const Eigen::Vector3d d = vertices_[loop[k + 1]] - a;
    const double w = f.plane.normal.dot(b.cross(d));
    twice_area += w;
    moment += w * (b + d);
  }
  if (!(twice_area > 0.0)) return mean;
  return a + moment / (3.0 * twice_area);
}

bool Polytope::Contains(const Eigen::Vector3d& p, double tol_m) const {
  if (empty()) return false;
  for (const Face& f : faces_) {
    if (!f.plane.Contains(p, tol_m)) return false;
  }
  return true;
}

Eigen::Vector3d Polytope::ClosestPoint(const Eigen::Vector3d& p) const {
  if (empty()) return NaNVector();
  if (Contains(p, 0.0)) return p;
  Eigen::Vector3d best = p;
  double best_sq = std::numeric_limits<double>::infinity();
  for (const Face& f : faces_) {
    const double d = f.plane.SignedDistance(p);
    // A closest point lies on a face whose plane p is strictly outside of.
    if (!(d > 0.0)) continue;
    const int* loop = loops_.data() + f.begin;
    const Eigen::Vector3d q = p - d * f.plane.normal;
    bool inside_polygon = true;
    for (int k = 0; k < f.size && inside_polygon; ++k) {
      const Eigen::Vector3d& a = vertices_[loop[k]];
      const Eigen::Vector3d& b = vertices_[loop[(k + 1) % f.size]];
      inside_polygon = f.plane.normal.dot((b - a).cross(q - a)) >= 0.0;
    }
    // Every point of P has n^T y <= offset, so no point is closer than d: q is the answer.
    if (inside_polygon) return q;
    for (int k = 0; k < f.size; ++k) {
      const Eigen::Vector3d c =
          ClosestOnSegment(p, vertices_[loop[k]], vertices_[loop[(k + 1) % f.size]]);
      const double dist_sq = (c - p).squaredNorm();
      if (dist_sq < best_sq) {
        best_sq = dist_sq;
        best = c;
      }
    }
  }
  return best;
}

}  // namespace sprr::planner
