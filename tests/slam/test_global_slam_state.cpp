// GlobalSlam's state export and import: a graph taken over by a new GlobalSlam has the same
// nodes, edges, poses and loops, and continues exactly as the original does (its next loops
// close against the nodes made before the export and its corrections move them), also with
// covered nodes that let their scans go before and after the export; a state that does not fit
// together is refused with the reason.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "tsdslam/sim/world.hpp"
#include "tsdslam/slam/global_slam.hpp"
#include "tsdslam/slam/scan.hpp"
#include "tsdslam/slam/slam_config.hpp"

namespace tsdslam::slam {
namespace {

// Heading drift of the simulated tracking per metre driven (rad/m): about 0.1 rad after the
// 34 m out and back, enough to need the loops.
constexpr double kDriftRadPerM = 0.003;

// One robot driven along the office corridor and back, node by node: scans at the true poses,
// nodes at the drifting tracking pose, which follows every correction as the server's trackers do.
struct Drive {
  std::vector<Pose2> truth;  // one pose per node
  Pose2 T_grid_robot;
  size_t next = 0;
  std::mt19937 rng{7};
};

std::vector<Pose2> CorridorOutAndBack() {
  std::vector<Pose2> poses;
  for (double x = 1.5; x <= 18.5; x += 0.25) poses.push_back({x, 5.8, 0.0});
  for (int k = 1; k <= 8; ++k) poses.push_back({18.5, 5.8 + 0.05 * k, M_PI * k / 8.0});
  for (double x = 18.25; x >= 1.5; x -= 0.25) poses.push_back({x, 6.2, M_PI});
  return poses;
}

// Two laps the same way round: out, back, out again. The second lap out revisits the first's
// poses with the same heading, so its nodes are covered (loop_closure.covered_radius_m).
std::vector<Pose2> CorridorTwoLapsOut() {
  std::vector<Pose2> poses = CorridorOutAndBack();
  for (int k = 1; k <= 8; ++k) poses.push_back({1.5, 6.2 - 0.05 * k, M_PI + M_PI * k / 8.0});
  for (double x = 1.75; x <= 18.5; x += 0.25) poses.push_back({x, 5.8, 2.0 * M_PI});
  return poses;
}

// Adds the next `count` nodes of the drive to the graph, with their loop searches and the
// corrections they bring.
void Advance(GlobalSlam& global, int robot, Drive& drive, size_t count, const SlamConfig& config) {
  static const sim::World world = sim::MakeOfficeWorld();
  sim::LidarModel lidar = sim::Hokuyo1081();
  lidar.range_noise_sigma_m = 0.01;
  const IntegrationConfig& ci = config.integration;
  for (size_t end = std::min(drive.truth.size(), drive.next + count); drive.next < end; ++drive.next) {
    const size_t k = drive.next;
    if (k == 0) {
      drive.T_grid_robot = drive.truth[0];
    } else {
      Pose2 step = Between(drive.truth[k - 1], drive.truth[k]);
      step.theta += kDriftRadPerM * std::hypot(step.x, step.y);
      drive.T_grid_robot = drive.T_grid_robot * step;
    }
    const LaserScan scan = sim::SimulateScan(world, drive.truth[k], lidar, drive.rng, 0.1 * static_cast<double>(k));
    const LaserScan integrated = SmoothedScan(scan, ci.smoothing_half_window_beams, ci.smoothing_max_residual_m);
    const int node = global.addNode(robot, scan, integrated, nullptr, drive.T_grid_robot, nullptr, false);
    if (!global.attemptLoop(robot, node)) continue;
    const MapCorrection plan = global.planCorrection();
    std::vector<int> in_grid;
    if (plan.rebuild) global.buildGrid(false, &in_grid);
    global.applyCorrection(plan, in_grid);
    for (const MapCorrection::RobotMove& move : plan.robots) {
      if (move.robot == robot) drive.T_grid_robot = move.T_grid_node_new * Between(move.T_grid_node_old, drive.T_grid_robot);
    }
  }
}

// Bit for bit: the import derives what the original derived, the same way.
void ExpectSamePose(const Pose2& a, const Pose2& b, const std::string& what) {
  EXPECT_EQ(a.x, b.x) << what;
  EXPECT_EQ(a.y, b.y) << what;
  EXPECT_EQ(a.theta, b.theta) << what;
}

class GlobalSlamState : public ::testing::Test {
 protected:
  void SetUp() override {
    drive_.truth = CorridorOutAndBack();
    original_.addRobot();
    // Out, and back to x = 8 m: loops closed on the way back (from x = 12 m) are in the state.
    Advance(original_, 0, drive_, 69 + 8 + 42, config_);
    ASSERT_GT(original_.stats().loops_closed, 0);
  }
  SlamConfig config_;
  GlobalSlam original_{config_};
  Drive drive_;
};

TEST_F(GlobalSlamState, AnImportedGraphHasTheSameNodesEdgesPosesAndLoops) {
  const GlobalSlam::State state = original_.exportState();
  GlobalSlam imported(config_);
  imported.importState(state);
  ASSERT_EQ(imported.nodeCount(), original_.nodeCount());
  EXPECT_EQ(imported.nodeCount(), 119);
  ASSERT_EQ(imported.graph().edges().size(), original_.graph().edges().size());
  EXPECT_EQ(imported.graph().priors().size(), 1u);
  EXPECT_EQ(imported.robotCount(), 1);
  for (int k = 0; k < original_.nodeCount(); ++k) ExpectSamePose(imported.graph().pose(k), original_.graph().pose(k), "node " + std::to_string(k));
  for (size_t e = 0; e < original_.graph().edges().size(); ++e) {
    const PoseGraphEdge& a = original_.graph().edges()[e];
    const PoseGraphEdge& b = imported.graph().edges()[e];
    EXPECT_EQ(a.from, b.from);
    EXPECT_EQ(a.to, b.to);
    ExpectSamePose(a.T_from_to, b.T_from_to, "edge " + std::to_string(e));
    EXPECT_EQ(a.information, b.information);
    EXPECT_EQ(a.robust_scale, b.robust_scale);
  }
  ASSERT_EQ(imported.loopClosures().size(), original_.loopClosures().size());
  for (size_t l = 0; l < original_.loopClosures().size(); ++l) {
    EXPECT_EQ(imported.loopClosures()[l].candidate, original_.loopClosures()[l].candidate);
    EXPECT_EQ(imported.loopClosures()[l].node, original_.loopClosures()[l].node);
  }
  EXPECT_EQ(imported.stats().loops_closed, original_.stats().loops_closed);
  EXPECT_EQ(imported.stats().nodes, 119);
  EXPECT_EQ(imported.stats().corrections, original_.stats().corrections);
  ExpectSamePose(imported.T_map_grid(), original_.T_map_grid(), "grid frame");
  ExpectSamePose(imported.lastNodeGridPose(0), original_.lastNodeGridPose(0), "last node");
  EXPECT_EQ(imported.nodeScan(5).scan->ranges_m, original_.nodeScan(5).scan->ranges_m);
  // Exported again: the same state (what the import derived is not in it).
  const GlobalSlam::State again = imported.exportState();
  ASSERT_EQ(again.nodes.size(), state.nodes.size());
  for (size_t k = 0; k < state.nodes.size(); ++k) {
    EXPECT_EQ(again.nodes[k].step_m, state.nodes[k].step_m);
    EXPECT_EQ(again.nodes[k].travel_m, state.nodes[k].travel_m);
    ExpectSamePose(again.nodes[k].T_grid_mapped, state.nodes[k].T_grid_mapped, "mapped " + std::to_string(k));
  }
}

TEST_F(GlobalSlamState, AnImportedGraphContinuesAsTheOriginalAndItsLoopsMoveTheOlderNodes) {
  GlobalSlam imported(config_);
  imported.importState(original_.exportState());
  const int exported_nodes = original_.nodeCount();
  const size_t exported_loops = original_.loopClosures().size();
  std::vector<Pose2> at_export;
  for (int k = 0; k < exported_nodes; ++k) at_export.push_back(original_.graph().pose(k));
  Drive copy = drive_;
  Advance(original_, 0, drive_, 1000, config_);
  Advance(imported, 0, copy, 1000, config_);
  ASSERT_EQ(imported.nodeCount(), original_.nodeCount());
  EXPECT_EQ(imported.nodeCount(), 145);
  EXPECT_EQ(imported.stats().loops_closed, original_.stats().loops_closed);
  for (int k = 0; k < original_.nodeCount(); ++k) ExpectSamePose(imported.graph().pose(k), original_.graph().pose(k), "node " + std::to_string(k));
  // Loops from the nodes made after the import against those made before it.
  int across = 0;
  for (size_t l = exported_loops; l < imported.loopClosures().size(); ++l) {
    across += imported.loopClosures()[l].candidate < exported_nodes && imported.loopClosures()[l].node >= exported_nodes;
  }
  EXPECT_GE(across, 3);
  double moved_m = 0.0;
  for (int k = 0; k < exported_nodes; ++k) moved_m = std::max(moved_m, (imported.graph().pose(k).translation() - at_export[static_cast<size_t>(k)].translation()).norm());
  EXPECT_GT(moved_m, 0.01);
}

TEST_F(GlobalSlamState, AStateThatDoesNotFitTogetherIsRefusedWithTheReason) {
  const GlobalSlam::State good = original_.exportState();
  EXPECT_EQ(GlobalSlam::invalidState(good), "");
  auto refused = [&](GlobalSlam::State bad) {
    GlobalSlam fresh(config_);
    try {
      fresh.importState(std::move(bad));
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(fresh.nodeCount(), 0);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  GlobalSlam::State bad = good;
  bad.edges[3].to = 1000;
  EXPECT_EQ(refused(bad), "pose graph: edge between nodes out of range");
  bad = good;
  bad.nodes[2].scan.ranges_m.pop_back();
  EXPECT_EQ(refused(bad), "pose graph: node 2: ranges do not fit the scan geometry");
  bad = good;
  bad.nodes[4].robot = 1;
  EXPECT_EQ(refused(bad), "pose graph: node 4: robot out of range");
  bad = good;
  bad.robots[0].last_node = 3;
  EXPECT_EQ(refused(bad), "pose graph: robot 0: last node is not its last");
  bad = good;
  bad.nodes[1].T_map_node.x = std::nan("");
  EXPECT_EQ(refused(bad), "pose graph: node 1: value not finite");
  bad = good;
  bad.loop_closures.front().candidate = -1;
  EXPECT_EQ(refused(bad), "pose graph: loop closure between nodes out of range");
}

TEST(GlobalSlamStateCovered, ReleasedNodesStayReleasedAndTheImportedGraphContinuesAsTheOriginal) {
  SlamConfig config;
  config.loop_closure.covered_radius_m = 0.3;  // the server's default
  Drive drive;
  drive.truth = CorridorTwoLapsOut();
  GlobalSlam original(config);
  original.addRobot();
  // Out, back and 10 m into the second lap: covered nodes released, the last ones still waiting.
  Advance(original, 0, drive, 69 + 8 + 68 + 8 + 40, config);
  const GlobalSlam::State state = original.exportState();
  ASSERT_GT(original.releasedNodes(), 0);
  ASSERT_FALSE(state.robots[0].to_release.empty());
  const int released_at_export = original.releasedNodes();
  EXPECT_EQ(GlobalSlam::invalidState(state), "");

  GlobalSlam imported(config);
  imported.importState(state);
  ASSERT_EQ(imported.nodeCount(), original.nodeCount());
  EXPECT_EQ(imported.releasedNodes(), released_at_export);
  EXPECT_EQ(imported.lastNodeCovered(0), original.lastNodeCovered(0));
  int without_scan = 0;
  for (int k = 0; k < original.nodeCount(); ++k) {
    const bool released = original.nodeScan(k).scan == nullptr;
    ASSERT_EQ(imported.nodeScan(k).scan == nullptr, released) << "node " << k;
    without_scan += released;
    if (!released) {
      EXPECT_EQ(imported.nodeScan(k).scan->ranges_m, original.nodeScan(k).scan->ranges_m) << "node " << k;
    }
    EXPECT_EQ(imported.nodeStamp(k), original.nodeStamp(k));
  }
  EXPECT_EQ(without_scan, released_at_export);
  const GlobalSlam::State again = imported.exportState();
  EXPECT_EQ(again.robots[0].to_release, state.robots[0].to_release);
  EXPECT_EQ(again.stats.released_nodes, released_at_export);
  for (size_t k = 0; k < state.nodes.size(); ++k) {
    EXPECT_EQ(again.nodes[k].covered, state.nodes[k].covered);
    EXPECT_EQ(again.nodes[k].has_scan, state.nodes[k].has_scan);
  }

  // Both go on to the end of the second lap: the same releases, loops and poses, bit for bit.
  Drive copy = drive;
  Advance(original, 0, drive, 1000, config);
  Advance(imported, 0, copy, 1000, config);
  ASSERT_EQ(imported.nodeCount(), original.nodeCount());
  EXPECT_EQ(imported.nodeCount(), 221);
  EXPECT_GT(original.releasedNodes(), released_at_export);
  EXPECT_EQ(imported.releasedNodes(), original.releasedNodes());
  EXPECT_EQ(imported.stats().loops_closed, original.stats().loops_closed);
  EXPECT_EQ(imported.stats().corrections, original.stats().corrections);
  for (int k = 0; k < original.nodeCount(); ++k) {
    ExpectSamePose(imported.graph().pose(k), original.graph().pose(k), "node " + std::to_string(k));
    EXPECT_EQ(imported.nodeScan(k).scan == nullptr, original.nodeScan(k).scan == nullptr) << "node " << k;
  }
  ExpectSamePose(imported.T_map_grid(), original.T_map_grid(), "grid frame");
  std::printf("released %d of %d nodes at the export (%zu waiting), %d of %d at the end; %d loops\n", released_at_export,
              static_cast<int>(state.nodes.size()), state.robots[0].to_release.size(), original.releasedNodes(),
              original.nodeCount(), original.stats().loops_closed);

  // Releases that do not fit together are refused.
  auto reason = [](const GlobalSlam::State& bad) { return GlobalSlam::invalidState(bad); };
  size_t released = 0, kept = 0;
  while (state.nodes[released].has_scan) ++released;
  while (state.nodes[kept].covered || state.nodes[kept].probe) ++kept;
  GlobalSlam::State bad = state;
  bad.nodes[kept].has_scan = false;
  EXPECT_EQ(reason(bad), "node " + std::to_string(kept) + ": released but neither covered nor a probe");
  bad = state;
  bad.stats.released_nodes += 1;
  EXPECT_EQ(reason(bad), "released nodes counted otherwise than the nodes without scans");
  bad = state;
  bad.robots[0].to_release.push_back(static_cast<int>(released));
  EXPECT_EQ(reason(bad).find("robot 0: node to release " + std::to_string(released)), 0u) << reason(bad);
  bad = state;
  bad.robots[0].to_release.push_back(1000);
  EXPECT_EQ(reason(bad), "robot 0: node to release 1000 out of range or order");
}

}  // namespace
}  // namespace tsdslam::slam
