#include "tsdslam/slam/localizer.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace tsdslam::slam {

std::string LocalizerConfig::validate() const {
  std::ostringstream why;
  const std::string reg = registration.validate();
  if (!reg.empty()) why << "registration: " << reg;
  else if (!(match_max_range_m > 0.0)) why << "match_max_range_m must be positive";
  else if (!(model_fov_margin_rad >= 0.0)) why << "model_fov_margin_rad must be >= 0";
  else if (!(model_max_increment_rad > 0.0)) why << "model_max_increment_rad must be positive";
  else if (!(raycast.max_range_m > 0.0)) why << "raycast.max_range_m must be positive";
  else if (!(icp_first_min_inlier_ratio >= 0.0 && icp_first_min_inlier_ratio <= 1.0)) why << "icp_first_min_inlier_ratio outside [0, 1]";
  return why.str();
}

Localizer::Localizer(const LocalizerConfig& config, const Pose2& T_map_sensor_start)
    : config_(config), T_map_sensor_(T_map_sensor_start) {}

void Localizer::setPose(const Pose2& T_map_sensor) {
  T_map_sensor_ = T_map_sensor;
  last_integrated_.reset();
}

ScanGeometry Localizer::modelGeometry(const ScanGeometry& sensor) const {
  ScanGeometry g = sensor;
  const double increment = std::min(sensor.angle_increment_rad, config_.model_max_increment_rad);
  double fov = sensor.angle_increment_rad * (sensor.beam_count - 1) + 2.0 * config_.model_fov_margin_rad;
  if (fov >= 2.0 * M_PI - increment || sensor.isFullCircle()) {
    g.beam_count = static_cast<int>(std::ceil(2.0 * M_PI / increment));
    g.angle_increment_rad = 2.0 * M_PI / g.beam_count;
    g.angle_min_rad = sensor.angle_min_rad;
  } else {
    g.beam_count = static_cast<int>(std::ceil(fov / increment)) + 1;
    g.angle_increment_rad = increment;
    g.angle_min_rad = sensor.angle_min_rad - config_.model_fov_margin_rad;
  }
  return g;
}

LocalizeResult Localizer::localize(const TsdGrid& grid, const LaserScan& scan) {
  LocalizeResult result;
  // Prediction from odometry: T_map_sensor(i) = T_map_sensor(i-1) * T_odom(i-1)^-1 T_odom(i).
  Pose2 guess = T_map_sensor_;
  const bool have_odometry = config_.use_odometry && scan.T_odom_sensor.has_value();
  bool predicted_from_odometry = false;
  if (have_odometry) {
    if (last_odom_) {
      guess = T_map_sensor_ * Between(*last_odom_, *scan.T_odom_sensor);
      predicted_from_odometry = true;
    }
    last_odom_ = scan.T_odom_sensor;
  }
  result.T_map_sensor_guess = guess;
  result.T_map_sensor = guess;
  result.prealignment.T_map_sensor = guess;

  if (grid.empty()) {
    result.seeded = true;
    result.integrate = true;
    T_map_sensor_ = guess;
    return result;
  }

  const std::vector<Eigen::Vector2d> points = ScanToPoints(scan, config_.match_max_range_m);
  const VirtualScan model = Raycast(grid, guess, modelGeometry(scan.geometry), config_.raycast);
  RegistrationConfig rc = config_.registration;
  const bool predicted = have_odometry && predicted_from_odometry;
  if (!predicted) {
    rc.prior_sigma_translation_m = config_.no_odometry_sigma_translation_m;
    rc.prior_sigma_rotation_rad = config_.no_odometry_sigma_rotation_rad;
  }
  // With odometry the prediction is usually inside ICP's basin: register from it first and
  // search only when that does not hold up.
  bool search = config_.use_correlative;
  bool registered = false;
  if (predicted && search && config_.icp_first) {
    result.registration = RegisterPointToLine(points, model, guess, rc);
    registered = true;
    search = !result.registration.accepted ||
             result.registration.inlier_ratio < config_.icp_first_min_inlier_ratio;
  }
  if (search) {
    CorrelativeConfig cc = config_.correlative;
    if (!predicted) {
      cc.window_translation_m = config_.no_odometry_window_translation_m;
      cc.window_rotation_rad = config_.no_odometry_window_rotation_rad;
      cc.prior_sigma_translation_m = config_.no_odometry_sigma_translation_m;
      cc.prior_sigma_rotation_rad = config_.no_odometry_sigma_rotation_rad;
    }
    result.prealignment = MatchCorrelative(points, model, guess, cc);
    const Registration searched = RegisterPointToLine(points, model, result.prealignment.T_map_sensor, rc);
    // After icp_first, keep the first registration when the searched one is no better.
    if (!registered || !result.registration.accepted ||
        (searched.accepted && searched.inliers > result.registration.inliers)) {
      result.registration = searched;
    }
  } else if (!registered) {
    result.registration = RegisterPointToLine(points, model, guess, rc);
  }
  if (result.registration.accepted) {
    result.T_map_sensor = result.registration.T_map_sensor;
  }
  T_map_sensor_ = result.T_map_sensor;

  if (result.registration.accepted) {
    if (!last_integrated_) {
      result.integrate = true;
    } else {
      const Pose2 moved = Between(*last_integrated_, result.T_map_sensor);
      result.integrate = std::hypot(moved.x, moved.y) >= config_.integrate_min_translation_m ||
                         std::abs(std::sin(moved.theta)) >= config_.integrate_min_rotation_rad;
    }
  }
  return result;
}

}  // namespace tsdslam::slam
