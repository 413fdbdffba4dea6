#include "sprr/agents/core/judge.h"

#include <algorithm>
#include <cstddef>
#include <limits>

namespace sprr::agents {

Measurement Judge::Measure(const std::vector<Eigen::Vector3d>& p,
                           const std::vector<char>* live) const {
  const auto n = static_cast<std::size_t>(n_);
  const auto judged = [live](std::size_t id) { return live == nullptr || (*live)[id] != 0; };
  Measurement m;
  m.capture_distance_m = std::numeric_limits<double>::infinity();
  m.min_pursuer_separation_m = std::numeric_limits<double>::infinity();
  const bool evader = judged(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!judged(i)) continue;
    if (evader) {
      const double d = (p[i] - p[n]).norm();
      if (d < m.capture_distance_m) {
        m.capture_distance_m = d;
        m.closest_pursuer = static_cast<int>(i);
      }
    }
    for (std::size_t j = i + 1; j < n; ++j)
      if (judged(j))
        m.min_pursuer_separation_m = std::min(m.min_pursuer_separation_m, (p[i] - p[j]).norm());
  }
  return m;
}

}  // namespace sprr::agents
