#pragma once
// Messages as a drone of a mission sends them, for the agents tests.
#include <Eigen/Core>
#include <cstdint>

#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/mission_config.h"

namespace sprr::test {

/// Drone id's state at p, at rest, stamped stamp_ns, with the mission's role for id, having heard
/// every drone (a test that needs otherwise sets heard).
inline agents::StateMsg StateOf(const agents::MissionConfig& mission, int id,
                                const Eigen::Vector3d& p, std::int64_t stamp_ns,
                                agents::Health health = agents::Health::kFlying) {
  agents::StateMsg m;
  m.id = id;
  m.role = mission.RoleOf(id);
  m.stamp_ns = stamp_ns;
  m.p = p;
  m.health = health;
  m.heard = ~std::uint64_t{0};
  return m;
}

}  // namespace sprr::test
