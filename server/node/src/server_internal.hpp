#pragma once
// The server's private parts, shared by its .cpp files (server.cpp: receiving, tracking and
// mapping; server_global.cpp: the global SLAM thread; server_outputs.cpp: the grid thread, map
// export, status, files and snapshots; server_snapshot.cpp: the pose graph in snapshots).

#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <spdlog/spdlog.h>

#include "tsdslam/dds/qos.hpp"
#include "tsdslam/dds/wire.hpp"
#include "tsdslam/io/map_io.hpp"
#include "tsdslam/io/map_tiles.hpp"
#include "tsdslam/server/audit.hpp"
#include "tsdslam/server/scan_admission.hpp"
#include "tsdslam/server/server.hpp"

namespace tsdslam::server {

using Clock = std::chrono::steady_clock;

inline double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Logs at most one message per key and second; counts what it swallowed.
class RateLimitedLog {
 public:
  template <typename... Args>
  void warn(const std::string& key, const char* fmt, const Args&... args) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& entry = last_[key];
    const auto now = Clock::now();
    if (entry.second != Clock::time_point{} && now - entry.second < std::chrono::seconds(1)) {
      ++entry.first;
      return;
    }
    const int suppressed = entry.first;
    entry = {0, now};
    spdlog::warn(fmt::runtime(fmt), args...);
    if (suppressed > 0) spdlog::warn("({} similar messages suppressed)", suppressed);
  }

 private:
  std::mutex mutex_;
  std::unordered_map<std::string, std::pair<int, Clock::time_point>> last_;
};

RateLimitedLog& RejectLog();

// Wire state constant of a tracking state.
uint8_t WireState(slam::TrackingState state);

struct Server::Dds {
  Dds(const ServerConfig& config, const std::string& participant_config);
  dds::LinkProfile profile;
  dds::Participant participant;
  dds::Topic<tsdslam_wire_LaserScan> scan_topic;
  dds::Topic<tsdslam_wire_RobotPoses> pose_topic;
  dds::Topic<tsdslam_wire_MapInfo> info_topic;
  dds::Topic<tsdslam_wire_MapTile> tile_topic;
  dds::Topic<tsdslam_wire_RobotStatus> status_topic;
  dds::Topic<tsdslam_wire_Announce> announce_topic;
  dds::Topic<tsdslam_wire_Command> command_topic;
  // Robots write scans and announces in their own partition "robot/<name>"; a sample whose
  // writer's partition is not that of the robot it names is rejected (with DDS Security, the
  // partition is granted per identity, so no robot can speak for another).
  dds::Entity robots_subscriber;
  dds::Reader<tsdslam_wire_LaserScan> scan_reader;
  dds::Reader<tsdslam_wire_Announce> announce_reader;
  dds::Reader<tsdslam_wire_Command> command_reader;
  CommandAudit commands;  // answers and logs every command with its sender
  dds::Writer<tsdslam_wire_MapInfo> info_writer;
  dds::Writer<tsdslam_wire_MapTile> tile_writer;
  dds::Writer<tsdslam_wire_RobotStatus> status_writer;
  dds::WaitSet waitset;
  dds::GuardCondition wake;
  // What was last published per tile (grid thread only).
  io::TileDiffer tiles;
  uint32_t map_round = 0;
  // The partition and identity of each writer seen (receive thread only).
  const dds::MatchedWriter& matchedWriter(dds_entity_t reader, dds_instance_handle_t handle);
  std::map<dds_instance_handle_t, dds::MatchedWriter> matched_writers;
};

// A tracked scan on its way to the map: integrated by the mapping thread, or (probe) only
// handed on to the global SLAM as a lost robot's failed scan.
struct Server::MappingItem {
  Robot* robot = nullptr;
  slam::LaserScan scan;
  slam::Pose2 T_grid_sensor;  // in the grid frame of `epoch`
  uint32_t epoch = 0;
  int64_t item = 0;  // the robot's forwarded scans so far (its index in node_of_item_)
  bool node = false;   // a graph node too (LoopClosureConfig::node_min_*), not only integrated
  bool probe = false;
  slam::LocalizeResult localize;
  int failed = 0;  // the robot's scans that counted as lost since its last forwarded one
};

// An integrated scan (or a probe) for the global SLAM, in the grid frame of `epoch`.
struct Server::NodeItem {
  Robot* robot = nullptr;
  int64_t item = 0;
  uint32_t epoch = 0;
  slam::Pose2 T_grid_sensor;
  slam::LaserScan scan;        // as received
  slam::LaserScan integrated;  // smoothed as integration saw it
  std::vector<uint8_t> excluded;
  bool probe = false;
  slam::LocalizeResult localize;
  int failed = 0;
};

// The graph node of a robot's item (-1: none), from the nodes its items became.
inline int NodeOfItem(const std::vector<int>& nodes_of_items, int64_t item) {
  return item >= 0 && static_cast<size_t>(item) < nodes_of_items.size() ? nodes_of_items[static_cast<size_t>(item)] : -1;
}

struct Server::Robot {
  Robot(const RobotConfig& c, int i, const AdmissionConfig& admission_config) : config(c), index(i), admission(admission_config) {}
  RobotConfig config;
  int index;                 // in the global SLAM and in corrections' moves
  ScanAdmission admission;   // guarded by the server's admission_mutex_

  // Guarded by mutex.
  std::mutex mutex;
  std::condition_variable cv;
  struct Pending {
    slam::LaserScan scan;
    uint32_t seq = 0;
    Clock::time_point received;
  };
  std::optional<Pending> pending;
  bool busy = false;
  bool stop = false;
  int integrations_pending = 0;  // this robot's scans queued or being integrated
  int64_t items_settled = 0;     // forwarded scans the global SLAM has taken in (loop search done)
  bool slam_enabled = true;
  std::optional<slam::Pose2> pose_override;  // map frame; applied by the localize thread before its next scan
  uint8_t state = tsdslam_wire_STATE_WAITING;
  bool has_pose = false;
  slam::Pose2 T_map_sensor;  // the last answer
  RobotCounters counters;
  // One entry per answered scan: the answer, and where it lies from the node its last
  // integrated scan became (so that the written trajectory follows every correction).
  struct Answered {
    double stamp_s;
    slam::Pose2 T_map_sensor;
    int64_t anchor_item;  // -1: none
    slam::Pose2 T_anchor_sensor;
  };
  std::vector<Answered> trajectory;
  // The robot's last graph node is covered (global thread writes, localize thread reads): the
  // next node comes at LoopClosureConfig::covered_node_min_*.
  std::atomic<bool> last_node_covered{false};
  std::optional<Clock::time_point> last_received;
  bool silent = false;
  std::optional<slam::Pose2> resume_odom;     // odometry to bridge from (restored, or back from silence)
  std::optional<slam::Pose2> last_scan_odom;  // written by the localize thread
  // The next scan begins a run of the robot's stream (ScanAdmission): the tracker re-joins,
  // bridged with odometry when the odometry frame carried over (the same client).
  bool new_run = false;
  bool new_run_same_odometry = false;

  // Localize thread only.
  std::optional<slam::RobotTracker> tracker;
  uint32_t epoch = 0;  // the grid frame the tracker's pose is in
  int64_t next_item = 0;
  int64_t anchor_item = -1;
  slam::Pose2 T_grid_anchor;
  std::optional<slam::Pose2> T_grid_last_forwarded;
  int failed_since_item = 0;
  std::vector<tsdslam_wire_PoseEntry> pose_batch;
  std::optional<Clock::time_point> last_scan_time;

  dds::Entity publisher;
  std::unique_ptr<dds::Writer<tsdslam_wire_RobotPoses>> pose_writer;
  std::thread thread;
};

}  // namespace tsdslam::server
