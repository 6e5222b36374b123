#include "tsdslam/server/server_config.hpp"

#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "tsdslam/dds/qos.hpp"
#include "tsdslam/dds/wire.hpp"
#include "tsdslam/io/config.hpp"
#include "tsdslam/io/yaml_reader.hpp"

namespace tsdslam::server {
namespace {

// A pose [x_m, y_m, theta_rad].
io::yaml::Binding PoseBinding(const std::string& key, const std::string& comment, slam::Pose2* pose,
                              std::optional<slam::Pose2>* optional_pose = nullptr) {
  return {key, comment,
          [pose, optional_pose](io::yaml::MapReader& map, const std::string& k) {
            const std::vector<double> v = io::yaml::AsNumbers(map.source(), map.require(k), map.keyPath(k), 3);
            const slam::Pose2 p{v[0], v[1], v[2]};
            if (optional_pose != nullptr) *optional_pose = p;
            if (pose != nullptr) *pose = p;
          },
          [pose, optional_pose] {
            const slam::Pose2 p = optional_pose != nullptr ? optional_pose->value_or(slam::Pose2{}) : *pose;
            std::ostringstream out;
            out << "[" << p.x << ", " << p.y << ", " << p.theta << "]";
            return out.str();
          }};
}

// One entry of `server.ros2.robots`.
std::vector<io::yaml::Binding> Ros2RobotBindings(Ros2RobotConfig* r) {
  using io::yaml::Bind;
  return {
      Bind("namespace", &r->ns, "its ROS 2 namespace, also its tsdslam name"),
      PoseBinding("start_pose", "[x_m, y_m, theta_rad] of base_link in the map when it starts", nullptr, &r->T_map_base_start),
      PoseBinding("laser_pose", "[x_m, y_m, theta_rad] of the laser in base_link", &r->T_base_laser),
      Bind("odom_frame", &r->odom_frame, "its odometry frame (empty: the odometry's frame_id)"),
      Bind("footprint_half_size_m", &r->footprint_half_size_m, "half-size of its square footprint"),
  };
}

// The `server.ros2` section: a map of its own, with the list of known ROS 2 robots.
std::vector<io::yaml::Binding> Ros2Bindings(Ros2Config* c) {
  using io::yaml::Bind;
  io::yaml::Binding robots{
      "robots", "ROS 2 robots known in advance: namespace, start_pose, laser_pose, odom_frame, footprint_half_size_m",
      [c](io::yaml::MapReader& map, const std::string& key) {
        const YAML::Node list = map.require(key);
        if (!list.IsSequence()) io::yaml::Fail(map.source(), list, map.keyPath(key), "expected a list");
        c->robots.clear();
        for (size_t i = 0; i < list.size(); ++i) {
          io::yaml::MapReader entry(map.source(), list[i], map.keyPath(key) + "[" + std::to_string(i) + "]");
          Ros2RobotConfig robot;
          io::yaml::ReadBindings(entry, Ros2RobotBindings(&robot));
          c->robots.push_back(robot);
        }
      },
      [c] {
        if (c->robots.empty()) return std::string("[]");
        std::string out;
        for (Ros2RobotConfig r : c->robots) {
          const std::vector<io::yaml::Binding> bindings = Ros2RobotBindings(&r);
          for (size_t k = 0; k < bindings.size(); ++k) {
            if (bindings[k].key == "start_pose" && !r.T_map_base_start) continue;
            out += std::string(k == 0 ? "\n      - " : "\n        ") + bindings[k].key + ": " + bindings[k].write();
          }
        }
        return out;
      }};
  return {
      Bind("enabled", &c->enabled, "run the ROS 2 bridge (tsdslam-server --ros2, docs/ros2.md): ROS 2 robots and rviz2 on the wire, no ROS installed"),
      Bind("discover", &c->discover, "robots publishing sensor_msgs/LaserScan on rt/<ns>/scan join by themselves (base_link -> laser: identity)"),
      Bind("map_frame", &c->map_frame, "fixed frame of poses, the map and the map -> odom transforms"),
      Bind("odom_wait_s", &c->odom_wait_s, "a scan newer than the newest odometry waits this long for a later sample"),
      Bind("odom_max_gap_s", &c->odom_max_gap_s, "odometry is interpolated between samples at most this far apart ..."),
      Bind("odom_max_age_s", &c->odom_max_age_s, "... or the newest held for a scan at most this much newer; else the scan goes without odometry"),
      Bind("initialpose_wait_s", &c->initialpose_wait_s, "a robot without a start pose waits this long after its first scan for rt/<ns>/initialpose (0: starts at once)"),
      Bind("tf_lead_s", &c->tf_lead_s, "map -> odom transforms are stamped this far after their scan (as slam_toolbox's transform_timeout)"),
      Bind("map_min_period_s", &c->map_min_period_s, "rt/map (the whole grid each time) at most this often (0: after every map publication)"),
      robots,
  };
}

io::yaml::Binding Ros2Binding(Ros2Config* c) {
  return {"ros2", "ROS 2 bridge settings",
          [c](io::yaml::MapReader& map, const std::string& key) {
            io::yaml::MapReader section(map.source(), map.require(key), map.keyPath(key));
            io::yaml::ReadBindings(section, Ros2Bindings(c));
          },
          [c] { return "\n" + io::yaml::WriteBindings(Ros2Bindings(c), "    ").substr(0, io::yaml::WriteBindings(Ros2Bindings(c), "    ").size() - 1); }};
}

// The `server` section: each key bound to its member, with the comment the dump writes.
std::vector<io::yaml::Binding> ServerBindings(ServerConfig* c) {
  using io::yaml::Bind;
  return {
      Bind("domain_id", &c->domain_id, "DDS domain of all tsdslam traffic"),
      Bind("dds_config_path", &c->dds_config_path, "Cyclone DDS configuration file (deploy/lan.xml, radio.xml, jammed.xml); empty: CYCLONEDDS_URI"),
      Bind("link_profile", &c->link_profile, "per-topic QoS: lan, radio or jammed"),
      Bind("map_publish_rate_hz", &c->map_publish_rate_hz, "how often changed map tiles are published"),
      Bind("pose_batch", &c->pose_batch, "poses per sample for robots faster than 25 Hz (0: lan 1, radio/jammed 2)"),
      Bind("silent_after_s", &c->silent_after_s, "a robot without scans for this long is reported lost; on return it is bridged with odometry"),
      Bind("status_rate_hz", &c->status_rate_hz, "how often robot status is published"),
      Bind("mapping_queue_capacity", &c->mapping_queue_capacity, "localized scans waiting for integration; beyond this a scan is not integrated (counted)"),
      Bind("own_integration_wait_ms", &c->own_integration_wait_ms, "wait up to this long for a robot's previous scan to be integrated before localizing its next (0: never)"),
      Bind("founding_window_s", &c->slam.tracker.founding_window_s, "robots with a start pose whose first scan comes this soon after the map's first seed it with it"),
      Bind("accept_announced_robots", &c->accept_announced_robots, "robots not listed below may join by announcing themselves"),
      Bind("join_min_accepted_scans", &c->slam.tracker.join_min_accepted_scans, "a robot joining an existing map integrates after this many accepted registrations in a row"),
      Bind("rejoin_min_correction_m", &c->slam.tracker.rejoin_min_correction_m, "a registration that moves the pose farther than this from its prediction re-localized the robot: it re-joins (join_min_accepted_scans) before it writes again (0: off)"),
      Bind("rejoin_min_correction_rad", &c->slam.tracker.rejoin_min_correction_rad, "... or turns it more than this (a slipped heading; 0: off)"),
      Bind("max_stamp_jump_s", &c->max_stamp_jump_s, "a scan stamped this far after the robot's previous one starts a new run (a pause: it re-localizes before it maps again)"),
      Bind("output_dir", &c->output_dir, "map.pgm/.yaml/.png and NAME.tum are written here on shutdown; `save map` commands only write under it"),
      Bind("snapshot_interval_s", &c->snapshot_interval_s, "a snapshot (map, robots, trajectories) is written this often and at shutdown (0: only at shutdown)"),
      Bind("snapshot_dir", &c->snapshot_dir, "where snapshots go (empty: output_dir); restore with tsdslam-server --resume DIR"),
      Bind("http", &c->http, "web view \"[ADDR:]PORT\" (e.g. 8080; ADDR defaults to 127.0.0.1; empty: off); another address than 127.0.0.1 lets anyone who reaches it see the map and robots and save the map: no login"),
      Bind("map_rebuild_interval_s", &c->map_rebuild_interval_s, "after corrections the published map is rebuilt from every node at most this often"),
      Bind("refine_after_idle_s", &c->refine_after_idle_s, "when no robot has added a node for this long, the graph is refined (slam.refinement; 0: only at shutdown)"),
      Bind("require_security", &c->require_security, "refuse to start unless the Cyclone config has <Security> with all its files (deploy/security/)"),
      Ros2Binding(&c->ros2),
  };
}

// One entry of `robots`.
std::vector<io::yaml::Binding> RobotBindings(RobotConfig* r) {
  using io::yaml::Bind;
  io::yaml::Binding start_pose{
      "start_pose", "[x_m, y_m, theta_rad] of its sensor in the map when it starts",
      [r](io::yaml::MapReader& map, const std::string& key) {
        const std::vector<double> v = io::yaml::AsNumbers(map.source(), map.require(key), map.keyPath(key), 3);
        r->T_map_sensor_start = slam::Pose2{v[0], v[1], v[2]};
      },
      [r] {
        const slam::Pose2 p = r->T_map_sensor_start.value_or(slam::Pose2{});
        std::ostringstream out;
        out << "[" << p.x << ", " << p.y << ", " << p.theta << "]";
        return out.str();
      }};
  return {
      Bind("name", &r->name, "1-31 characters of [A-Za-z0-9_-]"),
      start_pose,
      Bind("footprint_half_size_m", &r->footprint_half_size_m, "half-size of its square footprint"),
      Bind("slam_enabled", &r->slam_enabled, "false: the server follows its odometry only"),
  };
}

void ReadRobots(io::yaml::MapReader& root, ServerConfig* c) {
  if (!root.has("robots")) return;
  const YAML::Node list = root.require("robots");
  if (!list.IsSequence()) io::yaml::Fail(root.source(), list, "robots", "expected a list");
  c->robots.clear();
  for (size_t i = 0; i < list.size(); ++i) {
    io::yaml::MapReader entry(root.source(), list[i], "robots[" + std::to_string(i) + "]");
    RobotConfig robot;
    io::yaml::ReadBindings(entry, RobotBindings(&robot));
    c->robots.push_back(robot);
  }
}

}  // namespace

HttpListen ParseHttpListen(const std::string& text, std::string* why) {
  HttpListen listen;
  why->clear();
  const size_t colon = text.rfind(':');
  const std::string port_text = colon == std::string::npos ? text : text.substr(colon + 1);
  if (colon != std::string::npos) {
    listen.address = text.substr(0, colon);
    if (listen.address.empty()) {
      *why = "'" + text + "': empty address before ':'";
      return listen;
    }
  }
  if (port_text.empty() || port_text.size() > 5 ||
      port_text.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port_text) > 65535) {
    *why = "'" + text + "': expected [ADDR:]PORT with PORT in 0..65535";
    return listen;
  }
  listen.port = std::stoi(port_text);
  return listen;
}

std::string Ros2Config::validate() const {
  if (map_frame.empty()) return "server.ros2.map_frame must not be empty";
  if (!(odom_wait_s >= 0.0 && odom_wait_s <= 2.0)) return "server.ros2.odom_wait_s must be in [0, 2]";
  if (!(odom_max_gap_s > 0.0)) return "server.ros2.odom_max_gap_s must be positive";
  if (!(odom_max_age_s >= 0.0)) return "server.ros2.odom_max_age_s must be >= 0";
  if (!(initialpose_wait_s >= 0.0 && initialpose_wait_s <= 600.0)) {
    return "server.ros2.initialpose_wait_s must be in [0, 600]";
  }
  if (!(tf_lead_s >= 0.0 && tf_lead_s <= 10.0)) return "server.ros2.tf_lead_s must be in [0, 10]";
  if (!(map_min_period_s >= 0.0 && map_min_period_s <= 3600.0)) {
    return "server.ros2.map_min_period_s must be in [0, 3600]";
  }
  std::set<std::string> names;
  for (const Ros2RobotConfig& r : robots) {
    if (auto why = dds::ValidateRobotName(r.ns); !why.empty()) {
      return "server.ros2.robots: namespace: " + why;
    }
    if (!names.insert(r.ns).second) return "server.ros2.robots: namespace '" + r.ns + "' given twice";
    if (!r.T_base_laser.isFinite()) return "server.ros2.robots." + r.ns + ".laser_pose: not finite";
    if (!(r.footprint_half_size_m > 0.0 && r.footprint_half_size_m < 10.0)) {
      return "server.ros2.robots." + r.ns + ".footprint_half_size_m must be in (0, 10)";
    }
  }
  return {};
}

std::string ServerConfig::validate() const {
  try {
    dds::ParseLinkProfile(link_profile);
  } catch (const std::exception& e) {
    return std::string("server.link_profile: ") + e.what();
  }
  if (!(map_publish_rate_hz > 0.0 && map_publish_rate_hz <= 50.0)) {
    return "server.map_publish_rate_hz must be in (0, 50]";
  }
  if (!(status_rate_hz > 0.0 && status_rate_hz <= 50.0)) return "server.status_rate_hz must be in (0, 50]";
  if (!(silent_after_s > 0.0)) return "server.silent_after_s must be positive";
  if (pose_batch < 0 || pose_batch > 16) return "server.pose_batch must be in [0, 16]";
  if (mapping_queue_capacity < 1) return "server.mapping_queue_capacity must be >= 1";
  if (own_integration_wait_ms < 0 || own_integration_wait_ms > 1000) {
    return "server.own_integration_wait_ms must be in [0, 1000]";
  }
  if (!(slam.tracker.founding_window_s >= 0.0)) return "server.founding_window_s must be >= 0";
  if (slam.tracker.join_min_accepted_scans < 1) return "server.join_min_accepted_scans must be >= 1";
  if (auto why = slam.tracker.validate(); !why.empty()) return "server." + why;
  if (!(map_rebuild_interval_s >= 0.0)) return "server.map_rebuild_interval_s must be >= 0";
  if (!(refine_after_idle_s >= 0.0)) return "server.refine_after_idle_s must be >= 0";
  if (!(max_stamp_jump_s > 0.0)) return "server.max_stamp_jump_s must be positive";
  if (output_dir.empty()) return "server.output_dir must not be empty";
  if (!(snapshot_interval_s >= 0.0)) return "server.snapshot_interval_s must be >= 0";
  if (!http.empty()) {
    std::string why;
    ParseHttpListen(http, &why);
    if (!why.empty()) return "server.http: " + why;
  }
  std::set<std::string> names;
  for (const RobotConfig& r : robots) {
    if (auto why = dds::ValidateRobotName(r.name); !why.empty()) return "robots: " + why;
    if (!names.insert(r.name).second) return "robots: name '" + r.name + "' given twice";
    if (!(r.footprint_half_size_m > 0.0 && r.footprint_half_size_m < 10.0)) {
      return "robots." + r.name + ".footprint_half_size_m must be in (0, 10)";
    }
  }
  if (auto why = ros2.validate(); !why.empty()) return why;
  if (ros2.enabled && !accept_announced_robots) {
    return "server.ros2.enabled needs server.accept_announced_robots: ROS 2 robots join as announced robots";
  }
  for (const Ros2RobotConfig& r : ros2.robots) {
    if (names.count(r.ns) > 0) return "server.ros2.robots: namespace '" + r.ns + "' is also in robots";
  }
  return slam.validate();
}

void ApplyServerYaml(const std::string& yaml_text, ServerConfig* config, const std::string& source) {
  const YAML::Node node = io::yaml::LoadYamlText(source, yaml_text);
  if (node.IsNull()) return;
  io::yaml::MapReader root(source, node, "");
  io::yaml::ReadSections(root, {{"server", ServerBindings(config)}});
  ReadRobots(root, config);
  io::ReadConfigSections(root, &config->slam);
  root.finish("unknown section");
  if (auto why = config->validate(); !why.empty()) throw std::runtime_error(source + ": " + why);
}

ServerConfig LoadServerConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  ServerConfig config;
  ApplyServerYaml(text.str(), &config, path);
  return config;
}

std::string ServerConfigToYaml(const ServerConfig& config) {
  ServerConfig c = config;
  std::ostringstream o;
  o << "# tsdslam-server settings. Every key is optional: a missing key keeps its default.\n\n"
    << "server:\n"
    << io::yaml::WriteBindings(ServerBindings(&c)) << "\n"
    << "# robots known in advance: name, start_pose [x_m, y_m, theta_rad], footprint_half_size_m,\n"
    << "# slam_enabled. Others announce themselves.\n";
  if (c.robots.empty()) {
    o << "robots: []\n";
  } else {
    o << "robots:\n";
    for (RobotConfig& r : c.robots) {
      const std::vector<io::yaml::Binding> bindings = RobotBindings(&r);
      for (size_t k = 0; k < bindings.size(); ++k) {
        if (bindings[k].key == "start_pose" && !r.T_map_sensor_start) continue;
        o << (k == 0 ? "  - " : "    ") << bindings[k].key << ": " << bindings[k].write() << "\n";
      }
    }
  }
  std::string slam_yaml = io::ConfigToYaml(c.slam);
  // Drop the core's own header line; the sections follow.
  if (const size_t first_section = slam_yaml.find("\ngrid:"); first_section != std::string::npos) {
    slam_yaml = slam_yaml.substr(first_section);
  }
  o << "\n# SLAM core settings" << slam_yaml;
  return o.str();
}

}  // namespace tsdslam::server
