#pragma once
// The tsdslam server (the paper's Fig. 2, with live loop closure): robots send scans over DDS;
// one localize thread per robot tracks its newest scan against the shared TSD grid
// (slam::RobotTracker) and answers with a pose on that robot's own partition; one mapping
// thread integrates tracked scans from a bounded FIFO queue; one global SLAM thread makes every
// integrated scan a node of one pose graph over all robots (slam::GlobalSlam), searches for
// loops within and across robots' paths, optimizes and corrects the map; one grid thread
// publishes changed map tiles at a low rate and robot status.
//
// Frames: tracking runs in the grid's frame; answers, trajectories and the published map are in
// the map's frame (the graph's). A correction either moves the grid's frame (T_map_grid) or
// swaps in a grid rebuilt off-lock from the corrected nodes; every correction is an epoch that
// carries each robot's move, which the localize threads apply to their trackers and the mapping
// thread to scans still queued, so no scan is integrated in a stale frame.
//
// Lock discipline: the tracking grid sits behind a writer-preferring reader/writer lock
// (grid_mutex_, with the epoch, T_map_grid and the corrections). Localize threads hold it
// shared for one localization, the mapping thread exclusively for one integration, the global
// thread exclusively only to publish a correction (a new frame or a grid swap: no rebuild under
// the lock). The published map is a second grid (export_mutex_): every node at its graph pose,
// rebuilt in the background after corrections. Robot tables have their own mutex, never held
// while waiting for a grid lock. Order: admission_mutex_ -> robots_mutex_ -> robot->mutex;
// grid_mutex_ -> node_queue_mutex_.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "tsdslam/io/map_tiles.hpp"
#include "tsdslam/io/trajectory_io.hpp"
#include "tsdslam/server/server_config.hpp"
#include "tsdslam/server/shared_mutex.hpp"
#include "tsdslam/server/snapshot.hpp"
#include "tsdslam/slam/footprint_filter.hpp"
#include "tsdslam/slam/global_slam.hpp"
#include "tsdslam/slam/occupancy_grid.hpp"
#include "tsdslam/slam/robot_tracker.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::server {

struct RunStart;  // scan_admission.hpp

/// Rejection reasons counted per robot (the wire's REJECT_* constants index it).
constexpr int kRejectReasons = 6;

/// Counters of one robot (the RobotStatus sample carries the same).
struct RobotCounters {
  uint32_t received = 0;
  uint32_t localized = 0;
  uint32_t integrated = 0;
  uint32_t dropped = 0;       // replaced by a newer scan before its localization
  uint32_t lost = 0;          // sequence gaps
  uint32_t rejected[kRejectReasons] = {};  // by wire REJECT_* reason
  uint32_t registration_failures = 0;
  uint32_t queue_overflows = 0;
  uint32_t loops_closed = 0;       // loops closed from this robot's nodes
  uint32_t loops_with_others = 0;  // of them: against another robot's nodes
  float last_latency_ms = 0.0f;
  uint32_t runs = 0;               // runs of its scan stream (ScanAdmission): 1 + restarts and pauses
  float last_run_gap_s = 0.0f;     // stamp gap before the latest run (robot clock)
};

struct RobotSnapshot {
  std::string name;
  uint8_t state = 0;  // wire STATE_*
  slam::Pose2 T_map_sensor;
  RobotCounters counters;
  /// One pose per answered scan, after every correction so far (with_trajectories).
  io::Trajectory trajectory;
  double footprint_half_size_m = 0.3;
};

/// One pose answer as the server sent it to its robot.
struct PoseEvent {
  std::string robot;
  uint32_t scan_seq = 0;
  double scan_stamp_s = 0.0;
  slam::Pose2 T_map_sensor;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  uint8_t state = 0;  // wire STATE_*
  /// Map corrections (loop closures that moved the map frame) so far; a change tells the robot
  /// that its earlier poses moved too.
  uint32_t corrections = 0;
};

/// A loop closed by the global SLAM, between two places of one robot or of two robots.
struct LoopClosureEvent {
  std::string robot_a, robot_b;  // the older node's robot, the newer node's robot
  double stamp_a_s = 0.0, stamp_b_s = 0.0;
  slam::Pose2 T_map_a, T_map_b;  // the two nodes after the optimization
};

/// Receives what the server publishes, in process (the web view, the ROS 2 bridge). Callbacks
/// run on the server's threads and must return quickly (copy, queue, return).
class ServerObserver {
 public:
  virtual ~ServerObserver() = default;
  /// On the robot's localize thread, after each pose answer was written.
  virtual void onPose(const PoseEvent& /*pose*/) {}
  /// On the grid thread, after the changed tiles (`changed`, map version `version`) went out.
  virtual void onMapTiles(uint32_t /*version*/, const io::MapTileLayout& /*layout*/,
                          const std::vector<io::MapTile>& /*changed*/) {}
  /// On the global SLAM thread, after the optimization that took the loop in.
  virtual void onLoopClosure(const LoopClosureEvent& /*loop*/) {}
};

/// A scan from a source other than the server's own scan reader (e.g. the ROS 2 bridge). It goes
/// through the same admission, counters and tracking as a native robot's scan.
struct ScanSubmission {
  std::string robot;
  slam::LaserScan scan;
  uint32_t seq = 0;  // increments by one per scan of this source
  uint64_t source = 0;  // the source's identity: a new one (a restarted source) starts a new run
};

struct ServerStats {
  std::vector<RobotSnapshot> robots;
  size_t queue_max_depth = 0;
  size_t queue_overflows = 0;
  uint32_t scans_rejected_unknown = 0;  // scans naming no known robot
  uint32_t map_tiles_published = 0;
  uint32_t map_version = 0;
  uint32_t nodes = 0;  // pose-graph nodes
  uint32_t nodes_released = 0;  // of them: covered by an older node, their scans let go
  uint32_t loops_closed = 0;
  uint32_t loops_between_robots = 0;
  uint32_t corrections = 0;  // map corrections (see PoseEvent::corrections)
  uint32_t map_rebuilds = 0;
  std::vector<LoopClosureEvent> recent_loops;  // the last few, oldest first
};

class Server {
 public:
  /// Validates the config (std::invalid_argument with the reason) and sets up nothing else.
  explicit Server(ServerConfig config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Creates the DDS entities and starts the threads. Throws dds::DdsError on DDS failure.
  void start();
  /// Stops every thread (pending scans are not processed). Idempotent.
  void shutdown();
  /// True once every received scan has been localized, the mapping queue is empty, the global
  /// SLAM has taken every node in and the published map holds them all (a rebuild after a
  /// correction comes map_rebuild_interval_s after the last one), within timeout_s (for tests).
  bool waitUntilIdle(double timeout_s);
  /// Writes DIR/map.pgm/.yaml/.png (the whole map at the corrected poses) and DIR/NAME.tum of
  /// every robot (its optimized trajectory); returns the files.
  std::vector<std::string> saveOutputs(const std::string& directory);

  /// Counters and poses of every robot; with_trajectories also their corrected trajectories.
  ServerStats stats(bool with_trajectories = false) const;
  /// Restores a snapshot (map, pose graph, robots, trajectories); call before start(). Restored
  /// robots re-localize from their last pose before they integrate again. Throws
  /// std::runtime_error when the snapshot does not fit the configured grid.
  void restore(const Snapshot& snapshot);
  /// Writes the snapshot file to config.snapshot_dir (or output_dir) now; returns its path.
  std::string writeSnapshot();
  /// Occupancy of the whole map now, in the map's frame (what the tiles carry).
  slam::OccupancyGrid exportMap() const;
  /// The map as last published on DDS (its tiles are version *version_out), empty before the
  /// first publication: what a robot or the web view has at that version.
  slam::OccupancyGrid publishedMap(uint32_t* version_out = nullptr) const;
  /// Registers an observer (not owned; it must outlive the server). Call before start().
  void addObserver(ServerObserver* observer);
  /// Admits a scan as the scan reader would (robot known, geometry, sequence, stamps); false
  /// when it was rejected (logged and counted).
  bool submitScan(ScanSubmission submission);
  /// Adds a robot as an announce would (or, when known, takes its new scan geometry); false when
  /// refused (server.accept_announced_robots off and the robot not configured). After start().
  bool announceRobot(const RobotConfig& config, const slam::ScanGeometry& geometry);

 private:
  struct Robot;
  struct MappingItem;
  struct NodeItem;
  struct Dds;
  // A map correction as the trackers and the mapping queue apply it (see the header comment).
  struct Correction {
    slam::Pose2 T_new_old;  // for a robot without a node: the grid's new frame from its old one
    std::vector<slam::MapCorrection::RobotMove> moves;
  };

  Robot* findRobot(const std::string& name);
  Robot* addRobot(const RobotConfig& config, bool from_announce);
  // Receive thread (server_input.cpp).
  void receiveLoop();
  void handleCommands();
  void handleAnnounces();
  void handleScans();
  void reject(Robot* robot, uint8_t reason, const std::string& robot_name, const std::string& why);
  bool admitScan(Robot* robot, const std::string& name, slam::LaserScan scan, uint32_t seq,
                 std::chrono::steady_clock::time_point received, uint64_t writer);
  // A run of the robot's scans began (robot->mutex held): log, count, re-join (server_runs.cpp).
  void startRun(Robot* robot, const std::string& name, const RunStart& run,
                std::chrono::steady_clock::time_point received);
  // Localize threads.
  void localizeLoop(Robot* robot);
  void answer(Robot* robot, uint32_t seq, std::chrono::steady_clock::time_point received, double stamp_s,
              const slam::Pose2& T_map_sensor, const Eigen::Matrix3d& covariance, uint8_t state, uint32_t epoch);
  /// The pose carried from epoch `from` to the current one for robot `index` (grid_mutex_ held).
  slam::Pose2 toCurrentEpoch(int index, uint32_t from, const slam::Pose2& T_grid_sensor) const;
  // Mapping thread.
  void mappingLoop();
  // Global SLAM thread (server_global.cpp), with global_mutex_ held but for globalLoop.
  void globalLoop();
  void takeNode(NodeItem item, std::deque<NodeItem>* backlog);
  std::deque<int> search_queue_;  // nodes to search loops from, in order (global thread)
  std::vector<Robot*> taken_;      // robots whose items were taken in since the last settle (global thread)
  /// The node an item becomes (-1: none), at T_grid_node, lying in the grid at T_grid_mapped.
  int addToGraph(NodeItem& item, const slam::Pose2& T_grid_node, const slam::Pose2& T_grid_mapped);
  void correctMap(std::deque<NodeItem>* backlog);
  void publishCorrection(Correction correction, const slam::Pose2& T_map_grid);  // grid_mutex_ held
  // Grid thread (server_outputs.cpp).
  void gridLoop();
  void publishMap();
  void publishStatus();
  void checkSilentRobots();
  std::vector<slam::RobotFootprint> otherFootprints(const Robot* self, const slam::Pose2& T_grid_map) const;
  io::Trajectory correctedTrajectory(const Robot& robot) const;  // global_mutex_ and robot->mutex held
  // The pose graph in snapshots (server_snapshot.cpp).
  void snapshotGraph(Snapshot* snapshot) const;  // global_mutex_ held
  std::vector<RobotSnapshotState::Anchor> trajectoryAnchors(const Robot& robot) const;  // global_mutex_ and robot->mutex held
  /// Before start(): the snapshot's graph and the maps rebuilt from it; false when it has none.
  bool restoreGraph(const Snapshot& snapshot);
  /// A restored graph's index of the robot, once (global_mutex_ held); none: a new robot.
  std::optional<int> takeRestoredGraphIndex(const std::string& name);
  /// A restored robot's trajectory, following its graph nodes, and its items so far.
  void restoreTrajectory(Robot* robot, const RobotSnapshotState& state);

  ServerConfig config_;
  int pose_batch_ = 1;
  std::unique_ptr<Dds> dds_;
  std::vector<ServerObserver*> observers_;
  std::mutex admission_mutex_;  // every robot's admission state (admitScan, announceRobot)

  // The tracking map (see the header comment): guarded by grid_mutex_.
  mutable WriterPreferringSharedMutex grid_mutex_;
  slam::TsdGrid grid_;
  uint32_t epoch_ = 0;
  slam::Pose2 T_map_grid_;
  std::deque<Correction> corrections_;  // epochs corrections_base_ + 1 ...
  uint32_t corrections_base_ = 0;
  slam::IntegrationConfig unsmoothed_integration_;  // nodes carry their scans smoothed already

  // The published map: every scan at its graph pose. The grid thread integrates new nodes into
  // it as they come (export_pending_) and, after corrections, rebuilds it from every node in
  // slices between its other work, then swaps it in.
  mutable std::mutex export_mutex_;  // export_grid_
  slam::TsdGrid export_grid_;
  struct PendingScan {
    slam::LaserScan integrated;
    std::vector<uint8_t> excluded;
    slam::Pose2 T_map_sensor;
    int node;  // -1: not a graph node (loop closure off)
  };
  std::mutex export_pending_mutex_;
  std::vector<PendingScan> export_pending_;
  std::atomic<bool> export_stale_{false};  // a correction moved nodes already in export_grid_
  std::mutex export_build_mutex_;            // the rebuild below (grid thread, or a save)
  std::optional<slam::TsdGrid> export_next_;
  std::vector<std::pair<slam::GlobalSlam::NodeScan, slam::Pose2>> export_todo_;
  size_t export_cursor_ = 0;
  int export_snapshot_nodes_ = 0;
  std::chrono::steady_clock::time_point export_rebuilt_;
  /// Integrates what came since, and advances (or, `finish`, completes) a rebuild for up to
  /// budget_s. Takes export_build_mutex_.
  void updateExport(double budget_s, bool finish);

  // The global SLAM (global thread; saves, snapshots and stats take the mutex briefly).
  mutable std::mutex global_mutex_;
  slam::GlobalSlam global_;
  std::vector<std::vector<int>> node_of_item_;  // per robot index: the node each forwarded scan became (-1: none)
  std::deque<LoopClosureEvent> recent_loops_;
  std::vector<std::string> robot_names_;  // by robot index
  std::vector<std::string> restored_graph_robots_;  // of a restored graph, not added yet
  std::atomic<uint32_t> nodes_count_{0};
  std::atomic<uint32_t> nodes_released_{0};
  std::atomic<uint32_t> loops_closed_{0};
  std::atomic<uint32_t> loops_between_robots_{0};
  std::atomic<uint32_t> map_rebuilds_{0};
  std::mutex node_queue_mutex_;
  std::condition_variable node_queue_cv_;
  std::deque<NodeItem> node_queue_;
  bool global_busy_ = false;  // guarded by node_queue_mutex_

  mutable std::mutex robots_mutex_;
  std::vector<std::unique_ptr<Robot>> robots_;

  mutable std::mutex queue_mutex_;
  std::condition_variable queue_cv_;
  std::deque<std::unique_ptr<MappingItem>> queue_;
  size_t queue_max_depth_ = 0;
  size_t queue_overflows_ = 0;
  int mapping_busy_ = 0;

  std::atomic<bool> running_{false};
  std::atomic<int64_t> map_seed_time_ns_{0};  // steady clock of the map's first scan, 0: none yet
  std::atomic<uint32_t> rejected_unknown_{0};
  std::atomic<uint32_t> tiles_published_{0};
  std::atomic<uint32_t> map_version_{0};
  mutable std::mutex published_mutex_;
  slam::OccupancyGrid published_map_;  // at published_version_
  uint32_t published_version_ = 0;
  std::atomic<uint32_t> corrections_published_{0};
  /// A `save map` command waiting for the grid thread; done(files written, error or empty).
  struct SaveRequest {
    std::string directory;
    std::function<void(size_t, const std::string&)> done;
  };
  std::mutex save_mutex_;
  std::vector<SaveRequest> save_requests_;

  std::vector<RobotSnapshotState> restored_robots_;
  std::mutex snapshot_mutex_;  // one snapshot writer at a time
  std::thread receive_thread_;
  std::thread mapping_thread_;
  std::thread global_thread_;
  std::thread grid_thread_;
  std::mutex grid_wake_mutex_;
  std::condition_variable grid_wake_cv_;
};

}  // namespace tsdslam::server
