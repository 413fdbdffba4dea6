#include "sprr/perception/kdtree.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

namespace sprr::perception {
namespace {

// Splits are at the median by count, so the depth is at most log2(2^31 / kLeafSize) + 1 < 32
// whatever the point distribution; a depth-first search holds at most depth + 1 entries.
constexpr int kMaxStack = 64;
// Cuts 0..63 are tracked per subtree in a bit mask: a cut that removes nothing of a node's box
// removes nothing of its children either and is not tested again below it. Later cuts (more
// than 64 halfspaces: rare) are always tested.
constexpr int kMaskedCuts = 64;
constexpr double kInf = std::numeric_limits<double>::infinity();

bool LexLess(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

std::uint64_t Bit(int c) { return std::uint64_t{1} << c; }

/// Mask of the masked cuts in [from, to).
std::uint64_t MaskRange(int from, int to) {
  from = std::min(from, kMaskedCuts);
  to = std::min(to, kMaskedCuts);
  if (from >= to) return 0;
  const std::uint64_t upto = to == kMaskedCuts ? ~std::uint64_t{0} : Bit(to) - 1;
  return upto & ~(Bit(from) - 1);
}

/// A node's box clipped to the query box [box_lo, box_hi]; false if they do not meet.
bool Clip(const Eigen::Vector3f& node_lo, const Eigen::Vector3f& node_hi,
          const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi, Eigen::Vector3d* lo,
          Eigen::Vector3d* hi) {
  for (int axis = 0; axis < 3; ++axis) {
    (*lo)[axis] = std::max(static_cast<double>(node_lo[axis]), box_lo[axis]);
    (*hi)[axis] = std::min(static_cast<double>(node_hi[axis]), box_hi[axis]);
    if ((*lo)[axis] > (*hi)[axis]) return false;
  }
  return true;
}

/// Squared distance from q to the box [lo, hi].
double BoxDistance2(const Eigen::Vector3d& q, const Eigen::Vector3d& lo,
                    const Eigen::Vector3d& hi) {
  double d2 = 0.0;
  for (int axis = 0; axis < 3; ++axis) {
    const double below = lo[axis] - q[axis];
    const double above = q[axis] - hi[axis];
    if (below > 0.0) d2 += below * below;
    if (above > 0.0) d2 += above * above;
  }
  return d2;
}

bool InBox(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
}

/// +1 if the cut removes all of the box [lo, hi], -1 if none of it, 0 if the plane crosses it.
/// The minimum and maximum of n^T y over a box lie at the corners picked by the signs of n.
int Classify(const Cut& cut, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d& n = cut.normal;
  const Eigen::Vector3d low(n.x() > 0.0 ? lo.x() : hi.x(), n.y() > 0.0 ? lo.y() : hi.y(),
                            n.z() > 0.0 ? lo.z() : hi.z());
  if (cut.Removes(low)) return 1;
  const Eigen::Vector3d high(n.x() > 0.0 ? hi.x() : lo.x(), n.y() > 0.0 ? hi.y() : lo.y(),
                             n.z() > 0.0 ? hi.z() : lo.z());
  return cut.Removes(high) ? 0 : -1;
}

/// Tests a node's clipped box against the cuts: false if one cut removes all of it. On entry
/// *straddling holds the masked cuts before cuts_seen that may still cut the node; on return,
/// those of all cuts that do.
bool SurvivesCuts(const Cut* cuts, int num_cuts, int cuts_seen, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi, std::uint64_t* straddling) {
  std::uint64_t active = *straddling | MaskRange(cuts_seen, num_cuts);
  for (std::uint64_t bits = active; bits != 0; bits &= bits - 1) {
    const int c = __builtin_ctzll(bits);
    const int side = Classify(cuts[c], lo, hi);
    if (side > 0) return false;
    if (side < 0) active &= ~Bit(c);
  }
  for (int c = kMaskedCuts; c < num_cuts; ++c) {
    if (Classify(cuts[c], lo, hi) > 0) return false;
  }
  *straddling = active;
  return true;
}

/// True if a cut in straddling, or any cut from index 64 on, removes p.
bool RemovedByAny(const Cut* cuts, int num_cuts, std::uint64_t straddling,
                  const Eigen::Vector3d& p) {
  for (std::uint64_t bits = straddling; bits != 0; bits &= bits - 1) {
    if (cuts[__builtin_ctzll(bits)].Removes(p)) return true;
  }
  for (int c = kMaskedCuts; c < num_cuts; ++c) {
    if (cuts[c].Removes(p)) return true;
  }
  return false;
}

}  // namespace

void KdTree::Build(const PointCloud& points) {
  points_ = points;
  nodes_.clear();
  if (points_.empty()) return;
  const std::size_t leaves = (points_.size() + kLeafSize - 1) / kLeafSize;
  nodes_.reserve(4 * leaves);
  BuildNode(0, static_cast<int>(points_.size()));
}

int KdTree::BuildNode(int begin, int end) {
  Node node;
  node.begin = begin;
  node.end = end;
  node.lo = points_[begin];
  node.hi = points_[begin];
  for (int i = begin + 1; i < end; ++i) {
    node.lo = node.lo.cwiseMin(points_[i]);
    node.hi = node.hi.cwiseMax(points_[i]);
  }
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back(node);
  if (end - begin <= kLeafSize) return index;

  int axis = 0;
  (node.hi - node.lo).maxCoeff(&axis);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(
      points_.begin() + begin, points_.begin() + mid, points_.begin() + end,
      [axis](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return a[axis] < b[axis]; });
  const int left = BuildNode(begin, mid);
  const int right = BuildNode(mid, end);
  nodes_[index].left = left;
  nodes_[index].right = right;
  return index;
}

std::size_t KdTree::size() const { return points_.size(); }

Eigen::Vector3d KdTree::point(std::size_t i) const { return points_[i].cast<double>(); }

void KdTree::PointsInBox(const Box& box, std::vector<int>* out) const {
  if (nodes_.empty()) return;
  int stack[kMaxStack];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    // Compared in double: a float cast of the box could round inward.
    bool disjoint = false;
    bool inside = true;
    for (int axis = 0; axis < 3; ++axis) {
      const double nlo = node.lo[axis], nhi = node.hi[axis];
      if (nhi < box.min[axis] || nlo > box.max[axis]) disjoint = true;
      if (nlo < box.min[axis] || nhi > box.max[axis]) inside = false;
    }
    if (disjoint) continue;
    if (inside) {
      for (int i = node.begin; i < node.end; ++i) out->push_back(i);
      continue;
    }
    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        if (box.Contains(points_[i].cast<double>())) out->push_back(i);
      }
      continue;
    }
    stack[top++] = node.right;
    stack[top++] = node.left;
  }
}

int KdTree::NearestUncut(const Eigen::Vector3d& query, const Box& box, const std::vector<Cut>& cuts,
                         double* distance_m) const {
  return Nearest(query, box.min, box.max, cuts.data(), static_cast<int>(cuts.size()), distance_m);
}

double KdTree::NearestDistance(const Eigen::Vector3d& query, double within_m) const {
  // No box and no cuts: only the distance bound prunes, and no tie needs breaking.
  if (query.hasNaN()) return std::numeric_limits<double>::quiet_NaN();
  if (nodes_.empty() || !(within_m > 0.0)) return within_m;
  double best_d2 = within_m * within_m;
  bool found = false;
  struct Entry {
    int node;
    double lower_d2;
  };
  Entry stack[kMaxStack];
  int top = 0;
  stack[top++] = {0, BoxDistance2(query, nodes_[0].lo.cast<double>(), nodes_[0].hi.cast<double>())};
  while (top > 0) {
    const Entry entry = stack[--top];
    if (entry.lower_d2 >= best_d2) continue;
    const Node& node = nodes_[entry.node];
    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        const Eigen::Vector3d p = points_[i].cast<double>();  // summed as Nearest sums it
        const double d2 = (p - query).squaredNorm();
        if (d2 < best_d2) {
          best_d2 = d2;
          found = true;
        }
      }
      continue;
    }
    // The farther child is pushed first so that the nearer one is searched first.
    Entry children[2];
    int count = 0;
    for (const int child : {node.left, node.right}) {
      const Node& c = nodes_[child];
      const double d2 = BoxDistance2(query, c.lo.cast<double>(), c.hi.cast<double>());
      if (d2 < best_d2) children[count++] = {child, d2};
    }
    if (count == 2 && children[0].lower_d2 < children[1].lower_d2) {
      std::swap(children[0], children[1]);
    }
    for (int k = 0; k < count; ++k) stack[top++] = children[k];
  }
  return found ? std::sqrt(best_d2) : within_m;
}

int KdTree::Nearest(const Eigen::Vector3d& query, const Eigen::Vector3d& box_lo,
                    const Eigen::Vector3d& box_hi, const Cut* cuts, int num_cuts,
                    double* distance_m) const {
  *distance_m = kInf;
  if (nodes_.empty()) return -1;

  double best_d2 = kInf;
  int best = -1;
  Eigen::Vector3d best_p = Eigen::Vector3d::Zero();

  struct Entry {
    int node;
    double lower_d2;
    std::uint64_t straddling;
  };
  Entry stack[kMaxStack];
  int top = 0;
  {
    Eigen::Vector3d lo, hi;
    if (!Clip(nodes_[0].lo, nodes_[0].hi, box_lo, box_hi, &lo, &hi)) return -1;
    stack[top++] = {0, BoxDistance2(query, lo, hi), MaskRange(0, num_cuts)};
  }

  while (top > 0) {
    Entry entry = stack[--top];
    if (entry.lower_d2 > best_d2) continue;
    const Node& node = nodes_[entry.node];
    Eigen::Vector3d lo, hi;
    Clip(node.lo, node.hi, box_lo, box_hi, &lo, &hi);
    if (!SurvivesCuts(cuts, num_cuts, num_cuts, lo, hi, &entry.straddling)) continue;

    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        const Eigen::Vector3d p = points_[i].cast<double>();
        const double d2 = (p - query).squaredNorm();
        if (d2 > best_d2 || (d2 == best_d2 && !LexLess(p, best_p))) continue;
        if (!InBox(p, box_lo, box_hi) || RemovedByAny(cuts, num_cuts, entry.straddling, p)) {
          continue;
        }
        best_d2 = d2;
        best = i;
        best_p = p;
      }
      continue;
    }
    // Children: distance bound now, cut tests when popped. The farther one is pushed first so
    // that the nearer one is searched first.
    Entry children[2];
    int count = 0;
    for (const int child : {node.left, node.right}) {
      Eigen::Vector3d child_lo, child_hi;
      if (!Clip(nodes_[child].lo, nodes_[child].hi, box_lo, box_hi, &child_lo, &child_hi)) {
        continue;
      }
      const double d2 = BoxDistance2(query, child_lo, child_hi);
      if (d2 > best_d2) continue;
      children[count++] = {child, d2, entry.straddling};
    }
    if (count == 2 && children[0].lower_d2 < children[1].lower_d2) {
      std::swap(children[0], children[1]);
    }
    for (int k = 0; k < count; ++k) stack[top++] = children[k];
  }
  if (best >= 0) *distance_m = std::sqrt(best_d2);
  return best;
}

bool KdTree::UncutSearch::PointBefore(const Entry& a, const Entry& b) const {
  return LexLess(tree_->point(static_cast<std::size_t>(-1 - a.index)),
                 tree_->point(static_cast<std::size_t>(-1 - b.index)));
}

void KdTree::UncutSearch::Push(const Entry& e) {
  heap_.push_back(e);
  std::push_heap(heap_.begin(), heap_.end(), After());
}

void KdTree::UncutSearch::Start(const KdTree& tree, const Eigen::Vector3d& query, const Box& box) {
  constexpr std::size_t kInitialHeap = 512;
  if (heap_.capacity() < kInitialHeap) heap_.reserve(kInitialHeap);
  heap_.clear();
  tree_ = &tree;
  query_ = query;
  box_lo_ = box.min;
  box_hi_ = box.max;
  if (tree.nodes_.empty()) return;
  Eigen::Vector3d lo, hi;
  if (!Clip(tree.nodes_[0].lo, tree.nodes_[0].hi, box_lo_, box_hi_, &lo, &hi)) return;
  Push({BoxDistance2(query_, lo, hi), 0, 0, 0});
}

int KdTree::UncutSearch::Next(const std::vector<Cut>& cuts, double* distance_m) {
  *distance_m = kInf;
  if (tree_ == nullptr) return -1;
  const Cut* c = cuts.data();
  const int num_cuts = static_cast<int>(cuts.size());
  const auto after = After();
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), after);
    Entry entry = heap_.back();
    heap_.pop_back();

    if (entry.index < 0) {
      // It passed cuts [0, cuts_seen) when it was pushed; only newer cuts can remove it.
      const int i = -1 - entry.index;
      const Eigen::Vector3d p = tree_->points_[i].cast<double>();
      bool removed = false;
      for (int k = entry.cuts_seen; k < num_cuts && !removed; ++k) removed = c[k].Removes(p);
      if (removed) continue;
      *distance_m = std::sqrt(entry.d2);
      return i;
    }

    // Descend while the nearer child would be the next entry popped anyway; this saves half
    // of the heap traffic.
    for (;;) {
      const Node& node = tree_->nodes_[entry.index];
      Eigen::Vector3d lo, hi;
      Clip(node.lo, node.hi, box_lo_, box_hi_, &lo, &hi);
      if (!SurvivesCuts(c, num_cuts, entry.cuts_seen, lo, hi, &entry.straddling)) break;
      if (node.left < 0) {
        for (int i = node.begin; i < node.end; ++i) {
          const Eigen::Vector3d p = tree_->points_[i].cast<double>();
          if (!InBox(p, box_lo_, box_hi_) || RemovedByAny(c, num_cuts, entry.straddling, p)) {
            continue;
          }
          Push({(p - query_).squaredNorm(), 0, -1 - i, num_cuts});
        }
        break;
      }
      Entry children[2];
      int count = 0;
      for (const int child : {node.left, node.right}) {
        Eigen::Vector3d child_lo, child_hi;
        if (!Clip(tree_->nodes_[child].lo, tree_->nodes_[child].hi, box_lo_, box_hi_, &child_lo,
                  &child_hi)) {
          continue;
        }
        children[count++] = {BoxDistance2(query_, child_lo, child_hi), entry.straddling, child,
                             num_cuts};
      }
      if (count == 0) break;
      if (count == 2) {
        if (children[1].d2 < children[0].d2) std::swap(children[0], children[1]);
        Push(children[1]);
      }
      if (!heap_.empty() && after(children[0], heap_.front())) {
        Push(children[0]);
        break;
      }
      entry = children[0];
    }
  }
  return -1;
}

}  // namespace sprr::perception
