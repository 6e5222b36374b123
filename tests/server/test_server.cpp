// The server and the client library over real DDS participants on loopback, in one process:
// poses go to their own robot only, SLAM can be stopped and resumed per robot, bad scans are
// rejected and counted, and a robot tracks a simulated office run.

#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "dds_test_env.hpp"
#include "tsdslam/client/robot_client.hpp"
#include "tsdslam/dds/qos.hpp"
#include "tsdslam/dds/wire.hpp"
#include "tsdslam/server/server.hpp"
#include "tsdslam/sim/robot_simulator.hpp"
#include "tsdslam/sim/scenario.hpp"
#include "tsdslam/sim/wall_coverage.hpp"
#include "tsdslam/slam/occupancy.hpp"

namespace tsdslam {
namespace {

using Clock = std::chrono::steady_clock;

const std::string kScenario = std::string(TSDSLAM_SOURCE_DIR) + "/deploy/worlds/demo-office.yaml";

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { testing::UseLoopbackDds(); }

  void SetUp() override {
    scenario_ = sim::LoadScenario(kScenario);
    server::ServerConfig& config = config_;
    config.domain_id = 0;
    config.output_dir = ::testing::TempDir() + "/server-test";
    config.map_publish_rate_hz = 2.0;
    // These tests stop and start robots for seconds: a refinement of the resting graph would
    // change the map under them (Viewer.MapPngWhileRunningEqualsTheSavedMap covers it).
    config.refine_after_idle_s = 0.0;
    config.map_rebuild_interval_s = 0.5;  // waitUntilIdle waits for a due rebuild
    server_ = std::make_unique<server::Server>(config);
    server_->start();
  }
  void TearDown() override {
    if (server_) server_->shutdown();
  }

  client::ClientConfig clientConfig(int robot) const {
    const auto& rc = scenario_.robots[static_cast<size_t>(robot)];
    client::ClientConfig c;
    c.robot = rc.name;
    c.geometry = rc.lidar.geometry;
    c.footprint_half_size_m = rc.footprint_half_size_m;
    c.T_map_sensor_start = sim::TruePose(scenario_, robot, rc.start_time_s);
    return c;
  }

  // Sends a scan and waits for its pose; false on timeout.
  static bool SendAndWait(client::RobotClient& client, const slam::LaserScan& scan,
                          client::PoseUpdate* pose, double timeout_s = 5.0) {
    const uint32_t seq = client.publishScan(scan);
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      if (auto p = client.latestPose(); p && p->scan_seq == seq) {
        *pose = *p;
        return true;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return false;
  }

  const server::RobotSnapshot* robotStats(const server::ServerStats& stats, const std::string& name) {
    for (const auto& r : stats.robots) {
      if (r.name == name) return &r;
    }
    return nullptr;
  }

  sim::Scenario scenario_;
  server::ServerConfig config_;
  std::unique_ptr<server::Server> server_;
};

// A server that starts afresh (no map, no robots) while a robot drives on: the robot's refreshed
// announce places it at its latest tracked pose, bridged with odometry to its next scan, not at
// the start pose it first announced.
TEST_F(ServerTest, AFreshServerPlacesARobotAtItsLatestPose) {
  client::ClientConfig cc = clientConfig(0);
  cc.reannounce_interval_s = 0.2;
  client::RobotClient a(cc);
  ASSERT_TRUE(a.waitForServer(10.0));
  sim::RobotSimulator sim(scenario_, 0);
  client::PoseUpdate pose;
  for (int k = 0; k < 60; ++k) {
    auto s = sim.next();
    ASSERT_TRUE(s);
    ASSERT_TRUE(SendAndWait(a, s->scan, &pose)) << "scan " << k;
  }
  ASSERT_EQ(pose.state, tsdslam_wire_STATE_TRACKING);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the refreshed announce goes out
  server_->shutdown();
  server_.reset();
  for (int k = 0; k < 40; ++k) ASSERT_TRUE(sim.next());  // 2 s of driving with no server
  server_ = std::make_unique<server::Server>(config_);
  server_->start();
  ASSERT_TRUE(a.waitForServer(10.0));
  double max_error_m = 0.0;
  int answered = 0;
  for (int k = 0; k < 60; ++k) {
    auto s = sim.next();
    ASSERT_TRUE(s);
    if (!SendAndWait(a, s->scan, &pose, 1.0)) continue;  // the first scans may beat the announce
    ++answered;
    max_error_m = std::max(max_error_m, (pose.T_map_sensor.translation() - s->T_world_sensor.translation()).norm());
  }
  EXPECT_GE(answered, 55);
  EXPECT_LT(max_error_m, 0.05);
  std::printf("fresh server: %d / 60 scans answered, largest error %.4f m\n", answered, max_error_m);
}

TEST_F(ServerTest, TracksASimulatedRobotAndAnswersOnlyIt) {
  client::RobotClient a(clientConfig(0));
  client::RobotClient b(clientConfig(1));
  ASSERT_TRUE(a.waitForServer(10.0));
  ASSERT_TRUE(b.waitForServer(10.0));
  sim::RobotSimulator sim_a(scenario_, 0), sim_b(scenario_, 1);
  double max_error_m = 0.0;
  int answered = 0;
  for (int k = 0; k < 200; ++k) {
    auto sa = sim_a.next();
    auto sb = sim_b.next();
    ASSERT_TRUE(sa && sb);
    client::PoseUpdate pa, pb;
    ASSERT_TRUE(SendAndWait(a, sa->scan, &pa)) << "scan " << k;
    ASSERT_TRUE(SendAndWait(b, sb->scan, &pb)) << "scan " << k;
    answered += 2;
    max_error_m = std::max(max_error_m, (pa.T_map_sensor.translation() - sa->T_world_sensor.translation()).norm());
    max_error_m = std::max(max_error_m, (pb.T_map_sensor.translation() - sb->T_world_sensor.translation()).norm());
  }
  EXPECT_LT(max_error_m, 0.05);
  EXPECT_EQ(a.counters().poses_for_other_robots, 0u);
  EXPECT_EQ(b.counters().poses_for_other_robots, 0u);
  EXPECT_GE(a.counters().poses_received, 200u);
  EXPECT_GE(b.counters().poses_received, 200u);
  ASSERT_TRUE(server_->waitUntilIdle(5.0));
  const server::ServerStats stats = server_->stats();
  ASSERT_EQ(stats.robots.size(), 2u);
  for (const auto& r : stats.robots) {
    EXPECT_EQ(r.counters.received, 200u);
    EXPECT_EQ(r.counters.localized, 200u);
    EXPECT_GT(r.counters.integrated, 20u);
  }
}

// A robot whose odometry turns at once by slip_deg (a wheel lifting off, a gyro glitch) in the
// room it has mapped, 150 scans into its run, then drives on for 250 scans: how many of its
// poses after the slip came back lost, its largest position and heading error over the last 100,
// and the map's occupied cells with no wall of the world within 0.1 m (a rotated copy of the room
// drawn in shows there).
struct SlipRun {
  int lost = 0, after = 0;
  double end_error_m = 0.0, end_heading_error_rad = 0.0;
  sim::MapPhantoms phantoms;
};

class HeadingSlipTest : public ServerTest {
 protected:
  SlipRun drive(double slip_deg) {
    SlipRun run;
    client::RobotClient a(clientConfig(0));
    EXPECT_TRUE(a.waitForServer(10.0));
    sim::RobotSimulator sim(scenario_, 0);
    constexpr int kSlipAt = 150, kScans = 400;
    std::optional<slam::Pose2> D_odom;  // the slip, applied to every odometry pose from kSlipAt on
    client::PoseUpdate pose;
    for (int k = 0; k < kScans; ++k) {
      auto s = sim.next();
      if (!s || !s->scan.T_odom_sensor) {
        ADD_FAILURE() << "the simulator gave no scan with odometry at " << k;
        return run;
      }
      if (k == kSlipAt) {
        // A turn about the robot where it stands: the odometry's later motions stay right.
        const slam::Pose2& T = *s->scan.T_odom_sensor;
        D_odom = T * slam::Pose2{0.0, 0.0, slip_deg * M_PI / 180.0} * T.inverse();
      }
      if (D_odom) s->scan.T_odom_sensor = *D_odom * *s->scan.T_odom_sensor;
      if (!SendAndWait(a, s->scan, &pose)) {
        ADD_FAILURE() << "no pose for scan " << k;
        return run;
      }
      if (k < kSlipAt) continue;
      ++run.after;
      if (pose.state == tsdslam_wire_STATE_LOST) ++run.lost;
      if (k >= kScans - 100) {
        run.end_error_m = std::max(run.end_error_m, (pose.T_map_sensor.translation() - s->T_world_sensor.translation()).norm());
        run.end_heading_error_rad = std::max(run.end_heading_error_rad,
                                             std::abs(slam::WrapAngle(pose.T_map_sensor.theta - s->T_world_sensor.theta)));
      }
    }
    EXPECT_TRUE(server_->waitUntilIdle(10.0));
    run.phantoms = sim::CheckMapPhantoms(scenario_.world, server_->exportMap(), 0.1);
    std::printf("heading slip of %.0f deg: %d of %d poses after it lost; last 100: largest error %.4f m, %.2f deg; "
                "map: %d of %d occupied cells (%.2f %%) with no wall within 0.1 m\n",
                slip_deg, run.lost, run.after, run.end_error_m, run.end_heading_error_rad * 180.0 / M_PI,
                run.phantoms.phantom, run.phantoms.occupied, 100.0 * run.phantoms.ratio());
    return run;
  }
};

// 20 deg: the first match after the slip settles half-way (7 deg) and the next corrects the rest
// (13 deg). Both moved the pose far from its prediction, so neither is drawn in: the robot re-joins
// (TrackerConfig::rejoin_min_correction_*) and tracks on. Without the re-join 12 % of the map's
// occupied cells were a rotated copy. No slip: 1.1 % (furniture edges, noise).
TEST_F(HeadingSlipTest, ARobotWhoseHeadingSlips20DegTracksOnAndDrawsNoRotatedCopy) {
  const SlipRun run = drive(20.0);
  EXPECT_EQ(run.lost, 0);
  EXPECT_LT(run.end_error_m, 0.05);
  EXPECT_LT(run.end_heading_error_rad, 1.0 * M_PI / 180.0);
  EXPECT_LT(run.phantoms.ratio(), 0.02);
}

// 25 deg: beyond the tracking window, so registration fails from the slip on and the robot is
// reported lost. Its first scan after the slip, dead-reckoned at the slipped prediction,
// contradicts the map with 44 % of its returns and is not drawn in
// (LocalizerConfig::guard_max_contradiction_ratio; at 0.45 it was: 18 % of the map's occupied
// cells a rotated copy). It stays lost: the guard takes its contradicting returns, which move
// with it, for a tilted LIDAR's and holds its loop-search probes back.
TEST_F(HeadingSlipTest, ARobotWhoseHeadingSlips25DegIsReportedLostAndDrawsNoRotatedCopy) {
  const SlipRun run = drive(25.0);
  EXPECT_GE(run.lost, run.after - 5);
  EXPECT_LT(run.phantoms.ratio(), 0.02);
}

// With the lost search on (LocalizerConfig::lost_after_failed_scans 6; off by default, see
// there) the robot is found again after 6 failures, re-joins and tracks on, at 25 and at 45 deg.
TEST_F(HeadingSlipTest, WithTheLostSearchARobotWhoseHeadingSlips25Or45DegIsFoundAgain) {
  for (const double slip_deg : {25.0, 45.0}) {
    server_->shutdown();
    config_.slam.localizer.lost_after_failed_scans = 6;
    config_.output_dir = ::testing::TempDir() + "/server-test-slip-" + std::to_string(static_cast<int>(slip_deg));
    server_ = std::make_unique<server::Server>(config_);
    server_->start();
    const SlipRun run = drive(slip_deg);
    EXPECT_GE(run.lost, 1) << slip_deg << " deg";
    EXPECT_LE(run.lost, 20) << slip_deg << " deg";  // a second at 20 Hz
    EXPECT_LT(run.end_error_m, 0.05) << slip_deg << " deg";
    EXPECT_LT(run.end_heading_error_rad, 1.0 * M_PI / 180.0) << slip_deg << " deg";
    EXPECT_LT(run.phantoms.ratio(), 0.02) << slip_deg << " deg";
  }
}

TEST_F(ServerTest, StoppingSlamFreezesTheMapAndResumingTracksAgain) {
  client::RobotClient a(clientConfig(0));
  ASSERT_TRUE(a.waitForServer(10.0));
  client::CommandClient commands(0, "", "lan");
  sim::RobotSimulator sim(scenario_, 0);
  client::PoseUpdate pose;
  for (int k = 0; k < 60; ++k) {
    auto s = sim.next();
    ASSERT_TRUE(s);
    ASSERT_TRUE(SendAndWait(a, s->scan, &pose));
  }
  ASSERT_TRUE(server_->waitUntilIdle(5.0));
  ASSERT_TRUE(commands.stopSlam("r1"));
  // Wait until the command took effect: poses come back in state SLAM_OFF.
  bool off = false;
  for (int k = 0; k < 100 && !off; ++k) {
    auto s = sim.next();
    ASSERT_TRUE(s);
    ASSERT_TRUE(SendAndWait(a, s->scan, &pose));
    off = pose.state == tsdslam_wire_STATE_SLAM_OFF;
  }
  ASSERT_TRUE(off);
  ASSERT_TRUE(server_->waitUntilIdle(5.0));
  const uint32_t integrated_before = robotStats(server_->stats(), "r1")->counters.integrated;
  const slam::OccupancyGrid map_before = server_->exportMap();
  for (int k = 0; k < 100; ++k) {  // 5 s of driving with SLAM off
    auto s = sim.next();
    ASSERT_TRUE(s);
    ASSERT_TRUE(SendAndWait(a, s->scan, &pose));
    EXPECT_EQ(pose.state, tsdslam_wire_STATE_SLAM_OFF);
  }
  ASSERT_TRUE(server_->waitUntilIdle(5.0));
  EXPECT_EQ(robotStats(server_->stats(), "r1")->counters.integrated, integrated_before);
  const slam::OccupancyGrid map_after = server_->exportMap();
  EXPECT_EQ(map_after.cells, map_before.cells) << "the map changed while SLAM was off";

  // Resume at the true pose of the next scan.
  const double next_t = sim.nextStampS();
  ASSERT_TRUE(commands.startSlam("r1", sim::TruePose(scenario_, 0, next_t)));
  double max_error_m = 0.0;
  int tracking = 0;
  for (int k = 0; k < 100; ++k) {
    auto s = sim.next();
    ASSERT_TRUE(s);
    ASSERT_TRUE(SendAndWait(a, s->scan, &pose));
    if (pose.state == tsdslam_wire_STATE_TRACKING) {
      ++tracking;
      max_error_m = std::max(max_error_m, (pose.T_map_sensor.translation() - s->T_world_sensor.translation()).norm());
    }
  }
  EXPECT_GT(tracking, 90);
  EXPECT_LT(max_error_m, 0.05);
  ASSERT_TRUE(server_->waitUntilIdle(5.0));
  EXPECT_GT(robotStats(server_->stats(), "r1")->counters.integrated, integrated_before);
}

TEST_F(ServerTest, RejectsAndCountsBadScans) {
  client::RobotClient a(clientConfig(0));
  ASSERT_TRUE(a.waitForServer(10.0));
  // A raw writer that can send anything, as a faulty or hostile robot would.
  dds::Participant participant({0, ""});
  dds::Topic<tsdslam_wire_LaserScan> topic(participant);
  dds::Entity publisher = dds::CreatePublisher(participant, dds::RobotPartition("r1"));
  dds::Writer<tsdslam_wire_LaserScan> writer(publisher.get(), topic, dds::ScanQos(dds::LinkProfile::kLan));
  dds::Entity ghost_publisher = dds::CreatePublisher(participant, dds::RobotPartition("ghost"));
  dds::Writer<tsdslam_wire_LaserScan> ghost_writer(ghost_publisher.get(), topic, dds::ScanQos(dds::LinkProfile::kLan));
  // Writes "r1" scans from r2's partition: an impostor, rejected.
  dds::Entity impostor_publisher = dds::CreatePublisher(participant, dds::RobotPartition("r2"));
  dds::Writer<tsdslam_wire_LaserScan> impostor(impostor_publisher.get(), topic, dds::ScanQos(dds::LinkProfile::kLan));
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while ((writer.matchedReaders() == 0 || ghost_writer.matchedReaders() == 0 || impostor.matchedReaders() == 0) &&
         Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  sim::RobotSimulator sim(scenario_, 0);
  client::PoseUpdate pose;
  auto good = sim.next();
  ASSERT_TRUE(SendAndWait(a, good->scan, &pose));  // seq 0 from the real client

  auto send = [&](const slam::LaserScan& scan, const std::string& robot, uint32_t seq,
                  const std::function<void(tsdslam_wire_LaserScan&)>& spoil) {
    dds::WireScan w;
    dds::ToWire(scan, robot, seq, tsdslam_wire_RANGES_COMPACT, &w);
    spoil(w.sample);
    ASSERT_TRUE((robot == "ghost" ? ghost_writer : writer).write(w.sample));
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // best effort: no burst
  };
  const slam::LaserScan next = sim.next()->scan;
  send(next, "ghost", 1, [](tsdslam_wire_LaserScan&) {});                       // unknown robot
  send(next, "r1", 1, [](tsdslam_wire_LaserScan& s) { s.geometry.beam_count = 0; });
  send(next, "r1", 1, [](tsdslam_wire_LaserScan& s) { s.geometry.angle_increment_rad = NAN; });
  send(next, "r1", 1, [](tsdslam_wire_LaserScan& s) { s.ranges._length /= 2; });  // truncated
  send(next, "r1", 1, [](tsdslam_wire_LaserScan& s) { s.encoding = 7; });
  send(next, "r1", 1, [](tsdslam_wire_LaserScan& s) { s.T_odom_sensor.x_m = INFINITY; });
  // Valid: another writer speaking for r1 (a restarted client) starts a new run of its scans.
  send(next, "r1", 1, [](tsdslam_wire_LaserScan&) {});
  send(next, "r1", 1, [](tsdslam_wire_LaserScan&) {});                           // replayed seq
  send(next, "r1", 2, [](tsdslam_wire_LaserScan& s) { s.stamp_ns -= 1000000; });  // stamp backwards
  {
    dds::WireScan w;  // the impostor: an r1 scan from outside r1's partition
    dds::ToWire(next, "r1", 3, tsdslam_wire_RANGES_COMPACT, &w);
    impostor.write(w.sample);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const server::ServerStats stats = server_->stats();
  const auto* r1 = robotStats(stats, "r1");
  ASSERT_NE(r1, nullptr);
  EXPECT_EQ(stats.scans_rejected_unknown, 1u);
  EXPECT_EQ(r1->counters.rejected[tsdslam_wire_REJECT_UNKNOWN_ROBOT], 1u);  // the impostor
  EXPECT_EQ(r1->counters.rejected[tsdslam_wire_REJECT_BAD_GEOMETRY], 2u);
  EXPECT_EQ(r1->counters.rejected[tsdslam_wire_REJECT_BAD_RANGES], 2u);
  EXPECT_EQ(r1->counters.rejected[tsdslam_wire_REJECT_BAD_POSE], 1u);
  EXPECT_EQ(r1->counters.rejected[tsdslam_wire_REJECT_SEQUENCE], 1u);
  EXPECT_EQ(r1->counters.rejected[tsdslam_wire_REJECT_STAMP], 1u);
  EXPECT_EQ(r1->counters.received, 2u);
  // The server still serves robots.
  client::RobotClient b(clientConfig(1));
  ASSERT_TRUE(b.waitForServer(10.0));
  sim::RobotSimulator sim_b(scenario_, 1);
  for (int k = 0; k < 5; ++k) {
    auto s = sim_b.next();
    ASSERT_TRUE(SendAndWait(b, s->scan, &pose));
    EXPECT_LT((pose.T_map_sensor.translation() - s->T_world_sensor.translation()).norm(), 0.05);
  }
}

TEST_F(ServerTest, ALateMapSubscriberRebuildsTheWholeMap) {
  client::RobotClient a(clientConfig(0));
  ASSERT_TRUE(a.waitForServer(10.0));
  sim::RobotSimulator sim(scenario_, 0);
  client::PoseUpdate pose;
  for (int k = 0; k < 150; ++k) {
    auto s = sim.next();
    ASSERT_TRUE(s);
    ASSERT_TRUE(SendAndWait(a, s->scan, &pose));
  }
  ASSERT_TRUE(server_->waitUntilIdle(5.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // two publish rounds at 2 Hz
  const slam::OccupancyGrid truth = server_->exportMap();
  // Joins after the map was published: transient-local tiles reach it anyway.
  client::MapClient viewer(0, "", "lan");
  slam::OccupancyGrid rebuilt;
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < deadline) {
    viewer.poll();
    rebuilt = viewer.map();
    if (slam::CountOccupied(rebuilt) == slam::CountOccupied(truth)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(viewer.rejectedTiles(), 0);
  EXPECT_GT(viewer.tileCount(), 20);
  EXPECT_EQ(slam::CountOccupied(rebuilt), slam::CountOccupied(truth));
  EXPECT_NEAR(rebuilt.origin_m.x(), truth.origin_m.x(), 1e-6);
  EXPECT_NEAR(rebuilt.origin_m.y(), truth.origin_m.y(), 1e-6);
}

}  // namespace
}  // namespace tsdslam
