#include "tsdslam/slam/sequential_slam.hpp"

#include "tsdslam/slam/integrator.hpp"

namespace tsdslam::slam {

SequentialSlam::SequentialSlam(const SlamConfig& config)
    : config_(config), grid_(config.grid), footprint_(SquareFootprint(config.robot_half_size_m)) {}

int SequentialSlam::addRobot(const Pose2& T_map_sensor_start) {
  robots_.push_back({Localizer(config_.localizer, T_map_sensor_start), false});
  return static_cast<int>(robots_.size()) - 1;
}

ProcessResult SequentialSlam::process(int robot, const LaserScan& scan) {
  ProcessResult result;
  Robot& self = robots_[static_cast<size_t>(robot)];
  result.localize = self.localizer.localize(grid_, scan);
  self.started = true;
  if (!result.localize.integrate) return result;

  std::vector<RobotFootprint> others;
  for (const Robot& other : robots_) {
    if (&other != &self && other.started) others.push_back({other.localizer.pose(), footprint_});
  }
  const std::vector<uint8_t>* excluded = nullptr;
  if (!others.empty()) {
    excluded_.assign(static_cast<size_t>(scan.geometry.beam_count), 0);
    result.beams_on_robots = MarkBeamsOnRobots(scan, result.localize.T_map_sensor, others, config_.footprint, &excluded_);
    excluded = &excluded_;
  }
  Integrate(grid_, scan, result.localize.T_map_sensor, config_.integration, excluded);
  self.localizer.markIntegrated(result.localize.T_map_sensor);
  result.integrated = true;
  return result;
}

}  // namespace tsdslam::slam
