#pragma once
// The robot side of tsdslam: a small library a robot's own C++ code links to send its scans (with
// odometry when it has it) and receive its own poses. It announces the robot on construction
// (reliable, transient local, so a server started later still learns of it) and refreshes the
// announce with its latest pose while it is tracked (see reannounce_interval_s), writes scans best
// effort, and reads poses only from the robot's own partition, so other robots' poses never
// reach it.
//
// Thread safety: publishScan may be called from any one thread; the pose callback runs on the
// client's own receive thread; latestPose and counters may be called from any thread.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "tsdslam/client/rate_controller.hpp"
#include "tsdslam/io/map_tiles.hpp"
#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/slam/occupancy_grid.hpp"
#include "tsdslam/slam/scan.hpp"

namespace tsdslam::client {

struct ClientConfig {
  std::string robot;  // 1-31 characters of [A-Za-z0-9_-]
  uint32_t domain_id = 0;
  /// Cyclone DDS XML text or file:// URI of the robot's own; empty: the CYCLONEDDS_URI variable.
  std::string dds_config;
  /// lan, radio or jammed (per-topic QoS).
  std::string link_profile = "lan";
  /// Sensor geometry announced to the server (scans must match its beam count).
  slam::ScanGeometry geometry;
  double footprint_half_size_m = 0.3;
  /// Where the robot's sensor is in the map when it starts; none: the map origin.
  std::optional<slam::Pose2> T_map_sensor_start;
  bool slam_enabled = true;
  /// Compact range encoding (io/range_codec.hpp); false: 2 bytes per beam.
  bool compact_ranges = true;
  /// Adaptive scan rate for offerScan (rate_controller.hpp): when poses come back late or missing
  /// the rate drops, down to rate.min_rate_hz; when the link is clear it grows back. The server
  /// bridges the gaps with odometry (its prediction spans however many scans were skipped).
  RateControlConfig rate;
  /// The announce (reliable, transient local) is re-written at most this often with the robot's
  /// latest tracked pose and the odometry of that scan, so a server that starts afresh (killed and
  /// restarted without --resume) places the robot where it is, in the same map frame, not at
  /// T_map_sensor_start. A server that knows the robot keeps its own pose. 0: announce once.
  double reannounce_interval_s = 1.0;
};

/// A pose the server sent for one of this robot's scans.
struct PoseUpdate {
  uint32_t scan_seq = 0;
  /// The stamp of that scan (from this client's record of what it sent; NaN when too old).
  double scan_stamp_s = 0.0;
  slam::Pose2 T_map_sensor;
  /// Diagonal: the worst horizontal variance twice, then the heading variance.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  uint8_t state = 0;  // wire STATE_* (see tsdslam::dds::StateName)
  /// Corrections of the shared map so far (loop closures): when it changes, the robot's earlier
  /// poses moved too, and a robot that keeps its own path can re-anchor it on this pose.
  uint32_t corrections = 0;
  /// Local time from publishScan of that scan to the pose's arrival; NaN when unknown.
  double latency_s = 0.0;
};

struct ClientCounters {
  uint64_t scans_sent = 0;
  uint64_t poses_received = 0;
  uint64_t poses_for_other_robots = 0;  // should stay 0: partitions keep them away
};

class RobotClient {
 public:
  /// Creates the DDS entities and announces the robot. Throws std::invalid_argument for a bad
  /// config, dds::DdsError when DDS fails.
  explicit RobotClient(const ClientConfig& config);
  ~RobotClient();
  RobotClient(const RobotClient&) = delete;
  RobotClient& operator=(const RobotClient&) = delete;

  /// Sends one scan (its odometry too when set); returns its sequence number.
  uint32_t publishScan(const slam::LaserScan& scan);
  /// Sends the scan when the adaptive rate allows it (see ClientConfig); returns whether it did.
  bool offerScan(const slam::LaserScan& scan);
  /// The adaptive controller's current rate (Hz; infinite until it first throttles).
  double currentRateHz() const;
  /// Called on the client's thread for each pose received.
  void onPose(std::function<void(const PoseUpdate&)> callback);
  std::optional<PoseUpdate> latestPose() const;
  ClientCounters counters() const;
  /// Waits until a server's scan reader and pose writer are matched (discovery done).
  bool waitForServer(double timeout_s) const;
  const ClientConfig& config() const { return config_; }

 private:
  struct Dds;
  void receiveLoop();
  /// Writes the announce; with a start pose (and the odometry at it) when given.
  void announce(const std::optional<slam::Pose2>& T_map_sensor, const std::optional<slam::Pose2>& T_odom_sensor);

  ClientConfig config_;
  std::unique_ptr<Dds> dds_;
  mutable std::mutex mutex_;
  std::function<void(const PoseUpdate&)> callback_;
  std::optional<PoseUpdate> latest_;
  ClientCounters counters_;
  uint32_t next_seq_ = 0;
  // Adaptive rate (offerScan's thread, under mutex_ where the receive thread also writes).
  RateController rate_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

/// The shared occupancy map, assembled from the server's map tiles (opt-in: it costs the
/// robot's downlink). Tiles are reliable and transient local, so a client that starts late
/// still receives the newest version of every tile. Malformed tiles are dropped and counted.
class MapClient {
 public:
  MapClient(uint32_t domain_id, const std::string& dds_config, const std::string& link_profile);
  ~MapClient();
  MapClient(const MapClient&) = delete;
  MapClient& operator=(const MapClient&) = delete;
  /// Takes the tiles that arrived since the last call; returns how many.
  int poll();
  /// The map assembled so far (cell (0, 0) at the map origin; unknown where no tile came).
  slam::OccupancyGrid map() const;
  int tileCount() const;
  int rejectedTiles() const { return rejected_; }

 private:
  struct Dds;
  std::unique_ptr<Dds> dds_;
  io::TileAssembler tiles_;
  // Tiles that came before the map info (which tells their size), still encoded.
  struct Pending {
    int tx, ty;
    uint32_t version;
    std::vector<uint8_t> encoded;
  };
  std::vector<Pending> pending_;
  int rejected_ = 0;
};

/// The server's answer to one command (tsdslam/command_reply).
struct CommandResult {
  bool sent = false;      // a server was matched and the command written
  bool answered = false;  // the server replied within the timeout
  bool accepted = false;
  std::string detail;     // what the server did, or why it refused
  /// True when the server answered and accepted.
  explicit operator bool() const { return answered && accepted; }
};

/// Operator commands to the server (start / stop SLAM for a robot, set its pose, save the map).
class CommandClient {
 public:
  CommandClient(uint32_t domain_id, const std::string& dds_config, const std::string& link_profile);
  ~CommandClient();
  /// Each waits up to timeout_s for a server and then for its answer.
  CommandResult startSlam(const std::string& robot, const std::optional<slam::Pose2>& pose,
                          double timeout_s = 5.0);
  CommandResult stopSlam(const std::string& robot, double timeout_s = 5.0);
  CommandResult setPose(const std::string& robot, const slam::Pose2& pose, double timeout_s = 5.0);
  /// `name`: empty (the server's output directory) or a relative name under it.
  CommandResult saveMap(const std::string& name, double timeout_s = 5.0);

 private:
  struct Dds;
  CommandResult send(uint8_t kind, const std::string& robot, const std::optional<slam::Pose2>& pose,
                     const std::string& path, double timeout_s);
  std::unique_ptr<Dds> dds_;
  uint32_t next_id_ = 1;
};

}  // namespace tsdslam::client
