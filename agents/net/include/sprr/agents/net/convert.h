#pragma once
// The one translation between the DDS types generated from idl/sprr_msgs.idl (namespace
// sprr::msgs) and the plain message structs of messages.h (STYLE.md lesson 2).
//
// FromIdl checks structure only: what must hold for the plain struct to be built at all (ids in
// range, enum octets in range, sequence and string bounds, a well-formed trajectory). Semantic
// checks (finite numbers, inside Q, speed, stamps, roles by scenario) are the Validator's
// (validate.h), run on the plain struct afterwards. The IDL sequences are unbounded on purpose,
// so that an oversized sample reaches FromIdl and is counted as kOversized.
//
// None of these functions throws; ToIdl and FromIdl reuse the capacity of their output, so a
// steady stream of samples of similar size does not allocate.

#include <sprr_msgs.h>

#include <cstdint>
#include <string>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/messages.h"

namespace sprr::agents {

/// Plain -> IDL. Enums become their octet values, the quaternion goes as (w, x, y, z) without
/// normalising, a trajectory becomes its piece durations and 18 coefficients per piece
/// (coeffs[18 i + 6 r + k] = C_i(r, k)).
void ToIdl(const StateMsg& in, msgs::AgentState* out);
void ToIdl(const RegionMsg& in, msgs::Region* out);
void ToIdl(const TrajectoryMsg& in, msgs::Trajectory* out);
void ToIdl(const MissionMsg& in, msgs::MissionStatus* out);

/// IDL -> plain. Returns Reject::kNone and fills *out, or the first structural reject found
/// (then *out is unspecified):
///   kBadId        id < 0 or id >= kMaxDrones (per-drone types);
///   kUnknownRole  a role, health, SprrStatus, FaceKind or MissionPhase octet out of range;
///   kOversized    more than kMaxRegionHalfspaces halfspaces, kMaxTrajectoryPieces pieces or
///                 kMaxReasonLength reason bytes;
///   kMalformed    coeffs.size() != 18 * pieces, or a piece planner::Trajectory::AddPiece
///                 refuses (non-positive or non-finite duration, non-finite coefficients).
/// *why (when given) names the field, its value and its valid range.
Reject FromIdl(const msgs::AgentState& in, StateMsg* out, std::string* why = nullptr);
Reject FromIdl(const msgs::Region& in, RegionMsg* out, std::string* why = nullptr);
Reject FromIdl(const msgs::Trajectory& in, TrajectoryMsg* out, std::string* why = nullptr);
Reject FromIdl(const msgs::MissionStatus& in, MissionMsg* out, std::string* why = nullptr);

}  // namespace sprr::agents
