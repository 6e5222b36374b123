#pragma once
// Does a map hold the walls its robots saw? From poses along the robots' true paths, rays are cast
// into the world (exact ray-segment intersection); every wall point a ray reaches counts as seen,
// and as mapped when the map has an occupied cell within tolerance_m of it. A wall the map lost
// (erased by a bad scan, or drawn twice and averaged away) shows as seen but not mapped; walls no
// robot could see do not count.

#include <vector>

#include "tsdslam/slam/occupancy_grid.hpp"
#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/sim/world.hpp"

namespace tsdslam::sim {

struct WallCoverageConfig {
  /// Rays over the full circle from each pose.
  int rays = 720;
  /// Wall points farther than this from the pose are not counted (a LIDAR's reach).
  double max_range_m = 10.0;
  /// Poses closer than this to the last one taken are skipped.
  double pose_spacing_m = 0.5;
  /// A seen point is mapped when an occupied cell's centre lies within this of it.
  double tolerance_m = 0.1;

  /// Empty when valid, else the reason.
  std::string validate() const;
};

struct WallCoverage {
  int poses = 0;   // poses rays were cast from
  int seen = 0;    // wall points reached by a ray
  int mapped = 0;  // of them: an occupied cell within tolerance_m
  double ratio() const { return seen > 0 ? static_cast<double>(mapped) / seen : 0.0; }
};

/// Walls a map holds where the world has none: its occupied cells whose centre lies farther than
/// tolerance_m from every wall. A robot that kept mapping with a wrong pose (a slipped heading)
/// draws a rotated or shifted copy of the building: those cells show here.
struct MapPhantoms {
  int occupied = 0;  // occupied cells in the map
  int phantom = 0;   // of them: no wall within tolerance_m
  double ratio() const { return occupied > 0 ? static_cast<double>(phantom) / occupied : 0.0; }
};

/// Throws std::invalid_argument when tolerance_m is negative.
MapPhantoms CheckMapPhantoms(const World& world, const slam::OccupancyGrid& map, double tolerance_m = 0.1);

/// Throws std::invalid_argument when the config is invalid.
WallCoverage CheckWallCoverage(const World& world, const slam::OccupancyGrid& map,
                               const std::vector<slam::Pose2>& T_world_sensor, const WallCoverageConfig& config = {});

}  // namespace tsdslam::sim
