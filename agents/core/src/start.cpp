#include "sprr/agents/core/start.h"

#include <random>
#include <sstream>
#include <stdexcept>

namespace sprr::agents {

StartConfig SampleStart(const perception::World& world, const perception::KdTree& map,
                        int num_pursuers, std::uint64_t seed, const StartSampling& sampling) {
  if (num_pursuers < 1) throw std::invalid_argument("SampleStart: need at least one pursuer");
  std::mt19937_64 rng(seed);
  const Box inner = world.bounds.Inflated(-sampling.min_clearance_m);
  if (!inner.Valid()) {
    std::ostringstream out;
    out << "no start exists: Q (" << world.bounds.Size().transpose()
        << ") m is too small for drones " << sampling.min_clearance_m
        << " m from each of its walls";
    throw std::invalid_argument(out.str());
  }
  std::uniform_real_distribution<double> ux(inner.min.x(), inner.max.x());
  std::uniform_real_distribution<double> uy(inner.min.y(), inner.max.y());
  std::uniform_real_distribution<double> uz(inner.min.z(), inner.max.z());

  StartConfig start;
  std::vector<Eigen::Vector3d> placed;
  int attempts = 0;
  const int wanted = num_pursuers + 1;
  while (static_cast<int>(placed.size()) < wanted) {
    if (++attempts > sampling.max_attempts) {
      std::ostringstream out;
      out << "no start found for " << wanted << " drones: " << placed.size() << " placed after "
          << sampling.max_attempts << " draws (seed " << seed << ") with "
          << sampling.min_clearance_m << " m from the map and Q's walls, pursuers "
          << sampling.min_pursuer_gap_m << " m apart, the evader " << sampling.min_evader_gap_m
          << " m from every pursuer; fewer pursuers, smaller radii or explicit start.positions "
             "may fit";
      throw std::runtime_error(out.str());
    }
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    if (map.NearestDistance(p) < sampling.min_clearance_m || world.InsideObstacle(p)) continue;
    if (sampling.free_space != nullptr && !sampling.free_space->InMain(p)) continue;
    const bool is_evader = static_cast<int>(placed.size()) == num_pursuers;
    bool ok = true;
    for (std::size_t k = 0; k < placed.size() && ok; ++k) {
      const double gap = is_evader ? sampling.min_evader_gap_m : sampling.min_pursuer_gap_m;
      ok = (placed[k] - p).norm() >= gap;
    }
    if (ok) placed.push_back(p);
  }
  start.pursuers.assign(placed.begin(), placed.begin() + num_pursuers);
  start.evader = placed.back();
  return start;
}

}  // namespace sprr::agents
