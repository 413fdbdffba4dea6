#pragma once
// The one percentile of agents/: nearest rank. Over N samples sorted ascending, the p-th
// percentile (0 < p <= 100) is the sample of 1-based rank ceil(p / 100 * N). No interpolation,
// so every reported percentile is a value that was actually measured.

#include <vector>

namespace sprr::agents {

/// Of samples already sorted ascending; p in (0, 100]. NaN for no samples.
double NearestRankPercentile(const std::vector<double>& sorted, double p);
/// Of samples in any order (sorts a copy).
double Percentile(std::vector<double> samples, double p);

}  // namespace sprr::agents
