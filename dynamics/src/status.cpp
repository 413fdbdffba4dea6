#include "sprr/dynamics/status.h"

namespace sprr::dynamics {

const char* ToString(Status status) {
  switch (status) {
    case Status::kOk:
      return "ok";
    case Status::kInvalidReference:
      return "invalid_reference";
    case Status::kTippedOver:
      return "tipped_over";
    case Status::kInvalidState:
      return "invalid_state";
    case Status::kInvalidArgument:
      return "invalid_argument";
    case Status::kIntegratorFailure:
      return "integrator_failure";
  }
  return "unknown";
}

}  // namespace sprr::dynamics
