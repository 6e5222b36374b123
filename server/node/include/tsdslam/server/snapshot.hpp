#pragma once
// Server snapshots: each robot's state and trajectory, and either the global SLAM's pose graph
// (loop closure on: every node, with its scan unless it released it, the edges, loops and
// counters; the map is rebuilt from the nodes that keep their scans, at their graph poses) or the TSD grid's partitions (loop closure off), in one
// binary file written atomically (io::WriteFileAtomically: temporary file, fsync, rename) and
// closed by a CRC-32 of everything before it. Reading checks size, magic, version and checksum
// before it parses anything, bounds every count by the bytes left, and parses into a fresh value:
// a truncated or corrupt file is refused with a clear message and never half-loaded. Version 1
// files (no graph, no trajectory anchors) still load.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tsdslam/io/trajectory_io.hpp"
#include "tsdslam/slam/global_slam.hpp"
#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::server {

struct RobotSnapshotState {
  std::string name;
  slam::Pose2 T_map_sensor;
  double footprint_half_size_m = 0.3;
  bool slam_enabled = true;
  /// Odometry of the robot's last scan: after a restore, the next scan's odometry bridges the
  /// downtime (the robot moved on while the server was away).
  std::optional<slam::Pose2> T_odom_sensor_last;
  io::Trajectory trajectory;
  /// Per trajectory pose, the graph node it follows (-1: none) and its pose in that node's
  /// frame, so that corrections after a restore move the restored trajectory too (empty: none).
  struct Anchor {
    int node = -1;
    slam::Pose2 T_node_sensor;
  };
  std::vector<Anchor> anchors;
};

struct PartitionData {
  int px = 0, py = 0;
  std::vector<float> tsd_m, weight;
};

struct Snapshot {
  double cell_size_m = 0.025;
  int partition_cells = 32;
  std::vector<PartitionData> partitions;
  std::vector<RobotSnapshotState> robots;
  /// The global SLAM's state and the name of each of its robots (by the graph's robot index);
  /// absent without loop closure and in version 1 files.
  std::optional<slam::GlobalSlam::State> graph;
  std::vector<std::string> graph_robots;
};

/// The file name inside a snapshot directory.
inline const char* kSnapshotFileName = "snapshot.tsdsnap";

/// Copies the grid's partitions into a snapshot (call with the grid at least read-locked).
void CopyGrid(const slam::TsdGrid& grid, Snapshot* snapshot);
/// Fills an empty grid with the snapshot's partitions; throws std::runtime_error when the cell
/// size or partition size differ from the grid's config.
void RestoreGrid(const Snapshot& snapshot, slam::TsdGrid* grid);

/// Serializes (with the checksum) and writes DIR/snapshot.tsdsnap atomically; returns its size.
/// Throws std::runtime_error naming the path on I/O failure.
size_t WriteSnapshot(const std::string& directory, const Snapshot& snapshot);
/// The bytes WriteSnapshot writes.
std::vector<uint8_t> SerializeSnapshot(const Snapshot& snapshot);

/// Reads DIR/snapshot.tsdsnap (or the file itself when a file path is given). Throws
/// std::runtime_error with the reason (missing, truncated, bad magic, version, checksum, or
/// inconsistent content) and loads nothing in that case.
Snapshot ReadSnapshot(const std::string& path);
/// Parses serialized bytes with the same checks.
Snapshot ParseSnapshot(const uint8_t* data, size_t size);

}  // namespace tsdslam::server
