// The pose graph in snapshots: what writeSnapshot adds (the global SLAM's state, each trajectory
// pose's node) and what restore and start take back (the graph, the maps rebuilt from its nodes,
// each restored robot at its index in the graph with its trajectory following the nodes).
#include <algorithm>
#include <stdexcept>

#include "server_internal.hpp"

namespace tsdslam::server {

void Server::snapshotGraph(Snapshot* snapshot) const {
  if (!config_.slam.loop_closure.enabled) return;
  snapshot->graph = global_.exportState();
  snapshot->graph_robots = robot_names_;
}

std::vector<RobotSnapshotState::Anchor> Server::trajectoryAnchors(const Robot& robot) const {
  std::vector<RobotSnapshotState::Anchor> anchors;
  if (!config_.slam.loop_closure.enabled) return anchors;
  anchors.reserve(robot.trajectory.size());
  const std::vector<int>& nodes = node_of_item_[static_cast<size_t>(robot.index)];
  for (const Robot::Answered& a : robot.trajectory) anchors.push_back({NodeOfItem(nodes, a.anchor_item), a.T_anchor_sensor});
  return anchors;
}

bool Server::restoreGraph(const Snapshot& snapshot) {
  if (!snapshot.graph) {
    if (config_.slam.loop_closure.enabled) {
      spdlog::info("the snapshot holds no pose graph (written without loop closure, or by an older version): "
                   "the graph starts empty over the restored map");
    }
    return false;
  }
  if (snapshot.graph_robots.size() != snapshot.graph->robots.size()) throw std::runtime_error("snapshot: graph robots unnamed");
  for (const std::string& name : snapshot.graph_robots) {
    if (auto why = dds::ValidateRobotName(name); !why.empty()) throw std::runtime_error("snapshot: graph robot: " + why);
  }
  // The maps are rebuilt from the nodes at their graph poses: the tracking grid's frame is the
  // graph's.
  slam::GlobalSlam::State state = *snapshot.graph;
  state.gridFromGraph();
  const auto t0 = Clock::now();
  std::lock_guard<std::mutex> global_lock(global_mutex_);
  try {
    global_.importState(std::move(state));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("snapshot: ") + e.what());
  }
  std::vector<int> in_grid;
  slam::TsdGrid grid = global_.buildGrid(true, &in_grid);
  robot_names_ = snapshot.graph_robots;
  restored_graph_robots_ = snapshot.graph_robots;
  node_of_item_.assign(robot_names_.size(), {});
  nodes_count_ = static_cast<uint32_t>(global_.nodeCount());
  loops_closed_ = static_cast<uint32_t>(global_.stats().loops_closed);
  loops_between_robots_ = static_cast<uint32_t>(global_.stats().loops_between_robots);
  map_rebuilds_ = static_cast<uint32_t>(global_.stats().map_rebuilds);
  nodes_released_ = static_cast<uint32_t>(global_.releasedNodes());
  // The published map starts as a copy of the tracking grid (a grid does not copy itself).
  Snapshot partitions;
  CopyGrid(grid, &partitions);
  slam::TsdGrid published(config_.slam.grid);
  RestoreGrid(partitions, &published);
  {
    std::unique_lock<WriterPreferringSharedMutex> lock(grid_mutex_);
    grid_ = std::move(grid);
  }
  {
    std::lock_guard<std::mutex> lock(export_mutex_);
    export_grid_ = std::move(published);
  }
  spdlog::info("restored the pose graph: {} nodes ({} released their scans) of {} robots, {} loops ({} between robots); "
               "map rebuilt in {:.2f} s ({} partitions)",
               global_.nodeCount(), global_.releasedNodes(), robot_names_.size(), global_.stats().loops_closed,
               global_.stats().loops_between_robots, SecondsSince(t0), partitions.partitions.size());
  return true;
}

std::optional<int> Server::takeRestoredGraphIndex(const std::string& name) {
  const auto taken = std::find(restored_graph_robots_.begin(), restored_graph_robots_.end(), name);
  if (taken == restored_graph_robots_.end()) return std::nullopt;
  restored_graph_robots_.erase(taken);
  return static_cast<int>(std::find(robot_names_.begin(), robot_names_.end(), name) - robot_names_.begin());
}

void Server::restoreTrajectory(Robot* robot, const RobotSnapshotState& state) {
  // The robot's nodes in the graph are its items so far; each restored pose follows its node.
  std::vector<int> position;
  int64_t items = 0;
  {
    std::lock_guard<std::mutex> lock(global_mutex_);
    position.assign(static_cast<size_t>(global_.nodeCount()), -1);
    std::vector<int>& nodes = node_of_item_[static_cast<size_t>(robot->index)];
    nodes.clear();
    for (int k = 0; k < global_.nodeCount(); ++k) {
      if (global_.nodeRobot(k) != robot->index) continue;
      position[static_cast<size_t>(k)] = static_cast<int>(nodes.size());
      nodes.push_back(k);
    }
    items = static_cast<int64_t>(nodes.size());
  }
  const bool anchored = state.anchors.size() == state.trajectory.size();
  std::lock_guard<std::mutex> lock(robot->mutex);
  robot->next_item = items;
  robot->items_settled = items;
  for (size_t k = 0; k < state.trajectory.size(); ++k) {
    const io::StampedPose& p = state.trajectory[k];
    const int node = anchored ? state.anchors[k].node : -1;
    const int item = node >= 0 && static_cast<size_t>(node) < position.size() ? position[static_cast<size_t>(node)] : -1;
    robot->trajectory.push_back({p.stamp_s, p.pose, item, item >= 0 ? state.anchors[k].T_node_sensor : slam::Pose2::Identity()});
  }
}

}  // namespace tsdslam::server
