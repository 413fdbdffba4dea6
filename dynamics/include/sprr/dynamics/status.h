#pragma once
// Outcome of one control-loop operation of dynamics/. Never thrown: returned, so that the
// caller can act on it (hold, brake, count) per STYLE.md lesson 5.

#include <cstdint>

namespace sprr::dynamics {

enum class Status : std::uint8_t {
  kOk,
  kInvalidReference,   ///< the reference held a NaN/Inf; a hold (hover) command was flown
  kTippedOver,         ///< body z points below the horizon limit; rotors commanded to minimum
  kInvalidState,       ///< the vehicle state held a NaN/Inf; rotors commanded to minimum
  kInvalidArgument,    ///< a non-finite or non-positive step, or an invalid reset state
  kIntegratorFailure,  ///< CVODE returned an error flag; the state is left at the last good tick
};

/// A short stable name, e.g. "tipped_over", for logs and counters.
const char* ToString(Status status);

}  // namespace sprr::dynamics
