#pragma once
// The one judgement of a mission (paper eqs. 2-4), used alike by the referee process and the
// batch simulator: capture is min_i ||x_i - x_e|| < r_c over the pursuers; safety is every two
// pursuers at least 2 r_s apart and every drone at least r_s from the map. Positions are given
// by drone id, pursuers 0..n-1 and the evader n, at one instant.

#include <Eigen/Core>
#include <vector>

namespace sprr::agents {

/// One instant's measurement.
struct Measurement {
  double capture_distance_m = 0.0;        ///< min over pursuers (inf without the evader)
  int closest_pursuer = -1;               ///< the pursuer at that distance, -1 if none
  double min_pursuer_separation_m = 0.0;  ///< min over pursuer pairs (inf below two)
};

class Judge {
 public:
  Judge(int num_pursuers, double r_capture_m, double r_safe_m)
      : n_(num_pursuers), r_capture_m_(r_capture_m), r_safe_m_(r_safe_m) {}

  /// Measures positions[0..n] (pursuers, then the evader). `live`, when given, masks drones
  /// that are not judged (lost, not yet heard): they count for nothing.
  Measurement Measure(const std::vector<Eigen::Vector3d>& positions,
                      const std::vector<char>* live = nullptr) const;

  bool Captured(const Measurement& m) const { return m.capture_distance_m < r_capture_m_; }
  bool SeparationBreach(double separation_m) const { return separation_m < 2.0 * r_safe_m_; }
  bool ClearanceBreach(double clearance_m) const { return clearance_m < r_safe_m_; }

  int num_pursuers() const { return n_; }
  double r_capture_m() const { return r_capture_m_; }
  double r_safe_m() const { return r_safe_m_; }

 private:
  int n_;
  double r_capture_m_;
  double r_safe_m_;
};

}  // namespace sprr::agents
