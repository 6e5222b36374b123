// The global SLAM thread: integrated scans of every robot become nodes of one pose graph, loops
// are searched within and across robots' paths, and corrections are published to the tracking
// map (a new grid frame, or a grid rebuilt off-lock and swapped in) and to the published map.
#include <algorithm>
#include <shared_mutex>

#include "server_internal.hpp"
#include "tsdslam/slam/integrator.hpp"

namespace tsdslam::server {

namespace {

// Corrections kept for robots that have not applied them yet (a robot silent through more than
// this many corrections re-localizes from a stale pose instead).
constexpr size_t kMaxCorrectionsKept = 4096;
// Loops the status and the web view remember.
constexpr size_t kRecentLoops = 32;
// A rebuild catches up with the nodes made meanwhile in rounds off the lock, and takes the rest
// under it.
constexpr int kCatchUpRounds = 8;

}  // namespace

void Server::globalLoop() {
  std::deque<NodeItem> backlog;
  int nodes_seen = 0;
  auto nodes_changed = Clock::now();
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(node_queue_mutex_);
      if (backlog.empty()) {
        node_queue_cv_.wait_for(lock, std::chrono::milliseconds(200), [&] { return !running_ || !node_queue_.empty(); });
      }
      if (!running_) return;
      for (NodeItem& item : node_queue_) backlog.push_back(std::move(item));
      node_queue_.clear();
      global_busy_ = !backlog.empty();
    }
    if (backlog.empty() && config_.refine_after_idle_s > 0.0 && config_.slam.loop_closure.enabled) {
      // The team rests: refine what it mapped since the last refinement, once.
      const int nodes = static_cast<int>(nodes_count_.load());
      if (nodes != nodes_seen) {
        nodes_seen = nodes;
        nodes_changed = Clock::now();
      } else if (nodes > 0 && SecondsSince(nodes_changed) >= config_.refine_after_idle_s) {
        std::unique_lock<std::mutex> lock(global_mutex_);
        const auto t0 = Clock::now();
        const slam::RefinementResult refined = global_.refine();
        if (refined.solved) {
          spdlog::info("robots at rest: refined {} nodes, {} of {} matches ({:.1f} s)", nodes, refined.pairs_matched,
                       refined.pairs_tried, SecondsSince(t0));
          correctMap(&backlog);
        }
        nodes_changed = Clock::now() + std::chrono::hours(24 * 365);  // until a new node comes
      }
    }
    while (!backlog.empty() && running_) {
      NodeItem item = std::move(backlog.front());
      backlog.pop_front();
      takeNode(std::move(item), &backlog);
    }
    std::lock_guard<std::mutex> lock(node_queue_mutex_);
    global_busy_ = !node_queue_.empty();
  }
}

int Server::addToGraph(NodeItem& item, const slam::Pose2& T_grid_node, const slam::Pose2& T_grid_mapped) {
  const int r = item.robot->index;
  taken_.push_back(item.robot);
  auto set_node = [&](int node) {
    std::vector<int>& nodes = node_of_item_[static_cast<size_t>(r)];
    if (nodes.size() <= static_cast<size_t>(item.item)) nodes.resize(static_cast<size_t>(item.item) + 1, -1);
    nodes[static_cast<size_t>(item.item)] = node;
  };
  const std::vector<uint8_t>* excluded = item.excluded.empty() ? nullptr : &item.excluded;
  auto publish = [&](const slam::Pose2& T_map_sensor, int node) {
    std::lock_guard<std::mutex> lock(export_pending_mutex_);
    export_pending_.push_back({item.integrated, item.excluded, T_map_sensor, node});
  };
  if (!config_.slam.loop_closure.enabled) {
    // Tracking alone: the published map is the tracking map, whose frame never moves.
    if (!item.probe) publish(T_grid_node, -1);
    return -1;
  }
  global_.countFailures(r, item.failed);
  if (item.probe && !global_.probeWanted(r, item.localize)) {
    set_node(-1);
    return -1;
  }
  const slam::Registration& reg = item.localize.registration;
  const bool informed = !item.probe && reg.accepted && !item.localize.dead_reckoned;
  const int node = global_.addNode(r, item.scan, item.integrated, excluded, T_grid_node,
                                   informed ? &reg.information : nullptr, item.probe, &T_grid_mapped);
  if (!item.probe) {
    publish(global_.graph().pose(node), node);
    item.robot->last_node_covered = global_.lastNodeCovered(r);
  }
  set_node(node);
  search_queue_.push_back(node);
  nodes_count_ = static_cast<uint32_t>(global_.nodeCount());
  nodes_released_ = static_cast<uint32_t>(global_.releasedNodes());
  return node;
}

void Server::takeNode(NodeItem item, std::deque<NodeItem>* backlog) {
  std::unique_lock<std::mutex> lock(global_mutex_);
  // Items come in the present epoch (a correction drains the queue before it publishes); one
  // from an older epoch is carried over. A new grid frame leaves the grid as it was: such a scan
  // stays where it was integrated.
  const slam::Pose2 pose = item.epoch == epoch_ ? item.T_grid_sensor : toCurrentEpoch(item.robot->index, item.epoch, item.T_grid_sensor);
  addToGraph(item, pose, item.T_grid_sensor);
  // Loop searches in the order the nodes came (a rebuild's catch-up adds nodes to the queue).
  const size_t closures_before = global_.loopClosures().size();
  while (!search_queue_.empty()) {
    const int node = search_queue_.front();
    search_queue_.pop_front();
    if (global_.attemptLoop(global_.nodeRobot(node), node)) correctMap(backlog);
  }
  // The robots whose scans are in now may track their next ones.
  for (Robot* robot : taken_) {
    {
      std::lock_guard<std::mutex> robot_lock(robot->mutex);
      robot->items_settled++;
    }
    robot->cv.notify_all();
  }
  taken_.clear();
  const std::vector<slam::GlobalSlam::LoopClosure>& loops = global_.loopClosures();
  if (loops.size() == closures_before) return;
  // Tell the robots, the status and the observers about the loops taken in.
  std::vector<LoopClosureEvent> events;
  for (size_t k = closures_before; k < loops.size(); ++k) {
    const slam::GlobalSlam::LoopClosure& l = loops[k];
    const int ra = global_.nodeRobot(l.candidate), rb = global_.nodeRobot(l.node);
    LoopClosureEvent e{robot_names_[static_cast<size_t>(ra)], robot_names_[static_cast<size_t>(rb)], l.candidate_stamp_s,
                       l.node_stamp_s, global_.graph().pose(l.candidate), global_.graph().pose(l.node)};
    if (ra != rb) spdlog::info("loop closed between robots '{}' and '{}'", e.robot_a, e.robot_b);
    events.push_back(std::move(e));
    Robot* closer = findRobot(robot_names_[static_cast<size_t>(rb)]);
    if (closer != nullptr) {
      std::lock_guard<std::mutex> robot_lock(closer->mutex);
      closer->counters.loops_closed++;
      if (ra != rb) closer->counters.loops_with_others++;
    }
  }
  for (LoopClosureEvent& e : events) {
    recent_loops_.push_back(e);
    if (recent_loops_.size() > kRecentLoops) recent_loops_.pop_front();
  }
  loops_closed_ = static_cast<uint32_t>(global_.stats().loops_closed);
  loops_between_robots_ = static_cast<uint32_t>(global_.stats().loops_between_robots);
  map_rebuilds_ = static_cast<uint32_t>(global_.stats().map_rebuilds);
  lock.unlock();
  for (const LoopClosureEvent& e : events) {
    for (ServerObserver* observer : observers_) observer->onLoopClosure(e);
  }
}

void Server::publishCorrection(Correction correction, const slam::Pose2& T_map_grid) {
  corrections_.push_back(std::move(correction));
  ++epoch_;
  T_map_grid_ = T_map_grid;
  while (corrections_.size() > kMaxCorrectionsKept) {
    corrections_.pop_front();
    ++corrections_base_;
  }
  corrections_published_ = epoch_;
}

void Server::correctMap(std::deque<NodeItem>* backlog) {
  const slam::MapCorrection plan = global_.planCorrection();
  export_stale_ = true;  // the graph moved nodes the published map holds
  if (plan.none) {
    global_.applyCorrection(plan, {});
    return;
  }
  spdlog::debug("correction {}: {} ({} nodes, {} waiting, {} loops)", epoch_ + 1, plan.rebuild ? "rebuild" : "new frame",
                global_.nodeCount(), backlog->size(), global_.loopClosures().size());
  Correction correction;
  correction.T_new_old = plan.T_map_grid.inverse() * global_.T_map_grid();
  correction.moves = plan.robots;
  // A scan integrated before the correction, in the new frame.
  auto moved = [&](const NodeItem& item) {
    const slam::Pose2 pose = toCurrentEpoch(item.robot->index, item.epoch, item.T_grid_sensor);
    const slam::MapCorrection::RobotMove* move = nullptr;
    for (const auto& m : plan.robots) {
      if (m.robot == item.robot->index) move = &m;
    }
    return move != nullptr ? move->T_grid_node_new * slam::Between(move->T_grid_node_old, pose) : correction.T_new_old * pose;
  };
  if (!plan.rebuild) {
    // A new frame of the grid: the grid stays, so scans integrated meanwhile stay where they
    // are in it; they go through the graph after the correction (takeNode carries them over).
    std::deque<NodeItem> late;
    {
      std::unique_lock<WriterPreferringSharedMutex> grid_lock(grid_mutex_);
      {
        std::lock_guard<std::mutex> queue_lock(node_queue_mutex_);
        for (NodeItem& item : node_queue_) late.push_back(std::move(item));
        node_queue_.clear();
      }
      global_.applyCorrection(plan, {});
      publishCorrection(correction, plan.T_map_grid);
    }
    // Newer than everything in the backlog.
    for (NodeItem& item : late) backlog->push_back(std::move(item));
    return;
  }
  // A rebuilt grid, made off the lock while tracking and mapping go on in the old one; the scans
  // integrated meanwhile join it in the new frame, the last few under the lock.
  std::vector<int> in_grid;
  slam::TsdGrid rebuilt = global_.buildGrid(false, &in_grid);
  global_.applyCorrection(plan, in_grid);
  auto catch_up = [&](std::deque<NodeItem>& items) {
    for (NodeItem& item : items) {
      const slam::Pose2 pose = moved(item);
      const int node = addToGraph(item, pose, pose);  // queued for its loop search
      if (node >= 0) global_.integrateNode(&rebuilt, node);
    }
  };
  // In the order they were integrated: the backlog (taken from the queue earlier), then the
  // queue.
  catch_up(*backlog);
  backlog->clear();
  for (int round = 0; round < kCatchUpRounds; ++round) {
    std::deque<NodeItem> items;
    {
      std::lock_guard<std::mutex> queue_lock(node_queue_mutex_);
      items.swap(node_queue_);
    }
    if (items.empty()) break;
    catch_up(items);
  }
  {
    std::unique_lock<WriterPreferringSharedMutex> grid_lock(grid_mutex_);
    std::deque<NodeItem> items;
    {
      std::lock_guard<std::mutex> queue_lock(node_queue_mutex_);
      items.swap(node_queue_);
    }
    catch_up(items);
    std::swap(grid_, rebuilt);
    publishCorrection(correction, plan.T_map_grid);
  }
}

}  // namespace tsdslam::server
