#include "sprr/dynamics/params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string>

namespace sprr::dynamics {
namespace {

std::string WriteTempYaml(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// The loader's message, or "" if it did not throw.
std::string LoadError(const std::string& path) {
  try {
    LoadQuadrotorParams(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

// The repository root from this file's path (CMake passes absolute source paths).
std::string DefaultAirframePath() {
  const std::string here = __FILE__;
  const std::string root = here.substr(0, here.rfind("/tests/dynamics/"));
  return root + "/deploy/airframes/default.yaml";
}

TEST(QuadrotorParams, TableDefaultsEqualStructDefaultsAndLieInTheirRanges) {
  const QuadrotorParams params;
  for (const ParamInfo& info : QuadrotorParamTable()) {
    EXPECT_EQ(params.*info.member, info.default_value) << info.key;
    EXPECT_LE(info.min_value, info.default_value) << info.key;
    EXPECT_GE(info.max_value, info.default_value) << info.key;
    EXPECT_STRNE(info.unit, "") << info.key;
    EXPECT_STRNE(info.description, "") << info.key;
  }
  EXPECT_NO_THROW(params.Validate());
}

TEST(QuadrotorParams, DefaultAirframeFileLoadsTheDesignDefaults) {
  // GIVEN deploy/airframes/default.yaml WHEN it is loaded THEN it is DESIGN.md section 6's
  // airframe, and that airframe hovers at about 442 rad/s with thrust-to-weight above 3.
  const QuadrotorParams loaded = LoadQuadrotorParams(DefaultAirframePath());
  const QuadrotorParams defaults;
  for (const ParamInfo& info : QuadrotorParamTable()) {
    EXPECT_EQ(loaded.*info.member, defaults.*info.member) << info.key;
  }
  EXPECT_NEAR(loaded.HoverRotorSpeed(), 441.7, 0.1);
  EXPECT_GT(loaded.MaxThrust() / (loaded.mass_kg * loaded.gravity_mps2), 3.0);
}

TEST(QuadrotorParams, AbsentKeysKeepDefaults) {
  const std::string path = WriteTempYaml("partial.yaml", "mass_kg: 1.2\n");
  const QuadrotorParams params = LoadQuadrotorParams(path);
  EXPECT_EQ(params.mass_kg, 1.2);
  EXPECT_EQ(params.arm_length_m, QuadrotorParams{}.arm_length_m);
}

TEST(QuadrotorParams, UnknownKeyIsRejectedByName) {
  const std::string path = WriteTempYaml("unknown.yaml", "mass_kg: 0.7\nmas_kg: 0.7\n");
  const std::string error = LoadError(path);
  EXPECT_NE(error.find("unknown key 'mas_kg'"), std::string::npos) << error;
  EXPECT_NE(error.find(path), std::string::npos) << error;
}

TEST(QuadrotorParams, MissingFileIsRejectedWithItsPath) {
  const std::string path = ::testing::TempDir() + "/no_such_airframe.yaml";
  const std::string error = LoadError(path);
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("cannot be opened"), std::string::npos) << error;
}

TEST(QuadrotorParams, NonNumberIsRejectedWithKeyAndRange) {
  const std::string path = WriteTempYaml("text.yaml", "arm_length_m: long\n");
  const std::string error = LoadError(path);
  EXPECT_NE(error.find("'arm_length_m'"), std::string::npos) << error;
  EXPECT_NE(error.find("must be a number in [0.02, 2] m"), std::string::npos) << error;

  const std::string list_path = WriteTempYaml("list.yaml", "mass_kg: [1, 2]\n");
  EXPECT_NE(LoadError(list_path).find("'mass_kg'"), std::string::npos);
}

TEST(QuadrotorParams, OutOfRangeValueIsRejectedWithKeyValueAndRange) {
  const std::string path = WriteTempYaml("range.yaml", "motor_time_constant_s: 5\n");
  const std::string error = LoadError(path);
  EXPECT_NE(error.find("'motor_time_constant_s' = 5 is out of range [0.001, 1] s"),
            std::string::npos)
      << error;
  const std::string nan_path = WriteTempYaml("nan.yaml", "mass_kg: .nan\n");
  EXPECT_NE(LoadError(nan_path).find("'mass_kg'"), std::string::npos);
}

TEST(QuadrotorParams, TopLevelMustBeAMap) {
  const std::string path = WriteTempYaml("seq.yaml", "- 1\n- 2\n");
  EXPECT_NE(LoadError(path).find("must be a map"), std::string::npos);
}

TEST(QuadrotorParams, CrossFieldRulesAreChecked) {
  // GIVEN rotors that cannot lift the mass WHEN loaded THEN the error names both keys.
  const std::string path = WriteTempYaml("weak.yaml", "mass_kg: 10\n");
  EXPECT_NE(LoadError(path).find("rotor_speed_max_radps"), std::string::npos);

  QuadrotorParams params;
  params.rotor_speed_min_radps = 900.0;
  EXPECT_THROW(params.Validate(), std::runtime_error);
}

TEST(QuadrotorParams, ValidateNamesTheBadKey) {
  QuadrotorParams params;
  params.inertia_zz_kgm2 = -1.0;
  try {
    params.Validate();
    FAIL() << "Validate accepted a negative inertia";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'inertia_zz_kgm2'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[1e-05, 10] kg m^2"), std::string::npos) << e.what();
  }
  params = QuadrotorParams{};
  params.gravity_mps2 = std::nan("");
  EXPECT_THROW(params.Validate(), std::runtime_error);
}

}  // namespace
}  // namespace sprr::dynamics
