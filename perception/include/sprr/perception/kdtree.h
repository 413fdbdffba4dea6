#pragma once
// A static 3-D KD-tree over the obstacle map with the two queries the SPRR needs: the points
// in a box, and the nearest point that survives a set of "cut" planes (the inner step of
// paper Alg. 1). PCL's FLANN tree cannot prune by planes, which is what makes Alg. 1 cheap,
// so the tree is our own. The tree allocates only in Build(); an UncutSearch only while its
// heap grows to working size.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

#include "sprr/perception/geometry.h"
#include "sprr/perception/world.h"

namespace sprr::perception {

/// A plane that removes every point y with normal^T y >= offset (Alg. 1, line 6).
struct Cut {
  Eigen::Vector3d normal;
  double offset;

  /// normal^T y, always evaluated in this order so that a cut built as {n, Value(o)} removes o.
  double Value(const Eigen::Vector3d& y) const {
    return normal.x() * y.x() + normal.y() * y.y() + normal.z() * y.z();
  }
  bool Removes(const Eigen::Vector3d& y) const { return Value(y) >= offset; }
};

class KdTree {
 public:
  static constexpr int kLeafSize = 12;

  KdTree() = default;
  explicit KdTree(const PointCloud& points) { Build(points); }

  /// Rebuilds the tree over a copy of points: leaves of at most kLeafSize points, each inner
  /// node split at the median of its widest axis. Non-finite points must be filtered before.
  void Build(const PointCloud& points);

  std::size_t size() const;
  bool empty() const { return size() == 0; }
  /// The i-th point in the tree's own order (not the order given to Build).
  Eigen::Vector3d point(std::size_t i) const;

  /// Appends the tree indices of the points inside box (closed) to out.
  void PointsInBox(const Box& box, std::vector<int>* out) const;

  /// The nearest point to query inside box (closed) that no cut removes; -1 if there is none.
  /// On success *distance_m is its Euclidean distance to query. Ties in distance go to the
  /// lexicographically smallest (x, y, z), so the answer depends on the point set only, not on
  /// the tree's layout. Does not allocate.
  int NearestUncut(const Eigen::Vector3d& query, const Box& box, const std::vector<Cut>& cuts,
                   double* distance_m) const;

  /// Distance from query to the nearest point of the map if one lies closer than within_m,
  /// else within_m: so by default the distance (+inf for an empty map), and with a bound a
  /// lower bound of it that only searches the ball of that radius. NaN for a NaN query. Does
  /// not allocate.
  double NearestDistance(const Eigen::Vector3d& query,
                         double within_m = std::numeric_limits<double>::infinity()) const;

  /// The loop of paper Alg. 1 in one traversal of the tree. Next() returns what NearestUncut
  /// (query, box, cuts) would return for the cuts it is handed, provided that between calls
  /// the caller only appends cuts and that every returned point is removed by some cut before
  /// the next call (which the cut {n, Value(o)} of Alg. 1 does). A best-first search visits
  /// nodes and points in increasing distance and never revisits them, where repeated
  /// NearestUncut calls would start again from the root each time.
  /// Keep one per caller: once its heap has grown to working size it no longer allocates.
  class UncutSearch {
   public:
    /// Starts a search around query restricted to box (closed). tree must outlive the search.
    void Start(const KdTree& tree, const Eigen::Vector3d& query, const Box& box);
    /// The nearest remaining point not removed by cuts (tree index), or -1 when none is left.
    int Next(const std::vector<Cut>& cuts, double* distance_m);

   private:
    struct Entry {
      double d2;                 // squared distance (point) or its lower bound (node)
      std::uint64_t straddling;  // of cuts 0..63 before cuts_seen, those still to be tested
      int index;                 // node index >= 0, or -1 - (point index) for a point
      int cuts_seen;             // cuts [0, cuts_seen) were applied when this entry was made
    };
    // Heap order: distance, then nodes before points (a node's bound can equal a point's
    // distance and the node may hold a point that wins the tie), then points by (x, y, z).
    bool PointBefore(const Entry& a, const Entry& b) const;
    auto After() const {
      return [this](const Entry& a, const Entry& b) {
        if (a.d2 != b.d2) return a.d2 > b.d2;
        if ((a.index < 0) != (b.index < 0)) return a.index < 0;
        return a.index < 0 && PointBefore(b, a);
      };
    }
    void Push(const Entry& e);

    const KdTree* tree_ = nullptr;
    Eigen::Vector3d query_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d box_lo_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d box_hi_ = Eigen::Vector3d::Zero();
    std::vector<Entry> heap_;
  };

 private:
  // Node 0 is the root; a leaf has left == -1. Children of a node cover [begin, end) of points_.
  struct Node {
    Eigen::Vector3f lo, hi;  // bounding box of the node's points
    int begin = 0, end = 0;  // range in points_
    int left = -1, right = -1;
  };
  int BuildNode(int begin, int end);
  int Nearest(const Eigen::Vector3d& query, const Eigen::Vector3d& box_lo,
              const Eigen::Vector3d& box_hi, const Cut* cuts, int num_cuts,
              double* distance_m) const;

  std::vector<Eigen::Vector3f> points_;
  std::vector<Node> nodes_;
};

}  // namespace sprr::perception
