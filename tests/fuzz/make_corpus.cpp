// Seeds the fuzz corpora from real scans: every 25th scan of a CARMEN log, encoded as the
// range-codec target and the wire-scan target read their input, and snapshots (a pose graph of
// a few of those scans, and the same with covered nodes, one of them released; a grid of one
// partition), whole and without their trailer (which the snapshot target appends).
// Usage: make_corpus LOG.clf OUT_DIR
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tsdslam/io/carmen_log.hpp"
#include "tsdslam/io/range_codec.hpp"
#include "tsdslam/server/snapshot.hpp"
#include "tsdslam/slam/global_slam.hpp"
#include "tsdslam/slam/scan.hpp"

namespace {

// A snapshot whole, and without its trailer (size and CRC: 12 bytes).
void WriteSnapshotSeeds(const std::string& dir, const std::string& name, const tsdslam::server::Snapshot& s) {
  const std::vector<uint8_t> bytes = tsdslam::server::SerializeSnapshot(s);
  std::ofstream whole(dir + "/" + name + "-whole", std::ios::binary);
  whole.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  std::ofstream body(dir + "/" + name, std::ios::binary);
  body.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size() - 12));
}

void WriteSnapshotCorpus(const tsdslam::io::CarmenLog& log, const std::string& dir) {
  namespace slam = tsdslam::slam;
  std::filesystem::create_directories(dir);
  const slam::SlamConfig config;
  slam::GlobalSlam global(config);
  global.addRobot();
  global.addRobot();
  tsdslam::server::Snapshot s;
  s.robots.resize(2);
  s.robots[0].name = "r1";
  s.robots[1].name = "r2";
  for (size_t i = 0; i < 6 && i * 25 < log.scans.size(); ++i) {
    const slam::LaserScan& scan = log.scans[i * 25];
    const int robot = static_cast<int>(i % 2);
    const slam::Pose2 pose = scan.T_odom_sensor.value_or(slam::Pose2{});
    const slam::LaserScan integrated = slam::SmoothedScan(scan, config.integration.smoothing_half_window_beams,
                                                          config.integration.smoothing_max_residual_m);
    const int node = global.addNode(robot, scan, integrated, nullptr, pose, nullptr, false);
    tsdslam::server::RobotSnapshotState& r = s.robots[static_cast<size_t>(robot)];
    r.T_map_sensor = pose;
    r.T_odom_sensor_last = scan.T_odom_sensor;
    r.trajectory.push_back({scan.stamp_s, pose});
    r.anchors.push_back({node, slam::Pose2{}});
  }
  s.graph = global.exportState();
  s.graph_robots = {"r1", "r2"};
  WriteSnapshotSeeds(dir, "graph", s);
  // Covered nodes (LoopClosureConfig::covered_radius_m): robot 0's second released its scan,
  // robot 1's second waits to.
  tsdslam::server::Snapshot released = s;
  slam::GlobalSlam::State& g = *released.graph;
  g.nodes[2].covered = true;
  g.nodes[2].has_scan = false;
  g.nodes[2].scan = slam::LaserScan{};
  g.nodes[2].excluded.clear();
  g.nodes[3].covered = true;
  g.robots[1].to_release = {3};
  g.stats.released_nodes = 1;
  if (const std::string why = slam::GlobalSlam::invalidState(g); !why.empty()) {
    std::fprintf(stderr, "make_corpus: released seed: %s\n", why.c_str());
    std::exit(1);
  }
  WriteSnapshotSeeds(dir, "graph-released", released);
  tsdslam::server::Snapshot grid;
  grid.partition_cells = 4;
  grid.partitions.push_back({-1, 2, std::vector<float>(16, 0.05f), std::vector<float>(16, 1.0f)});
  grid.robots = s.robots;
  WriteSnapshotSeeds(dir, "grid", grid);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_corpus LOG.clf OUT_DIR\n");
    return 2;
  }
  const auto log = tsdslam::io::ReadCarmenLog(argv[1]);
  const std::string out = argv[2];
  std::filesystem::create_directories(out + "/range_codec");
  std::filesystem::create_directories(out + "/wire_scan");
  int written = 0;
  for (size_t i = 0; i < log.scans.size(); i += 25) {
    const auto& scan = log.scans[i];
    const auto mm = tsdslam::io::QuantizeRangesMm(scan.ranges_m, scan.geometry.range_max_m);
    const auto bytes = tsdslam::io::EncodeRangesMm(mm);
    const uint16_t beams = static_cast<uint16_t>(mm.size());
    {
      std::ofstream f(out + "/range_codec/scan" + std::to_string(i), std::ios::binary);
      f.write(reinterpret_cast<const char*>(&beams), 2);
      f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    }
    {
      // Field order of fuzz_wire_scan.cpp.
      std::vector<uint8_t> b(32, 0);
      std::memcpy(b.data(), "intel", 5);
      auto put = [&](const auto& v) {
        const auto* p = reinterpret_cast<const uint8_t*>(&v);
        b.insert(b.end(), p, p + sizeof(v));
      };
      put(static_cast<uint32_t>(i));
      put(static_cast<int64_t>(scan.stamp_s * 1e9));
      put(scan.geometry.angle_min_rad);
      put(scan.geometry.angle_increment_rad);
      put(beams);
      put(scan.geometry.range_min_m);
      put(scan.geometry.range_max_m);
      put(static_cast<uint8_t>(1));
      const auto odom = scan.T_odom_sensor.value_or(tsdslam::slam::Pose2{});
      put(odom.x);
      put(odom.y);
      put(odom.theta);
      put(static_cast<uint8_t>(1));  // compact encoding
      b.insert(b.end(), bytes.begin(), bytes.end());
      std::ofstream f(out + "/wire_scan/scan" + std::to_string(i), std::ios::binary);
      f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    }
    ++written;
  }
  WriteSnapshotCorpus(log, out + "/snapshot");
  std::printf("%d seeds per scan target, 4 snapshots, in %s\n", written, out.c_str());
  return 0;
}
