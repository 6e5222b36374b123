// tsdslam-server: the multi-robot SLAM server. main only parses, loads and runs; the lifecycle is
// tsdslam::server::Server. SIGINT / SIGTERM shut it down cleanly and write the map and every
// robot's trajectory to the output directory. SIGHUP restarts the server's DDS participant, so
// DDS Security files (revocation list, certificates, permissions) are read again; the map, robots
// and trajectories carry over through a snapshot.

#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "tsdslam/http/web_view.hpp"
#include "tsdslam/io/trajectory_io.hpp"
#include "tsdslam/server/audit.hpp"
#include "tsdslam/ros2/bridge.hpp"
#include "tsdslam/server/server.hpp"
#include "tsdslam/server/server_config.hpp"

using namespace tsdslam;

int main(int argc, char** argv) {
  CLI::App app{
      "tsdslam-server: multi-robot TSD SLAM over Cyclone DDS.\n"
      "Robots join by announcing themselves (tsdslam-robot, or the tsdslam::client library) or\n"
      "from the config's `robots` list. On SIGINT/SIGTERM (or after --duration) it writes\n"
      "OUTPUT_DIR/map.pgm, map.yaml, map.png, OUTPUT_DIR/NAME.tum per robot and a snapshot\n"
      "(also every server.snapshot_interval_s) that --resume DIR restores after a crash.\n"
      "SIGHUP re-reads the DDS Security files (e.g. a new revocation list from\n"
      "deploy/security/make-pki.sh revoke) by restarting the DDS participant; the map carries over.\n"
      "Set CYCLONEDDS_URI or --dds-config (e.g. deploy/lan.xml) to choose the network.\n"
      "With --ros2 (server.ros2) it also speaks ROS 2 on the wire: robots publishing\n"
      "sensor_msgs/LaserScan on /<ns>/scan (and nav_msgs/Odometry on /<ns>/odom) join, and it\n"
      "publishes /<ns>/pose, /tf and /map for rviz2 (docs/ros2.md).\n"
      "--http [ADDR:]PORT serves the live web view (map, robots, counters, bandwidth) on\n"
      "http://ADDR:PORT/ (ADDR defaults to 127.0.0.1). Another address than loopback lets every\n"
      "host that reaches it see the map and save it: there is no login."};
  std::string config_path, dds_config, profile, output_dir, log_level = "info";
  std::vector<std::string> robots;
  int domain = -1;
  double duration_s = 0.0;
  bool dump_config = false, ros2 = false;
  std::string resume_dir, resume_if_present_dir, http;
  app.add_option("--config", config_path, "YAML settings (see deploy/server.yaml)")->check(CLI::ExistingFile);
  app.add_option("--dds-config", dds_config, "Cyclone DDS XML file (overrides server.dds_config_path)")
      ->check(CLI::ExistingFile);
  app.add_option("--domain", domain, "DDS domain id (overrides server.domain_id)");
  app.add_option("--profile", profile, "link profile lan | radio | jammed (overrides server.link_profile)");
  app.add_option("--output-dir", output_dir, "where map and trajectories are written (overrides server.output_dir)");
  app.add_option("--robot", robots, "add a robot NAME or NAME:x,y,theta (repeatable)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: run until a signal)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  app.add_option("--resume", resume_dir, "restore the snapshot in DIR (map, pose graph, robots, trajectories) before starting")
      ->check(CLI::ExistingDirectory);
  app.add_flag("--ros2", ros2, "run the ROS 2 bridge (sets server.ros2.enabled)");
  app.add_option("--resume-if-present", resume_if_present_dir,
                 "as --resume when DIR holds a snapshot, else start with an empty map (for a service)");
  app.add_option("--http", http, "serve the web view on [ADDR:]PORT (overrides server.http; PORT 0: any free port)");
  app.add_flag("--dump-config", dump_config, "print the effective settings as YAML and exit");
  CLI11_PARSE(app, argc, argv);

  spdlog::set_level(spdlog::level::from_str(log_level));
  server::ServerConfig config;
  try {
    if (!config_path.empty()) config = server::LoadServerConfig(config_path);
    if (!dds_config.empty()) config.dds_config_path = dds_config;
    if (domain >= 0) config.domain_id = static_cast<uint32_t>(domain);
    if (!profile.empty()) config.link_profile = profile;
    if (!output_dir.empty()) config.output_dir = output_dir;
    if (ros2) config.ros2.enabled = true;
    if (!http.empty()) config.http = http;
    for (const std::string& text : robots) {
      server::RobotConfig r;
      const size_t colon = text.find(':');
      r.name = text.substr(0, colon);
      if (colon != std::string::npos) r.T_map_sensor_start = io::ParsePoseText(text.substr(colon + 1));
      config.robots.push_back(r);
    }
    if (auto why = config.validate(); !why.empty()) throw std::runtime_error(why);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tsdslam-server: %s\n", e.what());
    return 2;
  }
  if (dump_config) {
    std::fputs(server::ServerConfigToYaml(config).c_str(), stdout);
    return 0;
  }

  // Signals are taken synchronously by main; every thread inherits the blocked mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  if (resume_dir.empty() && !resume_if_present_dir.empty() &&
      std::filesystem::exists(std::filesystem::path(resume_if_present_dir) / server::kSnapshotFileName)) {
    resume_dir = resume_if_present_dir;
  }

  try {
    // The bridge and the web view outlive the server they observe: the server's threads call into
    // them until they stop.
    std::unique_ptr<ros2::Bridge> bridge;
    std::unique_ptr<http::WebView> web;
    auto server = std::make_unique<server::Server>(config);
    auto attach_observers = [&] {
      if (config.ros2.enabled) {
        bridge = std::make_unique<ros2::Bridge>(server.get(), config);
        server->addObserver(bridge.get());
      }
      if (!config.http.empty()) {
        std::string why;
        const server::HttpListen listen = server::ParseHttpListen(config.http, &why);
        http::WebViewConfig wc;
        wc.address = listen.address;
        wc.port = listen.port;
        wc.save_dir = config.output_dir;
        wc.dds = {config.domain_id, config.dds_config_path.empty() ? "" : io::ReadTextFile(config.dds_config_path)};
        web = std::make_unique<http::WebView>(*server, wc);
        server->addObserver(web.get());
      }
    };
    attach_observers();
    if (!resume_dir.empty()) {
      try {
        server->restore(server::ReadSnapshot(resume_dir));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "tsdslam-server: cannot resume: %s\n", e.what());
        return 3;
      }
    }
    if (web) web->start();
    server->start();
    if (bridge) bridge->start();
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(duration_s));
    for (;;) {
      int sig = 0;
      if (duration_s > 0.0) {
        const double left_s = std::chrono::duration<double>(deadline - Clock::now()).count();
        if (left_s <= 0.0) break;
        timespec timeout{static_cast<time_t>(left_s), static_cast<long>((left_s - static_cast<time_t>(left_s)) * 1e9)};
        sig = sigtimedwait(&signals, nullptr, &timeout);
        if (sig <= 0) continue;  // timeout (the loop ends) or EINTR
      } else if (sigwait(&signals, &sig) != 0) {
        continue;
      }
      if (sig != SIGHUP) {
        spdlog::info("signal {}: shutting down", sig);
        break;
      }
      // The old participant (and its Cyclone domain) must be gone before the new one reads the
      // files: Cyclone reuses a domain that still exists in the process.
      spdlog::info("SIGHUP: restarting the DDS participant to read the security files again");
      if (web) web->stop();
      if (bridge) bridge->shutdown();
      server->shutdown();
      const std::string snapshot_dir = config.snapshot_dir.empty() ? config.output_dir : config.snapshot_dir;
      server->writeSnapshot();
      server.reset();
      bridge.reset();
      web.reset();
      server = std::make_unique<server::Server>(config);
      attach_observers();
      server->restore(server::ReadSnapshot(snapshot_dir));
      if (web) web->start();
      server->start();
      if (bridge) bridge->start();
    }
    if (web) web->stop();
    if (bridge) bridge->shutdown();  // it calls into the server
    server->shutdown();
    server->writeSnapshot();
    server->saveOutputs(config.output_dir);
    const server::ServerStats stats = server->stats();
    for (const auto& r : stats.robots) {
      std::printf("%s: %u received, %u localized, %u integrated, %u dropped, %u lost, %u registration failures, %u runs\n",
                  r.name.c_str(), r.counters.received, r.counters.localized, r.counters.integrated,
                  r.counters.dropped, r.counters.lost, r.counters.registration_failures, r.counters.runs);
    }
    if (bridge) {
      const ros2::BridgeStats b = bridge->stats();
      for (const auto& r : b.robots) {
        std::printf("ros2 %s: %llu scans received, %llu submitted, %llu without odometry, %llu rejected, %llu refused, "
                    "%llu dropped; %llu odometry (%llu rejected); %llu poses published\n",
                    r.ns.c_str(), static_cast<unsigned long long>(r.scans_received),
                    static_cast<unsigned long long>(r.scans_submitted),
                    static_cast<unsigned long long>(r.scans_without_odometry),
                    static_cast<unsigned long long>(r.scans_rejected), static_cast<unsigned long long>(r.scans_refused),
                    static_cast<unsigned long long>(r.scans_dropped), static_cast<unsigned long long>(r.odometry_received),
                    static_cast<unsigned long long>(r.odometry_rejected),
                    static_cast<unsigned long long>(r.poses_published));
      }
      std::printf("ros2: %llu maps, %llu tf messages published\n", static_cast<unsigned long long>(b.maps_published),
                  static_cast<unsigned long long>(b.tf_messages_published));
    }
    std::printf("mapping queue: max depth %zu, overflows %zu; map tiles published %u\n",
                stats.queue_max_depth, stats.queue_overflows, stats.map_tiles_published);
    std::printf("global SLAM: %u nodes (%u covered ones let their scans go), %u loops closed (%u between robots), "
                "%u map corrections, %u rebuilds\n",
                stats.nodes, stats.nodes_released, stats.loops_closed, stats.loops_between_robots, stats.corrections, stats.map_rebuilds);
    const server::SecurityCounters security = server::ReadSecurityCounters();
    std::printf("security: %u unauthenticated participants refused, %u authentication handshakes refused, %u commands refused\n",
                security.unauthenticated_participants_refused, security.auth_handshakes_refused,
                security.commands_refused);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tsdslam-server: %s\n", e.what());
    return 1;
  }
  return 0;
}
