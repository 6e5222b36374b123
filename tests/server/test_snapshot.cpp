// Snapshot files: the pose graph and the trajectory anchors round-trip, a version 1 file (no
// graph) still loads, and corrupt content is refused with its reason, by the parser (sizes,
// counts, checksum) or by the graph's import when the server restores it.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <zlib.h>

#include "tsdslam/server/server.hpp"
#include "tsdslam/server/snapshot.hpp"
#include "tsdslam/slam/global_slam.hpp"

namespace tsdslam::server {
namespace {

slam::LaserScan Scan(double stamp_s, float range_m) {
  slam::LaserScan scan;
  scan.stamp_s = stamp_s;
  scan.geometry.beam_count = 90;
  scan.geometry.angle_increment_rad = M_PI / 90.0;
  scan.ranges_m.assign(90, range_m);
  scan.T_odom_sensor = slam::Pose2{0.1 * stamp_s, 0.0, 0.0};
  return scan;
}

// Two robots with two nodes each, one of them with beams left out.
Snapshot WithGraph() {
  slam::GlobalSlam global{slam::SlamConfig{}};
  global.addRobot();
  global.addRobot();
  const std::vector<uint8_t> excluded(90, 1);
  for (int k = 0; k < 4; ++k) {
    const slam::LaserScan scan = Scan(k, 2.0f + 0.1f * static_cast<float>(k));
    global.addNode(k % 2, scan, scan, k == 3 ? &excluded : nullptr, slam::Pose2{0.5 * k, 0.1 * k, 0.05 * k}, nullptr, false);
  }
  Snapshot s;
  s.graph = global.exportState();
  s.graph_robots = {"r1", "r2"};
  RobotSnapshotState r;
  r.name = "r1";
  r.T_map_sensor = {1.0, 2.0, 0.3};
  r.T_odom_sensor_last = slam::Pose2{4.0, 5.0, 0.6};
  r.trajectory = {{0.0, {0.0, 0.0, 0.0}}, {1.0, {0.5, 0.1, 0.05}}};
  r.anchors = {{0, {0.0, 0.0, 0.0}}, {2, {0.01, -0.02, 0.003}}};
  s.robots.push_back(r);
  r.name = "r2";
  r.anchors.clear();
  s.robots.push_back(r);
  return s;
}

// Size and checksum appended to a body (what SerializeSnapshot closes a file with).
std::vector<uint8_t> Closed(std::vector<uint8_t> body) {
  const uint64_t total = body.size() + sizeof(uint64_t) + sizeof(uint32_t);
  const auto* t = reinterpret_cast<const uint8_t*>(&total);
  body.insert(body.end(), t, t + sizeof total);
  const uint32_t crc = static_cast<uint32_t>(crc32(crc32(0L, Z_NULL, 0), body.data(), static_cast<uInt>(body.size())));
  const auto* c = reinterpret_cast<const uint8_t*>(&crc);
  body.insert(body.end(), c, c + sizeof crc);
  return body;
}

std::string ParseError(const std::vector<uint8_t>& bytes) {
  try {
    ParseSnapshot(bytes.data(), bytes.size());
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "parsed";
}

TEST(Snapshot, ThePoseGraphAndTheTrajectoryAnchorsRoundTrip) {
  const Snapshot s = WithGraph();
  const std::vector<uint8_t> bytes = SerializeSnapshot(s);
  const Snapshot read = ParseSnapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(read.graph);
  const slam::GlobalSlam::State& a = *s.graph;
  const slam::GlobalSlam::State& b = *read.graph;
  EXPECT_EQ(read.graph_robots, s.graph_robots);
  ASSERT_EQ(b.nodes.size(), 4u);
  ASSERT_EQ(b.edges.size(), a.edges.size());
  EXPECT_EQ(b.edges.size(), 4u);  // per robot: the tracking edge and the wheel odometry edge
  ASSERT_EQ(b.priors.size(), 2u);
  ASSERT_EQ(b.robots.size(), 2u);
  for (size_t k = 0; k < a.nodes.size(); ++k) {
    EXPECT_EQ(b.nodes[k].robot, a.nodes[k].robot);
    EXPECT_EQ(b.nodes[k].T_map_node.x, a.nodes[k].T_map_node.x);
    EXPECT_EQ(b.nodes[k].T_map_node.theta, a.nodes[k].T_map_node.theta);
    EXPECT_EQ(b.nodes[k].step_m, a.nodes[k].step_m);
    EXPECT_EQ(b.nodes[k].scan.ranges_m, a.nodes[k].scan.ranges_m);
    EXPECT_EQ(b.nodes[k].scan.T_odom_sensor->x, a.nodes[k].scan.T_odom_sensor->x);
  }
  EXPECT_TRUE(b.nodes[0].excluded.empty());
  EXPECT_EQ(b.nodes[3].excluded, std::vector<uint8_t>(90, 1));
  for (size_t e = 0; e < a.edges.size(); ++e) {
    EXPECT_EQ(b.edges[e].from, a.edges[e].from);
    EXPECT_EQ(b.edges[e].to, a.edges[e].to);
    EXPECT_EQ(b.edges[e].information, a.edges[e].information);
  }
  EXPECT_EQ(b.priors[1].information, a.priors[1].information);
  EXPECT_EQ(b.robots[1].last_node, 3);
  EXPECT_EQ(b.robots[1].travel_m, a.robots[1].travel_m);
  EXPECT_EQ(b.stats.nodes, 4);
  ASSERT_EQ(read.robots.size(), 2u);
  ASSERT_EQ(read.robots[0].anchors.size(), 2u);
  EXPECT_EQ(read.robots[0].anchors[1].node, 2);
  EXPECT_EQ(read.robots[0].anchors[1].T_node_sensor.y, -0.02);
  EXPECT_TRUE(read.robots[1].anchors.empty());
  EXPECT_TRUE(read.partitions.empty());
  EXPECT_EQ(slam::GlobalSlam::invalidState(b), "");
}

TEST(Snapshot, ReleasedNodesRoundTripWithoutTheirScans) {
  // Robot 0's second node covered and released, robot 1's covered and waiting to be.
  Snapshot s = WithGraph();
  const size_t full = SerializeSnapshot(s).size();
  slam::GlobalSlam::State& g = *s.graph;
  g.nodes[2].covered = true;
  g.nodes[2].has_scan = false;
  g.nodes[2].scan = slam::LaserScan{};
  g.nodes[3].covered = true;
  g.robots[1].to_release = {3};
  g.stats.released_nodes = 1;
  ASSERT_EQ(slam::GlobalSlam::invalidState(g), "");
  const std::vector<uint8_t> bytes = SerializeSnapshot(s);
  // The released node's 90 ranges are not written.
  EXPECT_LE(bytes.size() + 90 * sizeof(float), full);
  const Snapshot read = ParseSnapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(read.graph);
  const slam::GlobalSlam::State& b = *read.graph;
  ASSERT_EQ(b.nodes.size(), 4u);
  EXPECT_FALSE(b.nodes[2].has_scan);
  EXPECT_TRUE(b.nodes[2].scan.ranges_m.empty());
  EXPECT_TRUE(b.nodes[2].covered);
  EXPECT_EQ(b.nodes[2].stamp_s, g.nodes[2].stamp_s);
  EXPECT_EQ(b.nodes[2].T_odom_sensor->x, g.nodes[2].T_odom_sensor->x);
  EXPECT_TRUE(b.nodes[3].has_scan);
  EXPECT_TRUE(b.nodes[3].covered);
  EXPECT_EQ(b.nodes[3].scan.stamp_s, g.nodes[3].stamp_s);
  EXPECT_FALSE(b.nodes[1].covered);
  EXPECT_EQ(b.robots[1].to_release, std::vector<int>{3});
  EXPECT_TRUE(b.robots[0].to_release.empty());
  EXPECT_EQ(b.stats.released_nodes, 1);
  EXPECT_EQ(slam::GlobalSlam::invalidState(b), "");
  // The server takes it over: the released node stays without its scan.
  ServerConfig config;
  config.output_dir = ::testing::TempDir() + "/snapshot-released";
  Server server(config);
  server.restore(read);
  EXPECT_EQ(server.stats().nodes_released, 1u);
}

TEST(Snapshot, AVersion1FileWithoutAGraphStillLoads) {
  // Version 1: the grid and the robots, no anchors after a trajectory, no graph flag.
  Snapshot s;
  s.partition_cells = 4;
  s.partitions.push_back({3, -2, std::vector<float>(16, 0.04f), std::vector<float>(16, 2.0f)});
  RobotSnapshotState r;
  r.name = "old";
  r.trajectory = {{7.0, {1.0, 2.0, 3.0}}};
  s.robots.push_back(r);
  std::vector<uint8_t> bytes = SerializeSnapshot(s);
  bytes.resize(bytes.size() - 12 - 1 - 4);  // the trailer, the graph flag, the anchor count
  const uint32_t version = 1;
  std::memcpy(bytes.data() + 8, &version, sizeof version);
  const Snapshot read = ParseSnapshot(Closed(bytes).data(), Closed(bytes).size());
  EXPECT_FALSE(read.graph);
  ASSERT_EQ(read.partitions.size(), 1u);
  EXPECT_EQ(read.partitions[0].py, -2);
  EXPECT_EQ(read.partitions[0].weight[15], 2.0f);
  ASSERT_EQ(read.robots.size(), 1u);
  EXPECT_EQ(read.robots[0].trajectory[0].pose.theta, 3.0);
  EXPECT_TRUE(read.robots[0].anchors.empty());
  // A version from the future is refused.
  const uint32_t future = 3;
  std::memcpy(bytes.data() + 8, &future, sizeof future);
  EXPECT_EQ(ParseError(Closed(bytes)), "snapshot: version 3 not supported");
}

TEST(Snapshot, CorruptFilesAreRefusedWithTheReason) {
  std::vector<uint8_t> bytes = SerializeSnapshot(WithGraph());
  std::vector<uint8_t> flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x40;
  EXPECT_EQ(ParseError(flipped), "snapshot: checksum mismatch (corrupt)");
  std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(bytes.size() / 3));
  EXPECT_NE(ParseError(cut).find("snapshot: truncated"), std::string::npos);
  // Behind a valid checksum: a node count the bytes left cannot hold allocates nothing.
  std::vector<uint8_t> body(bytes.begin(), bytes.end() - 12);
  const Snapshot s = WithGraph();
  Snapshot without_nodes = s;
  without_nodes.graph->nodes.clear();
  // The node count comes right after the graph's robots: the first byte where a file without
  // nodes differs.
  std::vector<uint8_t> prefix = SerializeSnapshot(without_nodes);
  size_t at = 0;
  while (at < prefix.size() && prefix[at] == body[at]) ++at;
  ASSERT_GT(at, 100u);
  const uint32_t huge = 40'000'000;
  std::vector<uint8_t> counted = body;
  std::memcpy(counted.data() + at, &huge, sizeof huge);
  EXPECT_EQ(ParseError(Closed(counted)), "snapshot: bad graph node count");
  body.push_back(0);
  EXPECT_EQ(ParseError(Closed(body)), "snapshot: trailing content");
}

TEST(Snapshot, AGraphThatDoesNotFitTogetherIsRefusedByTheRestore) {
  Snapshot s = WithGraph();
  s.graph->edges[1].to = 9;
  const std::vector<uint8_t> bytes = SerializeSnapshot(s);
  const Snapshot read = ParseSnapshot(bytes.data(), bytes.size());
  ServerConfig config;
  config.output_dir = ::testing::TempDir() + "/snapshot-test";
  Server server(config);
  try {
    server.restore(read);
    FAIL() << "restored";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "snapshot: pose graph: edge between nodes out of range");
  }
  Snapshot unnamed = WithGraph();
  unnamed.graph_robots.pop_back();
  Server other(config);
  EXPECT_THROW(other.restore(unnamed), std::runtime_error);
}

}  // namespace
}  // namespace tsdslam::server
