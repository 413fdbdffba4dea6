#include "sprr/agents/core/percentile.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace sprr::agents {

double NearestRankPercentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double n = static_cast<double>(sorted.size());
  const double rank = std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * n);
  const auto index = static_cast<std::size_t>(std::clamp(rank, 1.0, n)) - 1;  // 1-based rank
  return sorted[index];
}

double Percentile(std::vector<double> samples, double p) {
  std::sort(samples.begin(), samples.end());
  return NearestRankPercentile(samples, p);
}

}  // namespace sprr::agents
