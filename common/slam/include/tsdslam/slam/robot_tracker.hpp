#pragma once
// One robot's tracking (the paper's ThreadLocalize, Algorithm 1 lines 2-4, with the rules around
// it): localization against the shared grid, its state (joining, tracking, lost, SLAM off), the
// beams on other robots kept out of the registration, re-localization from a given pose, a
// downtime bridged with odometry, and corrections of the map's frame. The server runs one per
// robot on its localize thread; the offline pipeline (SequentialSlam) runs them in turn. Poses are
// in the grid's frame (see GlobalSlam: the map's frame moves against the grid's with loop
// closures). Pure: no threads, no logging.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "tsdslam/slam/footprint_filter.hpp"
#include "tsdslam/slam/localizer.hpp"
#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/slam/scan.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::slam {

enum class TrackingState : uint8_t {
  kWaiting,   // no scan yet
  kJoining,   // localizing in a map it did not found, not yet writing into it
  kTracking,  // registered, writing into the map
  kLost,      // the last registration failed
  kSlamOff,   // dead reckoning with odometry, nothing written
};
const char* TrackingStateName(TrackingState state);

struct TrackerConfig {
  /// A robot that did not found the map writes into it only after this many accepted
  /// registrations in a row (a robot joining late at a wrong pose must not draw over the map).
  int join_min_accepted_scans = 3;
  /// Robots with a known start pose whose first scan comes within this long after the map's
  /// first scan found the map with it: their first scan is integrated at the start pose without
  /// matching (robots switched on together). Later robots localize in the map first.
  double founding_window_s = 1.0;
  /// A registration that turns the pose more than rejoin_min_correction_rad (or moves it farther
  /// than rejoin_min_correction_m) from its prediction (the odometry's, or the motion model's)
  /// re-localized the robot rather than tracked it: a slipped heading, a wheel off the floor. Its
  /// scan is not integrated, and the robot writes again only after join_min_accepted_scans
  /// registrations in a row within these (state joining meanwhile): the first match after a
  /// slip can settle half-way, at an angle, and would draw a rotated copy of the room into the
  /// map. On intel, aces and csail-raw tracking never turns the pose more than 0.1 rad from its
  /// prediction. The translation bound is off by default: at 0.25 m it held back the scans of
  /// aces' robot coming back to mapped ground, and `ctest -L accuracy` failed on aces. 0: off.
  double rejoin_min_correction_m = 0.0;
  double rejoin_min_correction_rad = 0.1;

  std::string validate() const;
};

struct TrackResult {
  LocalizeResult localize;  // meaningful only when SLAM is on
  TrackingState state = TrackingState::kWaiting;
  Pose2 T_grid_sensor;  // the answer
  /// Of the answer: the registration's inverse information when it was accepted, else unit.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  /// Integrate the scan at T_grid_sensor now (the caller then calls markIntegrated).
  bool integrate = false;
  /// Counts as evidence of being lost (LoopClosureConfig::lost_*): the registration failed, or
  /// it fit poorly while contradicting the map.
  bool failed = false;
  /// Beams that end on another robot, left out of the registration.
  int beams_on_robots = 0;
};

class RobotTracker {
 public:
  /// T_grid_sensor_start: where the robot starts (none: the origin, an unknown start).
  /// Throws std::invalid_argument when a config is invalid.
  RobotTracker(const LocalizerConfig& localizer, const TrackerConfig& config,
               const FootprintFilterConfig& footprint, const std::optional<Pose2>& T_grid_sensor_start,
               bool slam_enabled);

  /// Tracks one scan against the grid (read only). others: the other robots' footprints in the
  /// grid's frame (their beams stay out of the registration). may_found: the robot may seed the
  /// map at its pose (robots switched on together at known poses found the map together), so
  /// its first scan is not matched against what the others wrote meanwhile.
  /// lost_min_contradiction_ratio / lost_max_inlier_ratio: see LoopClosureConfig (0: only
  /// failed registrations count as lost).
  TrackResult track(const TsdGrid& grid, const LaserScan& scan, const std::vector<RobotFootprint>& others,
                    bool may_found, double lost_min_contradiction_ratio = 0.0, double lost_max_inlier_ratio = 0.0);
  /// Records that the scan was integrated at T_grid_sensor (motion gating).
  void markIntegrated(const Pose2& T_grid_sensor) { localizer_.markIntegrated(T_grid_sensor); }

  /// Re-localizes from this pose from the next scan on (an operator's pose, or a start).
  void setPose(const Pose2& T_grid_sensor);
  /// Moves the pose as a map correction moved the robot's last node from T_grid_node_old to
  /// T_grid_node_new (the pose keeps its offset from that node); the next integration is gated
  /// from the node's new pose.
  void correct(const Pose2& T_grid_node_old, const Pose2& T_grid_node_new);
  /// Moves the pose (and the last integrated pose) into another frame of the grid: T_new_old
  /// carries poses of the old frame into the new one (a rebuilt grid, for a robot without a node).
  void moveFrame(const Pose2& T_new_old) { localizer_.moveFrame(T_new_old); }
  /// SLAM on or off. Off, the pose follows the odometry; back on, localization restarts from it.
  void setSlamEnabled(bool enabled);
  /// Bridges a silence or a restart: the next scan is predicted from the pose and the odometry
  /// between T_odom_sensor_last and the scan's.
  void bridgeFrom(const Pose2& T_odom_sensor_last) { bridge_from_ = T_odom_sensor_last; }
  /// A new run of the robot's scans (its client restarted, or a long pause): localization
  /// restarts from the last pose, bridged with odometry from T_odom_sensor_last when the
  /// odometry frame carried over (none: a new odometry frame), and the robot joins again
  /// (join_min_accepted_scans accepted in a row) before it writes into the map.
  void startRun(const std::optional<Pose2>& T_odom_sensor_last);

  const Pose2& pose() const { return localizer_.pose(); }
  bool slamEnabled() const { return slam_enabled_; }
  bool joined() const { return joined_; }
  bool hasPose() const { return has_pose_; }
  uint64_t scansSeen() const { return scans_seen_; }

 private:
  LocalizerConfig localizer_config_;
  TrackerConfig config_;
  FootprintFilterConfig footprint_;
  Localizer localizer_;
  bool slam_enabled_ = true;
  bool has_pose_ = false;
  bool joined_ = false;
  bool rejoining_ = false;  // relocalized (TrackerConfig::rejoin_min_correction_*): not writing
  int accepted_in_row_ = 0;
  uint64_t scans_seen_ = 0;
  std::optional<Pose2> dead_reckoning_odom_;  // while SLAM is off: the last scan's odometry
  std::optional<Pose2> bridge_from_;
  std::vector<uint8_t> on_robots_;  // scratch
};

}  // namespace tsdslam::slam
