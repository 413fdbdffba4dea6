#pragma once
// Where the source tree is, for tests that read its files (deploy/scenarios, deploy/airframes)
// or run its scripts: SPRR_SOURCE_DIR, set by tests/CMakeLists.txt.

#include <filesystem>

namespace sprr::test {

inline std::filesystem::path RepoRoot() { return SPRR_SOURCE_DIR; }

}  // namespace sprr::test
