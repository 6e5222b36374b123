#pragma once
// Multi-robot TSD SLAM on one thread: the paper's Algorithm 1 for every robot over one shared
// map, scans processed in the order given. Used for offline replay and tests; the server runs the
// same steps on its localize and mapping threads.

#include <vector>

#include "tsdslam/slam/footprint_filter.hpp"
#include "tsdslam/slam/localizer.hpp"
#include "tsdslam/slam/slam_config.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::slam {

struct ProcessResult {
  LocalizeResult localize;
  bool integrated = false;
  int beams_on_robots = 0;  // beams left out by the footprint filter
};

class SequentialSlam {
 public:
  explicit SequentialSlam(const SlamConfig& config);

  /// Adds a robot starting at a known pose in the map frame; returns its index.
  int addRobot(const Pose2& T_map_sensor_start);

  /// Localizes one scan of a robot and integrates it when due (footprint filter applied).
  ProcessResult process(int robot, const LaserScan& scan);

  const TsdGrid& grid() const { return grid_; }
  const Pose2& pose(int robot) const { return robots_[static_cast<size_t>(robot)].localizer.pose(); }
  int robotCount() const { return static_cast<int>(robots_.size()); }

 private:
  struct Robot {
    Localizer localizer;
    bool started = false;
  };
  SlamConfig config_;
  TsdGrid grid_;
  std::vector<Robot> robots_;
  std::vector<Eigen::Vector2d> footprint_;
  std::vector<uint8_t> excluded_;
};

}  // namespace tsdslam::slam
