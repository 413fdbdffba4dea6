// Short snake_case names of the message enums, as they appear in logs, CSV columns and the keys
// of summary.json. Changing one renames a key in every run folder written afterwards.

#include "sprr/agents/core/messages.h"

namespace sprr::agents {

const char* ToString(Reject reason) {
  switch (reason) {
    case Reject::kNone:
      return "none";
    case Reject::kNonFinite:
      return "nan";
    case Reject::kOutsideWorld:
      return "outside_q";
    case Reject::kSpeed:
      return "speed";
    case Reject::kOversized:
      return "oversized";
    case Reject::kFutureStamp:
      return "future_stamp";
    case Reject::kStaleStamp:
      return "stale_stamp";
    case Reject::kUnknownRole:
      return "unknown_role";
    case Reject::kBadId:
      return "bad_id";
    case Reject::kSpoofedId:
      return "spoofed_id";
    case Reject::kRoleMismatch:
      return "role_mismatch";
    case Reject::kMalformed:
      return "malformed";
    case Reject::kMotion:
      return "implausible_motion";
    case Reject::kUnauthorised:
      return "unauthorised";
  }
  return "unknown";
}

const char* ToString(Health health) {
  switch (health) {
    case Health::kStarting:
      return "starting";
    case Health::kReady:
      return "ready";
    case Health::kFlying:
      return "flying";
    case Health::kBraking:
      return "braking";
    case Health::kHolding:
      return "holding";
    case Health::kFault:
      return "fault";
    case Health::kDone:
      return "done";
  }
  return "unknown";
}

const char* ToString(MissionPhase phase) {
  switch (phase) {
    case MissionPhase::kWaiting:
      return "waiting";
    case MissionPhase::kRunning:
      return "running";
    case MissionPhase::kCaptured:
      return "captured";
    case MissionPhase::kTimeout:
      return "timeout";
    case MissionPhase::kAborted:
      return "aborted";
  }
  return "unknown";
}

}  // namespace sprr::agents
