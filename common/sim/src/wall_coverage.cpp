#include "tsdslam/sim/wall_coverage.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace tsdslam::sim {

std::string WallCoverageConfig::validate() const {
  std::ostringstream why;
  if (rays < 1) why << "rays must be at least 1";
  else if (!(max_range_m > 0.0)) why << "max_range_m must be positive";
  else if (!(pose_spacing_m >= 0.0)) why << "pose_spacing_m must not be negative";
  else if (!(tolerance_m >= 0.0)) why << "tolerance_m must not be negative";
  return why.str();
}

namespace {

// An occupied cell whose centre lies within tolerance_m of p.
bool OccupiedNear(const slam::OccupancyGrid& map, const Eigen::Vector2d& p, double tolerance_m) {
  if (map.width <= 0 || map.height <= 0) return false;
  const Eigen::Vector2d at = (p - map.origin_m) / map.resolution_m;
  const int reach = static_cast<int>(std::ceil(tolerance_m / map.resolution_m)) + 1;
  const int cx = static_cast<int>(std::floor(at.x())), cy = static_cast<int>(std::floor(at.y()));
  for (int iy = std::max(0, cy - reach); iy <= std::min(map.height - 1, cy + reach); ++iy) {
    for (int ix = std::max(0, cx - reach); ix <= std::min(map.width - 1, cx + reach); ++ix) {
      if (map.at(ix, iy) == slam::OccupancyGrid::kOccupied && (map.cellCenter(ix, iy) - p).norm() <= tolerance_m) return true;
    }
  }
  return false;
}

double DistanceToSegment(const Eigen::Vector2d& p, const Segment& s) {
  const Eigen::Vector2d d = s.b_m - s.a_m;
  const double length2 = d.squaredNorm();
  const double t = length2 > 0.0 ? std::clamp((p - s.a_m).dot(d) / length2, 0.0, 1.0) : 0.0;
  return (s.a_m + t * d - p).norm();
}

}  // namespace

MapPhantoms CheckMapPhantoms(const World& world, const slam::OccupancyGrid& map, double tolerance_m) {
  if (!(tolerance_m >= 0.0)) throw std::invalid_argument("CheckMapPhantoms: tolerance_m must not be negative");
  MapPhantoms result;
  for (int iy = 0; iy < map.height; ++iy) {
    for (int ix = 0; ix < map.width; ++ix) {
      if (map.at(ix, iy) != slam::OccupancyGrid::kOccupied) continue;
      ++result.occupied;
      const Eigen::Vector2d c = map.cellCenter(ix, iy);
      const bool near = std::any_of(world.walls.begin(), world.walls.end(),
                                    [&](const Segment& w) { return DistanceToSegment(c, w) <= tolerance_m; });
      if (!near) ++result.phantom;
    }
  }
  return result;
}

WallCoverage CheckWallCoverage(const World& world, const slam::OccupancyGrid& map,
                               const std::vector<slam::Pose2>& T_world_sensor, const WallCoverageConfig& config) {
  if (const std::string why = config.validate(); !why.empty()) throw std::invalid_argument("WallCoverageConfig: " + why);
  WallCoverage result;
  std::optional<Eigen::Vector2d> last_taken;
  for (const slam::Pose2& pose : T_world_sensor) {
    const Eigen::Vector2d at = pose.translation();
    if (last_taken && (at - *last_taken).norm() < config.pose_spacing_m) continue;
    last_taken = at;
    ++result.poses;
    for (int k = 0; k < config.rays; ++k) {
      const double angle = 2.0 * M_PI * k / config.rays;
      const Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
      const double range = CastWorldRay(world, at, dir);
      if (!(range <= config.max_range_m)) continue;
      ++result.seen;
      if (OccupiedNear(map, at + range * dir, config.tolerance_m)) ++result.mapped;
    }
  }
  return result;
}

}  // namespace tsdslam::sim
