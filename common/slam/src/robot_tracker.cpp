#include "tsdslam/slam/robot_tracker.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

namespace tsdslam::slam {

namespace {

const LocalizerConfig& Checked(const LocalizerConfig& config, const TrackerConfig& tracker) {
  if (auto why = config.validate(); !why.empty()) throw std::invalid_argument("localizer: " + why);
  if (auto why = tracker.validate(); !why.empty()) throw std::invalid_argument("tracker: " + why);
  return config;
}

}  // namespace

const char* TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kWaiting: return "waiting";
    case TrackingState::kJoining: return "joining";
    case TrackingState::kTracking: return "tracking";
    case TrackingState::kLost: return "lost";
    case TrackingState::kSlamOff: return "slam-off";
  }
  return "?";
}

std::string TrackerConfig::validate() const {
  if (join_min_accepted_scans < 0) return "join_min_accepted_scans must not be negative";
  if (!(rejoin_min_correction_m >= 0.0) || !(rejoin_min_correction_rad >= 0.0)) {
    return "rejoin_min_correction_m and rejoin_min_correction_rad must not be negative";
  }
  if (!(founding_window_s >= 0.0)) return "founding_window_s must not be negative";
  return {};
}

RobotTracker::RobotTracker(const LocalizerConfig& localizer, const TrackerConfig& config,
                           const FootprintFilterConfig& footprint, const std::optional<Pose2>& T_grid_sensor_start,
                           bool slam_enabled)
    : localizer_config_(Checked(localizer, config)),
      config_(config),
      footprint_(footprint),
      localizer_(localizer, T_grid_sensor_start.value_or(Pose2::Identity())),
      slam_enabled_(slam_enabled),
      has_pose_(T_grid_sensor_start.has_value()) {}

void RobotTracker::setPose(const Pose2& T_grid_sensor) {
  localizer_ = Localizer(localizer_config_, T_grid_sensor);
  has_pose_ = true;
  accepted_in_row_ = 0;
  dead_reckoning_odom_.reset();
  bridge_from_.reset();
}

void RobotTracker::correct(const Pose2& T_grid_node_old, const Pose2& T_grid_node_new) {
  const Pose2 T_node_sensor = Between(T_grid_node_old, localizer_.pose());
  localizer_.setPose(T_grid_node_new * T_node_sensor);
  localizer_.markIntegrated(T_grid_node_new);
}

void RobotTracker::startRun(const std::optional<Pose2>& T_odom_sensor_last) {
  // A robot that never joined keeps joining as before (and may still found the map).
  if (scans_seen_ == 0) return;
  localizer_ = Localizer(localizer_config_, localizer_.pose());
  joined_ = false;
  accepted_in_row_ = 0;
  bridge_from_ = T_odom_sensor_last;
  dead_reckoning_odom_.reset();  // the bridge (or nothing) carries the pose to the next scan
}

void RobotTracker::setSlamEnabled(bool enabled) { slam_enabled_ = enabled; }

TrackResult RobotTracker::track(const TsdGrid& grid, const LaserScan& scan, const std::vector<RobotFootprint>& others,
                                bool may_found, double lost_min_contradiction_ratio, double lost_max_inlier_ratio) {
  TrackResult result;
  if (bridge_from_ && scan.T_odom_sensor) {
    // Back after a silence or a restart: predict across it with the odometry.
    const Pose2 predicted = localizer_.pose() * Between(*bridge_from_, *scan.T_odom_sensor);
    localizer_ = Localizer(localizer_config_, predicted);
    accepted_in_row_ = 0;
  }
  bridge_from_.reset();
  if (!slam_enabled_) {
    // Dead reckoning from the last pose; the localizer restarts from it when SLAM resumes.
    Pose2 pose = localizer_.pose();
    if (scan.T_odom_sensor) {
      if (dead_reckoning_odom_) pose = pose * Between(*dead_reckoning_odom_, *scan.T_odom_sensor);
      dead_reckoning_odom_ = scan.T_odom_sensor;
    }
    localizer_.setPose(pose);
    result.T_grid_sensor = pose;
    result.state = TrackingState::kSlamOff;
    return result;
  }
  if (dead_reckoning_odom_) {
    // SLAM was off: restart localization from the dead-reckoned pose.
    localizer_ = Localizer(localizer_config_, localizer_.pose());
    dead_reckoning_odom_.reset();
    accepted_in_row_ = 0;
  }
  const bool founding = may_found && scans_seen_ == 0 && has_pose_;
  ++scans_seen_;

  // Beams ending on another robot are not matched either: a robot passing close by would pull
  // the registration along with it.
  LaserScan masked;
  const LaserScan* to_localize = &scan;
  if (!others.empty()) {
    on_robots_.assign(scan.ranges_m.size(), 0);
    result.beams_on_robots = MarkBeamsOnRobots(scan, localizer_.pose(), others, footprint_, &on_robots_);
    if (result.beams_on_robots > 0) {
      masked = scan;
      for (size_t i = 0; i < on_robots_.size(); ++i) {
        if (on_robots_[i] != 0) masked.ranges_m[i] = std::numeric_limits<float>::infinity();
      }
      to_localize = &masked;
    }
  }
  static const TsdGrid kEmptyGrid;
  result.localize = localizer_.localize(founding ? kEmptyGrid : grid, *to_localize);
  const LocalizeResult& localized = result.localize;
  const Registration& reg = localized.registration;
  result.T_grid_sensor = localized.T_map_sensor;
  has_pose_ = true;
  bool failed_registration = false;
  if (localized.seeded) {
    joined_ = true;
  } else if (reg.accepted) {
    const Pose2 correction = Between(localized.T_map_sensor_guess, localized.T_map_sensor);
    const bool relocalized = (config_.rejoin_min_correction_m > 0.0 &&
                          std::hypot(correction.x, correction.y) > config_.rejoin_min_correction_m) ||
                         (config_.rejoin_min_correction_rad > 0.0 &&
                          std::abs(correction.theta) > config_.rejoin_min_correction_rad);
    if (relocalized) {
      rejoining_ = joined_;  // a robot that never joined keeps joining
      accepted_in_row_ = 0;
    } else {
      ++accepted_in_row_;
      if (accepted_in_row_ >= config_.join_min_accepted_scans) {
        joined_ = true;
        rejoining_ = false;
      }
    }
    if (std::abs(reg.information.determinant()) > 1e-12) result.covariance = reg.information.inverse();
  } else {
    accepted_in_row_ = 0;
    failed_registration = true;
  }
  const bool contradicted = lost_min_contradiction_ratio > 0.0 && reg.inlier_ratio < lost_max_inlier_ratio &&
                            localized.contradiction_ratio > lost_min_contradiction_ratio;
  result.failed = !localized.seeded && (!reg.accepted || contradicted);
  result.state = !joined_ ? TrackingState::kJoining
                 : failed_registration ? TrackingState::kLost
                 : rejoining_ ? TrackingState::kJoining
                              : TrackingState::kTracking;
  result.integrate = joined_ && !rejoining_ && localized.integrate;
  return result;
}

}  // namespace tsdslam::slam
