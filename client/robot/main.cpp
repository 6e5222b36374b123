// tsdslam-robot: one robot's side of tsdslam. It replays a CARMEN log or simulates robot K of a
// scenario in real time, publishes the scans (with odometry) through tsdslam::client, prints the
// poses the server answers and writes them as TUM.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "tsdslam/client/robot_client.hpp"
#include "tsdslam/io/carmen_log.hpp"
#include "tsdslam/io/map_io.hpp"
#include "tsdslam/io/trajectory_io.hpp"
#include "tsdslam/sim/robot_simulator.hpp"
#include "tsdslam/sim/scenario.hpp"

using namespace tsdslam;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// --lockstep: how long a replayed scan waits for the previous one's answer at most, polled this
// often (a localization takes a few milliseconds).
constexpr std::chrono::seconds kLockstepTimeout{2};
constexpr std::chrono::microseconds kLockstepPoll{200};
// Polling while the last answers, and then the map's tiles, come in.
constexpr std::chrono::milliseconds kAnswerPoll{10};
constexpr std::chrono::milliseconds kMapPoll{50};

// The shared epoch is Unix time (robot processes of one run agree on it), but the schedule runs on
// the steady clock: a step of the wall clock (NTP setting a fresh machine's time) must not make a
// simulated robot skip or burst seconds of scans.
Clock::time_point SteadyFromUnixS(double unix_s) {
  const double ahead_s =
      unix_s - std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(ahead_s));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tsdslam-robot: a robot client of tsdslam-server.\n"
      "  --replay FILE.clf   sends a CARMEN log's scans (and odometry) at --speed x real time\n"
      "  --sim SCENARIO.yaml --robot K   simulates robot K (index or name) of a scenario in real time\n"
      "Poses from the server are printed and written to --trajectory (TUM, stamped with the scans'\n"
      "stamps). Set CYCLONEDDS_URI or --dds-config to choose the network."};
  std::string id, replay, sim, robot_key, start_pose_text, trajectory_path, gt_path, dds_config,
      profile = "lan";
  double speed = 1.0, epoch_s = 0.0, wait_server_s = 15.0, linger_s = 1.0, duration_s = 0.0;
  int domain = 0;
  double silence_at_s = -1.0, silence_for_s = 0.0;
  bool adaptive = false;
  std::string map_out;
  double map_wait_s = 10.0;
  double min_rate_hz = 2.0;
  double reannounce_interval_s = client::ClientConfig{}.reannounce_interval_s;
  bool no_odom = false, quiet = false, lockstep = false, raw_ranges = false, slam_off = false;
  app.add_option("--id", id, "robot name, 1-31 characters of [A-Za-z0-9_-]")->required();
  auto* replay_opt = app.add_option("--replay", replay, "CARMEN log to replay")->check(CLI::ExistingFile);
  auto* sim_opt = app.add_option("--sim", sim, "scenario YAML to simulate (deploy/worlds/)")->check(CLI::ExistingFile);
  replay_opt->excludes(sim_opt);
  app.add_option("--robot", robot_key, "with --sim: the robot's index or name in the scenario (default: --id)");
  app.add_option("--speed", speed, "with --replay: playback speed (1 = real time)")->check(CLI::PositiveNumber);
  app.add_flag("--lockstep", lockstep, "with --replay: send the next scan only when the previous one's pose arrived (no drops); as fast as the server answers, or at most --speed when given");
  app.add_option("--epoch", epoch_s, "with --sim: Unix time of scenario time 0 (robots of one run share it; default now); a robot started after it (restarted mid-run) begins at the present, where its scenario has taken it");
  app.add_option("--start-pose", start_pose_text, "x,y,theta of the sensor in the map at the start (default: replay: the first odometry pose; sim: the true start)");
  app.add_option("--trajectory", trajectory_path, "write the received poses here (TUM)");
  app.add_option("--ground-truth", gt_path, "with --sim: write the true poses here (TUM)");
  app.add_option("--duration", duration_s, "stop after this many seconds of data (0: all)");
  app.add_option("--domain", domain, "DDS domain id");
  app.add_option("--dds-config", dds_config, "Cyclone DDS XML file (default: CYCLONEDDS_URI)")->check(CLI::ExistingFile);
  app.add_option("--profile", profile, "link profile lan | radio | jammed");
  app.add_option("--wait-server", wait_server_s, "seconds to wait for the server before giving up");
  app.add_option("--linger", linger_s, "seconds to wait for the last poses after the last scan");
  app.add_flag("--no-odom", no_odom, "do not send odometry");
  app.add_option("--map-out", map_out, "subscribe to the shared map (costs downlink) and write PREFIX.pgm/.yaml at the end");
  app.add_option("--map-wait", map_wait_s, "with --map-out: seconds to keep receiving tiles after the last scan");
  app.add_flag("--adaptive", adaptive, "with --sim: adapt the scan rate to the link (fewer scans when poses come back late or not at all)");
  app.add_option("--min-rate", min_rate_hz, "with --adaptive: the floor of the scan rate (Hz)");
  app.add_option("--silence-at", silence_at_s, "with --sim: stop sending at this scenario time (a radio blackout) ...");
  app.add_option("--silence-for", silence_for_s, "... for this many seconds (the robot keeps driving)");
  app.add_flag("--raw-ranges", raw_ranges, "send 2 bytes per beam instead of the compact encoding");
  app.add_flag("--slam-off", slam_off, "announce with SLAM switched off");
  app.add_option("--reannounce-interval", reannounce_interval_s,
                 "seconds between refreshes of the announce with the latest tracked pose (a server restarted "
                 "afresh places the robot there); 0: announce once")->check(CLI::NonNegativeNumber);
  app.add_flag("--quiet", quiet, "do not print every pose");
  CLI11_PARSE(app, argc, argv);
  if (replay.empty() == sim.empty()) {
    std::fprintf(stderr, "tsdslam-robot: give exactly one of --replay or --sim (see --help)\n");
    return 2;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  try {
    // The scan source.
    io::CarmenLog log;
    std::unique_ptr<sim::Scenario> scenario;
    std::unique_ptr<sim::RobotSimulator> simulator;
    int sim_robot = -1;
    double late_s = 0.0;  // with --sim: scenario time already past when this process started
    client::ClientConfig cc;
    cc.robot = id;
    cc.domain_id = static_cast<uint32_t>(domain);
    cc.link_profile = profile;
    cc.compact_ranges = !raw_ranges;
    cc.reannounce_interval_s = reannounce_interval_s;
    cc.slam_enabled = !slam_off;
    cc.rate.min_rate_hz = min_rate_hz;
    if (!dds_config.empty()) cc.dds_config = io::ReadTextFile(dds_config);
    if (!replay.empty()) {
      log = io::ReadCarmenLog(replay);
      if (log.scans.empty()) throw std::runtime_error(replay + ": no scans");
      for (const auto& e : log.errors) {
        std::fprintf(stderr, "%s:%d: skipped: %s\n", replay.c_str(), e.line_number, e.reason.c_str());
      }
      cc.geometry = log.scans.front().geometry;
      // As tsdslam-offline: the map frame is the odometry frame of the first scan.
      if (log.scans.front().T_odom_sensor && !no_odom) cc.T_map_sensor_start = *log.scans.front().T_odom_sensor;
    } else {
      scenario = std::make_unique<sim::Scenario>(sim::LoadScenario(sim));
      const std::string key = robot_key.empty() ? id : robot_key;
      sim_robot = sim::FindRobot(*scenario, key);
      if (sim_robot < 0) {
        char* end = nullptr;
        const long k = std::strtol(key.c_str(), &end, 10);
        if (end != key.c_str() && *end == '\0' && k >= 0 &&
            k < static_cast<long>(scenario->robots.size())) {
          sim_robot = static_cast<int>(k);
        }
      }
      if (sim_robot < 0) throw std::runtime_error(sim + ": no robot '" + key + "'");
      simulator = std::make_unique<sim::RobotSimulator>(*scenario, sim_robot);
      const auto& rc = scenario->robots[static_cast<size_t>(sim_robot)];
      cc.geometry = rc.lidar.geometry;
      cc.footprint_half_size_m = rc.footprint_half_size_m;
      // A robot restarted mid-run (its epoch past) starts where the scenario has taken it.
      const double now_unix_s = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
      late_s = epoch_s > 0 ? std::max(0.0, now_unix_s - epoch_s) : 0.0;
      cc.T_map_sensor_start = sim::TruePose(*scenario, sim_robot, std::max(rc.start_time_s, late_s));
      if (!gt_path.empty()) {
        // In the robot's clock, as its scans are stamped.
        io::Trajectory truth = sim::GroundTruth(*scenario, sim_robot);
        for (io::StampedPose& p : truth) p.stamp_s += rc.clock_offset_s;
        io::WriteTum(gt_path, truth);
      }
    }
    if (!start_pose_text.empty()) cc.T_map_sensor_start = io::ParsePoseText(start_pose_text);

    client::RobotClient robot(cc);
    std::unique_ptr<client::MapClient> map_client;
    if (!map_out.empty()) map_client = std::make_unique<client::MapClient>(cc.domain_id, cc.dds_config, cc.link_profile);
    std::mutex mutex;
    std::map<uint32_t, io::StampedPose> poses;  // by scan seq
    std::atomic<uint32_t> last_answered{0};
    std::atomic<bool> any_answer{false};
    robot.onPose([&](const client::PoseUpdate& u) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        poses[u.scan_seq] = {u.scan_stamp_s, u.T_map_sensor};
      }
      last_answered = u.scan_seq;
      any_answer = true;
      if (!quiet) {
        std::printf("%s seq %u t %.3f pose %.3f %.3f %.4f state %u latency %.1f ms\n", id.c_str(),
                    u.scan_seq, u.scan_stamp_s, u.T_map_sensor.x, u.T_map_sensor.y,
                    u.T_map_sensor.theta, u.state, u.latency_s * 1e3);
      }
    });
    if (!robot.waitForServer(wait_server_s)) {
      throw std::runtime_error("no tsdslam-server found within " + std::to_string(wait_server_s) + " s");
    }

    size_t sent = 0;
    if (!replay.empty()) {
      const double t0_log = log.scans.front().stamp_s;
      const bool paced = !lockstep || app.count("--speed") > 0;
      const auto t0 = std::chrono::steady_clock::now();
      for (auto& scan : log.scans) {
        if (g_stop) break;
        if (duration_s > 0 && scan.stamp_s - t0_log > duration_s) break;
        if (no_odom) scan.T_odom_sensor.reset();
        // At --speed times the log's pace (with --lockstep only when --speed is given); with
        // --lockstep also not before the previous scan's pose came back (none dropped).
        if (paced) {
          std::this_thread::sleep_until(
              t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>((scan.stamp_s - t0_log) / speed)));
        }
        if (lockstep) {
          const auto deadline = std::chrono::steady_clock::now() + kLockstepTimeout;
          while (sent > 0 && !(any_answer && last_answered + 1 >= sent) &&
                 std::chrono::steady_clock::now() < deadline && !g_stop) {
            std::this_thread::sleep_for(kLockstepPoll);
          }
        }
        robot.publishScan(scan);
        ++sent;
      }
    } else {
      const Clock::time_point epoch = epoch_s > 0 ? SteadyFromUnixS(epoch_s) : Clock::now();
      // Restarted mid-run: the scans whose time passed before this process could send are skipped.
      const double skip_before_s = late_s > 0 ? std::chrono::duration<double>(Clock::now() - epoch).count() : 0.0;
      while (!g_stop) {
        const double t = simulator->nextStampS();
        if (t > scenario->duration_s || (duration_s > 0 && t > duration_s)) break;
        std::this_thread::sleep_until(epoch + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(t)));
        auto s = simulator->next();
        if (!s) break;
        if (t < skip_before_s) continue;  // before this process ran (the odometry still moves on)
        s->scan.stamp_s += scenario->robots[static_cast<size_t>(sim_robot)].clock_offset_s;  // the robot's clock
        if (no_odom) s->scan.T_odom_sensor.reset();
        if (silence_at_s >= 0.0 && t >= silence_at_s && t < silence_at_s + silence_for_s) continue;
        if (map_client) map_client->poll();
        if (adaptive) {
          if (robot.offerScan(s->scan)) ++sent;
        } else {
          robot.publishScan(s->scan);
          ++sent;
        }
      }
    }
    // Wait for the last answers.
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(linger_s));
    while (std::chrono::steady_clock::now() < deadline && !(any_answer && last_answered + 1 >= sent)) {
      std::this_thread::sleep_for(kAnswerPoll);
    }
    if (map_client) {
      const auto map_deadline = std::chrono::steady_clock::now() +
                                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(map_wait_s));
      while (std::chrono::steady_clock::now() < map_deadline && !g_stop) {
        map_client->poll();
        std::this_thread::sleep_for(kMapPoll);
      }
      const slam::OccupancyGrid map = map_client->map();
      if (map.width > 0) io::WriteMapServer(map_out, map);
      std::printf("%s: map of %d tiles received (%d rejected)\n", id.c_str(), map_client->tileCount(),
                  map_client->rejectedTiles());
    }
    io::Trajectory trajectory;
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (const auto& [seq, p] : poses) trajectory.push_back(p);
    }
    if (!trajectory_path.empty()) io::WriteTum(trajectory_path, trajectory);
    const client::ClientCounters c = robot.counters();
    std::printf("%s: %zu scans sent, %llu poses received (%.1f %%), %llu for other robots\n",
                id.c_str(), sent, static_cast<unsigned long long>(c.poses_received),
                sent ? 100.0 * c.poses_received / sent : 0.0,
                static_cast<unsigned long long>(c.poses_for_other_robots));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tsdslam-robot: %s\n", e.what());
    return 1;
  }
  return 0;
}
