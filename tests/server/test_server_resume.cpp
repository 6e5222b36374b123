// A server restored from its snapshot keeps the pose graph, over real DDS participants on
// loopback in one process: a simulated robot maps, the server writes its snapshot and stops, a
// new server restores it and reports the same nodes and loops, and when the robot, driving on,
// comes back to where it was before the restart, loops close between the nodes made before the
// restart and the new ones, and their correction moves the older nodes' trajectory too.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "dds_test_env.hpp"
#include "tsdslam/client/robot_client.hpp"
#include "tsdslam/server/server.hpp"
#include "tsdslam/server/snapshot.hpp"
#include "tsdslam/sim/robot_simulator.hpp"
#include "tsdslam/sim/scenario.hpp"

namespace tsdslam {
namespace {

using Clock = std::chrono::steady_clock;

const std::string kScenario = std::string(TSDSLAM_SOURCE_DIR) + "/deploy/worlds/demo-office.yaml";
// r1 of the demo: room 1, back in the corridor (its first loops), north room A, and back.
constexpr int kRobot = 0;
// Scenario time of the restart: after r1's first loops, before it enters room A (s).
constexpr double kRestartS = 40.0;

bool SendAndWait(client::RobotClient& client, const slam::LaserScan& scan, double timeout_s) {
  const uint32_t seq = client.publishScan(scan);
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    if (auto p = client.latestPose(); p && p->scan_seq == seq) return true;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return false;
}

server::ServerConfig Config(const std::string& dir) {
  server::ServerConfig config;
  config.domain_id = 0;
  config.output_dir = dir;
  config.map_publish_rate_hz = 2.0;
  config.refine_after_idle_s = 0.0;  // the graph changes only by the robot's loops
  config.map_rebuild_interval_s = 0.5;
  return config;
}

const server::RobotSnapshot& Robot(const server::ServerStats& stats) {
  return stats.robots.at(0);
}

TEST(ServerResume, TheResumedServerKeepsTheGraphAndClosesLoopsAgainstItsNodes) {
  testing::UseLoopbackDds();
  const sim::Scenario scenario = sim::LoadScenario(kScenario);
  const std::string dir = ::testing::TempDir() + "/server-resume-test";
  const auto& rc = scenario.robots[kRobot];
  client::ClientConfig cc;
  cc.robot = rc.name;
  cc.geometry = rc.lidar.geometry;
  cc.footprint_half_size_m = rc.footprint_half_size_m;
  cc.T_map_sensor_start = sim::TruePose(scenario, kRobot, rc.start_time_s);
  client::RobotClient robot(cc);
  sim::RobotSimulator sim(scenario, kRobot);
  // Every second scan (10 Hz): enough for tracking, half the test's time.
  auto next_scan = [&]() {
    sim.next();
    return sim.next();
  };

  server::ServerStats before;
  {
    server::Server first(Config(dir));
    first.start();
    ASSERT_TRUE(robot.waitForServer(10.0));
    while (sim.nextStampS() < kRestartS) {
      auto s = next_scan();
      ASSERT_TRUE(s);
      ASSERT_TRUE(SendAndWait(robot, s->scan, 5.0));
    }
    ASSERT_TRUE(first.waitUntilIdle(10.0));
    before = first.stats(true);
    first.writeSnapshot();
    first.shutdown();
  }
  EXPECT_GT(before.nodes, 60u);
  EXPECT_GE(before.loops_closed, 1u);

  server::Server resumed(Config(dir));
  resumed.restore(server::ReadSnapshot(dir));
  resumed.start();
  const server::ServerStats restored = resumed.stats(true);
  EXPECT_EQ(restored.nodes, before.nodes);
  EXPECT_EQ(restored.nodes_released, before.nodes_released);
  EXPECT_EQ(restored.loops_closed, before.loops_closed);
  EXPECT_EQ(restored.loops_between_robots, before.loops_between_robots);
  ASSERT_EQ(restored.robots.size(), 1u);
  const io::Trajectory& old_path = Robot(before).trajectory;
  ASSERT_EQ(Robot(restored).trajectory.size(), old_path.size());
  for (size_t k = 0; k < old_path.size(); ++k) {
    EXPECT_NEAR(Robot(restored).trajectory[k].pose.x, old_path[k].pose.x, 1e-9) << k;
  }

  // The robot drives on: room A and back into the corridor where it was before the restart.
  ASSERT_TRUE(robot.waitForServer(10.0));
  int sent = 0, answered = 0;
  while (auto s = next_scan()) {
    ++sent;
    answered += SendAndWait(robot, s->scan, 5.0);
  }
  EXPECT_GE(sent, 190);
  EXPECT_GE(answered, sent - 2);  // the first after the restart may go before discovery is done
  ASSERT_TRUE(resumed.waitUntilIdle(10.0));
  const server::ServerStats after = resumed.stats(true);
  EXPECT_GT(after.nodes, before.nodes + 40);
  EXPECT_GT(after.loops_closed, before.loops_closed);
  // A loop from a node made after the restart to one made before it.
  const double restart_stamp_s = old_path.back().stamp_s;
  int across = 0;
  for (const server::LoopClosureEvent& l : after.recent_loops) across += l.stamp_a_s < restart_stamp_s && l.stamp_b_s > restart_stamp_s;
  EXPECT_GE(across, 1);
  // Its correction moved the trajectory driven before the restart (it follows the nodes).
  double moved_m = 0.0;
  for (size_t k = 0; k < old_path.size(); ++k) {
    moved_m = std::max(moved_m, (Robot(after).trajectory[k].pose.translation() - old_path[k].pose.translation()).norm());
  }
  EXPECT_GT(moved_m, 1e-4);
  // And the restored path is still where the robot drove (truth: the scenario's path).
  double worst_m = 0.0;
  for (size_t k = 0; k < old_path.size(); k += 10) {
    const slam::Pose2 truth = sim::TruePose(scenario, kRobot, Robot(after).trajectory[k].stamp_s);
    worst_m = std::max(worst_m, (Robot(after).trajectory[k].pose.translation() - truth.translation()).norm());
  }
  EXPECT_LT(worst_m, 0.1);
  std::printf("nodes %u (%u released), after the restart %u (%u released); loops %u, after %u (%d across the restart); "
              "restored path moved up to %.4f m, within %.3f m of the truth\n",
              before.nodes, before.nodes_released, after.nodes, after.nodes_released, before.loops_closed, after.loops_closed, across, moved_m, worst_m);
  resumed.shutdown();
}

}  // namespace
}  // namespace tsdslam
