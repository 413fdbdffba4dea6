#include "sprr/dynamics/params.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace sprr::dynamics {
namespace {

std::string RangeText(const ParamInfo& info) {
  std::ostringstream out;
  out << "[" << info.min_value << ", " << info.max_value << "] " << info.unit;
  return out.str();
}

const ParamInfo* FindParam(const std::string& key) {
  for (const ParamInfo& info : QuadrotorParamTable()) {
    if (key == info.key) return &info;
  }
  return nullptr;
}

std::string KnownKeys() {
  std::string keys;
  for (const ParamInfo& info : QuadrotorParamTable()) {
    if (!keys.empty()) keys += ", ";
    keys += info.key;
  }
  return keys;
}

// Empty when valid; otherwise the reason, naming the key and the range.
std::string CheckParams(const QuadrotorParams& params) {
  for (const ParamInfo& info : QuadrotorParamTable()) {
    const double value = params.*info.member;
    if (!(value >= info.min_value && value <= info.max_value)) {
      std::ostringstream out;
      out << "key '" << info.key << "' = " << value << " is out of range " << RangeText(info)
          << " (" << info.description << ")";
      return out.str();
    }
  }
  if (!(params.rotor_speed_min_radps < params.rotor_speed_max_radps)) {
    std::ostringstream out;
    out << "key 'rotor_speed_min_radps' = " << params.rotor_speed_min_radps
        << " must be below 'rotor_speed_max_radps' = " << params.rotor_speed_max_radps;
    return out.str();
  }
  const double weight_N = params.mass_kg * params.gravity_mps2;
  if (!(params.MaxThrust() > weight_N)) {
    std::ostringstream out;
    out << "keys 'thrust_coeff_N_per_radps2' and 'rotor_speed_max_radps' give a maximum thrust "
        << params.MaxThrust() << " N that does not exceed the weight " << weight_N << " N";
    return out.str();
  }
  const double min_thrust_N = 4.0 * params.thrust_coeff_N_per_radps2 *
                              params.rotor_speed_min_radps * params.rotor_speed_min_radps;
  if (!(min_thrust_N < weight_N)) {
    std::ostringstream out;
    out << "key 'rotor_speed_min_radps' = " << params.rotor_speed_min_radps
        << " gives a minimum thrust " << min_thrust_N << " N that cannot let the drone descend";
    return out.str();
  }
  return {};
}

}  // namespace

double QuadrotorParams::HoverRotorSpeed() const {
  return std::sqrt(mass_kg * gravity_mps2 / (4.0 * thrust_coeff_N_per_radps2));
}

double QuadrotorParams::MaxThrust() const {
  return 4.0 * thrust_coeff_N_per_radps2 * rotor_speed_max_radps * rotor_speed_max_radps;
}

void QuadrotorParams::Validate() const {
  const std::string error = CheckParams(*this);
  if (!error.empty()) throw std::runtime_error("QuadrotorParams: " + error);
}

const std::vector<ParamInfo>& QuadrotorParamTable() {
  using P = QuadrotorParams;
  static const std::vector<ParamInfo> table = {
      {"mass_kg", "kg", 0.68, 0.05, 50.0, "total mass", &P::mass_kg},
      {"inertia_xx_kgm2", "kg m^2", 0.007, 1e-5, 10.0, "moment of inertia about body x",
       &P::inertia_xx_kgm2},
      {"inertia_yy_kgm2", "kg m^2", 0.007, 1e-5, 10.0, "moment of inertia about body y",
       &P::inertia_yy_kgm2},
      {"inertia_zz_kgm2", "kg m^2", 0.012, 1e-5, 10.0, "moment of inertia about body z",
       &P::inertia_zz_kgm2},
      {"arm_length_m", "m", 0.17, 0.02, 2.0, "distance from centre of mass to a rotor axis",
       &P::arm_length_m},
      {"thrust_coeff_N_per_radps2", "N/(rad/s)^2", 8.54858e-6, 1e-9, 1e-2,
       "rotor thrust coefficient k_f, thrust = k_f w^2", &P::thrust_coeff_N_per_radps2},
      {"moment_ratio_m", "m", 0.016, 0.0, 0.5,
       "rotor drag-torque to thrust ratio c_tau, yaw torque = c_tau * thrust", &P::moment_ratio_m},
      {"rotor_speed_max_radps", "rad/s", 838.0, 1.0, 1e4, "maximum rotor speed",
       &P::rotor_speed_max_radps},
      {"rotor_speed_min_radps", "rad/s", 0.0, 0.0, 1e4, "minimum rotor speed (idle)",
       &P::rotor_speed_min_radps},
      {"motor_time_constant_s", "s", 0.0125, 1e-3, 1.0,
       "time constant of the first-order lag from rotor speed command to rotor speed",
       &P::motor_time_constant_s},
      {"linear_drag_Ns_per_m", "N s/m", 0.0, 0.0, 10.0,
       "linear aerodynamic drag, F = -c_d v_world (0 disables)", &P::linear_drag_Ns_per_m},
      {"gravity_mps2", "m/s^2", 9.81, 0.0, 20.0, "gravitational acceleration (along -z world)",
       &P::gravity_mps2},
  };
  return table;
}

QuadrotorParams LoadQuadrotorParams(const std::string& path) {
  YAML::Node root;
  try {
    // One document (LoadFile): yaml-cpp 0.7's LoadAll can loop for ever on a malformed stream.
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error("airframe file '" + path + "': cannot be opened");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error("airframe file '" + path + "': YAML parse error: " + e.what());
  }
  QuadrotorParams params;
  // An empty file is more likely a mistake (a wrong or truncated file) than a wish for the
  // defaults, which a scenario gets by naming no airframe at all.
  if (root.IsNull()) {
    throw std::runtime_error("airframe file '" + path +
                             "': is empty (give at least one key, or name no airframe in the "
                             "scenario for the built-in defaults)");
  }
  if (!root.IsMap()) {
    throw std::runtime_error("airframe file '" + path +
                             "': top level must be a map of key: number");
  }
  for (const auto& entry : root) {
    const std::string key = entry.first.as<std::string>();
    const ParamInfo* info = FindParam(key);
    if (info == nullptr) {
      throw std::runtime_error("airframe file '" + path + "': unknown key '" + key +
                               "' (known keys: " + KnownKeys() + ")");
    }
    double value = 0.0;
    bool is_number = entry.second.IsScalar();
    if (is_number) {
      try {
        value = entry.second.as<double>();
      } catch (const YAML::Exception&) {
        is_number = false;
      }
    }
    if (!is_number) {
      throw std::runtime_error("airframe file '" + path + "': key '" + key +
                               "' must be a number in " + RangeText(*info));
    }
    if (!(value >= info->min_value && value <= info->max_value)) {
      std::ostringstream out;
      out << "airframe file '" << path << "': key '" << key << "' = " << value
          << " is out of range " << RangeText(*info);
      throw std::runtime_error(out.str());
    }
    params.*info->member = value;
  }
  const std::string error = CheckParams(params);
  if (!error.empty()) throw std::runtime_error("airframe file '" + path + "': " + error);
  return params;
}

}  // namespace sprr::dynamics
