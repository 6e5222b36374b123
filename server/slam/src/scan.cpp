#include "tsdslam/slam/scan.hpp"

#include <sstream>

namespace tsdslam::slam {

std::string ScanGeometry::validate() const {
  std::ostringstream why;
  if (beam_count <= 0 || beam_count > 100000) {
    why << "beam_count " << beam_count << " outside [1, 100000]";
  } else if (!std::isfinite(angle_min_rad) || !std::isfinite(angle_increment_rad) ||
             angle_increment_rad == 0.0) {
    why << "angles not finite or zero increment";
  } else if (std::abs(angle_increment_rad) * (beam_count - 1) > 2.0 * M_PI + 1e-6) {
    why << "field of view over 360 degrees";
  } else if (!(range_min_m >= 0.0) || !(range_max_m > range_min_m) || !std::isfinite(range_max_m)) {
    why << "range limits [" << range_min_m << ", " << range_max_m << "] invalid";
  }
  return why.str();
}

std::vector<Eigen::Vector2d> ScanToPoints(const LaserScan& scan, double max_range_m) {
  std::vector<Eigen::Vector2d> points;
  points.reserve(scan.ranges_m.size());
  for (int i = 0; i < static_cast<int>(scan.ranges_m.size()); ++i) {
    if (!scan.isReturn(i) || scan.ranges_m[i] > max_range_m) continue;
    const double a = scan.geometry.angleOf(i);
    points.emplace_back(scan.ranges_m[i] * std::cos(a), scan.ranges_m[i] * std::sin(a));
  }
  return points;
}

}  // namespace tsdslam::slam
