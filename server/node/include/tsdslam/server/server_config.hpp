#pragma once
// Settings of tsdslam-server: its own (section `server`), the robots known in advance (section
// `robots`), and the SLAM core's (every other section, see deploy/tsdslam.yaml). Every key has a
// default; unknown sections or keys and bad values are errors naming the file, line and key.

#include <optional>
#include <string>
#include <vector>

#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/slam/slam_config.hpp"

namespace tsdslam::server {

/// A robot known before it speaks (from the config) or from its announce.
struct RobotConfig {
  std::string name;
  /// Its sensor's pose in the map when it starts; none: the map origin.
  std::optional<slam::Pose2> T_map_sensor_start;
  /// The robot's odometry when it was at T_map_sensor_start (a re-announce): its first scan is
  /// predicted from there; none: the first scan is taken at T_map_sensor_start.
  std::optional<slam::Pose2> T_odom_sensor_start;
  double footprint_half_size_m = 0.3;
  /// false: the server follows its odometry only and never integrates its scans.
  bool slam_enabled = true;
};

/// A ROS 2 robot known in advance (server.ros2.robots). Its ROS 2 namespace names it in tsdslam.
struct Ros2RobotConfig {
  /// The robot's topics are rt/<ns>/scan, odom, initialpose (in) and pose (out); ns is a robot
  /// name (1 to 31 characters of [A-Za-z0-9_-], no '/').
  std::string ns;
  /// Pose of its base_link in the map when it starts; none: from rt/<ns>/initialpose, or (when
  /// none comes within server.ros2.initialpose_wait_s) the server's choice, as for an announce
  /// without a start pose.
  std::optional<slam::Pose2> T_map_base_start;
  /// The static transform base_link -> laser frame (the scan's header.frame_id): the laser's pose
  /// in base_link. Odometry (of base_link) is moved by it into the laser frame that SLAM tracks.
  slam::Pose2 T_base_laser;
  /// Child frame of the map -> odom transform published on rt/tf; empty: the odometry's
  /// header.frame_id, or "<ns>/odom" before any odometry.
  std::string odom_frame;
  double footprint_half_size_m = 0.3;
};

/// The ROS 2 bridge (server/ros2): ROS 2 robots and tools meet the server on the wire, no ROS
/// installed. Off by default.
struct Ros2Config {
  bool enabled = false;
  /// Robots that publish sensor_msgs/msg/LaserScan on rt/<ns>/scan join by themselves (with the
  /// identity as base_link -> laser); false: only `robots`.
  bool discover = true;
  /// The fixed frame of poses, the map and the map -> odom transforms.
  std::string map_frame = "map";
  /// A scan newer than the newest odometry waits this long for a sample after its stamp.
  double odom_wait_s = 0.1;
  /// Odometry is interpolated only between samples at most this far apart ...
  double odom_max_gap_s = 0.5;
  /// ... or, after odom_wait_s, the newest sample is held for a scan at most this much newer;
  /// otherwise the scan goes to SLAM without odometry.
  double odom_max_age_s = 0.1;
  /// A robot without a configured start pose waits this long after its first scan for
  /// rt/<ns>/initialpose before it starts without one (0: it starts at once).
  double initialpose_wait_s = 0.0;
  /// map -> odom transforms are stamped this far after the scan they come from (as slam_toolbox's
  /// transform_timeout), so tf lookups of newer sensor data do not extrapolate into the future.
  double tf_lead_s = 0.2;
  /// rt/map (the whole grid each time) goes out at most this often (0: after every map
  /// publication of the server); for large maps on a busy LAN.
  double map_min_period_s = 0.0;
  std::vector<Ros2RobotConfig> robots;

  /// Empty when valid, else "server.ros2.key: reason".
  std::string validate() const;
};

struct ServerConfig {
  /// DDS domain of all tsdslam traffic.
  uint32_t domain_id = 0;
  /// Cyclone DDS configuration file (e.g. deploy/lan.xml); empty: the CYCLONEDDS_URI variable.
  std::string dds_config_path;
  /// Per-topic QoS: lan, radio or jammed.
  std::string link_profile = "lan";
  /// How often changed map tiles are published (the paper's grid thread; ohm_tsd_slam: 0.5 Hz).
  double map_publish_rate_hz = 0.5;
  /// Poses per sample for robots scanning faster than 25 Hz (0: by profile, 1 on lan, 2 on radio
  /// and jammed: halves the downlink's per-datagram overhead for one scan period of delay).
  int pose_batch = 0;
  /// A robot that sends no scan for this long is reported lost (its status); when it comes back
  /// its pose is bridged with its odometry and it re-localizes before integrating again.
  double silent_after_s = 2.0;
  /// How often robot status is published.
  double status_rate_hz = 1.0;
  /// Localized scans waiting for integration; beyond this a scan is not integrated (counted).
  int mapping_queue_capacity = 32;
  /// Before localizing a robot's scan, wait up to this long for its previous scan's integration
  /// (0: never wait), so that each robot localizes against a map holding its own last scan.
  int own_integration_wait_ms = 20;
  /// Robots not in `robots` may join by announcing themselves.
  bool accept_announced_robots = true;
  /// A scan stamped this far ahead of the robot's previous one starts a new run of its scans (a
  /// pause or a blackout): the robot re-localizes before it writes into the map again.
  double max_stamp_jump_s = 60.0;
  /// Where the map (map.pgm, map.yaml, map.png) and trajectories (NAME.tum) go on shutdown; a
  /// `save map` command writes only under it.
  std::string output_dir = "tsdslam-out";
  /// A snapshot (map, robots, trajectories) is written this often and at shutdown (0: only at
  /// shutdown); tsdslam-server --resume DIR restores it.
  double snapshot_interval_s = 10.0;
  /// Where snapshots go; empty: output_dir.
  std::string snapshot_dir;
  /// After corrections, the published map is rebuilt from every node at its corrected pose at
  /// most this often (new scans join it at once; the tracking map is corrected at once).
  double map_rebuild_interval_s = 5.0;
  /// When no robot has added a graph node for this long, the nodes made since the last
  /// refinement are refined (slam.refinement) and the correction published, so a resting team
  /// sees the final map (and shutdown has nothing left to change). 0: only at shutdown.
  double refine_after_idle_s = 3.0;
  /// Refuse to start unless the Cyclone config has a <Security> section whose files all exist
  /// (true in make-pki.sh's secure profile): a config without it would run open, silently.
  bool require_security = false;
  /// The web view's listening address "[ADDR:]PORT" (ADDR defaults to 127.0.0.1; PORT 0: any
  /// free port); empty: no web view. Any other address than loopback lets every host that
  /// reaches it see the map and poses and save the map, with no authentication.
  std::string http;
  std::vector<RobotConfig> robots;
  /// The ROS 2 bridge (tsdslam-server --ros2).
  Ros2Config ros2;
  /// The SLAM core's settings. Refinement runs when the robots rest (refine_after_idle_s) and
  /// when the server writes its outputs after shutting down. Keys server.founding_window_s,
  /// server.join_min_accepted_scans and server.rejoin_min_correction_* set slam.tracker's. Unlike tsdslam-offline, whose only output is the final trajectory, the
  /// server has robots receiving poses as it goes: corrections reach tracking (and so those
  /// poses) only when a robot's map around it is off by more than 0.3 m / 0.06 rad, or has moved
  /// by more than 1 m / 0.2 rad, and a node made within 0.3 m of an older one lets its scan go
  /// (ServerSlamDefaults).
  slam::SlamConfig slam = ServerSlamDefaults();

  static slam::SlamConfig ServerSlamDefaults() {
    slam::SlamConfig c;
    c.loop_closure.apply_min_correction_m = 1.0;
    c.loop_closure.apply_min_correction_rad = 0.2;
    c.loop_closure.rebuild_min_correction_m = 0.3;
    c.loop_closure.rebuild_min_correction_rad = 0.06;
    // Robots that patrol mapped ground for hours: the nodes that keep their scans follow the
    // area mapped, not the time driven.
    c.loop_closure.covered_radius_m = 0.3;
    return c;
  }

  /// Empty when valid, else "key: reason".
  std::string validate() const;

};

/// Where the web view listens.
struct HttpListen {
  std::string address = "127.0.0.1";
  int port = 0;
};
/// Parses "[ADDR:]PORT" (ADDR: an IPv4 address or a host name; PORT 0..65535). Empty string
/// returned in *why when it parses, else the reason.
HttpListen ParseHttpListen(const std::string& text, std::string* why);

/// Applies a YAML document over config. Throws std::runtime_error naming `source` (what the text
/// came from), the line and the key on an unknown section or key or a bad value, or the reason
/// when the config is not valid.
void ApplyServerYaml(const std::string& yaml_text, ServerConfig* config, const std::string& source = "config");
/// Reads a config file over the defaults; throws std::runtime_error naming the file on error.
ServerConfig LoadServerConfig(const std::string& path);
/// The config as commented YAML (deploy/server.yaml is this output of the defaults).
std::string ServerConfigToYaml(const ServerConfig& config);

}  // namespace tsdslam::server
