// The server's DDS receive side: announces, operator commands, and scans through admission
// (ScanAdmission: geometry, sequence and stamp rules, rejections with reasons) to the robots'
// localize threads. See server.hpp for threads and locks.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "server_internal.hpp"
#include "tsdslam/server/output_paths.hpp"
#include "tsdslam/server/security_config.hpp"

namespace tsdslam::server {

void Server::receiveLoop() {
  while (running_) {
    dds_->waitset.wait(DDS_MSECS(100));
    dds_->wake.clear();
    if (!running_) break;
    handleAnnounces();
    handleCommands();
    handleScans();
  }
}

void Server::handleAnnounces() {
  dds_->announce_reader.takeEach([&](const tsdslam_wire_Announce& a, const dds_sample_info_t& info) {
    const std::string name = dds::FromBounded(a.robot);
    if (auto why = dds::ValidateRobotName(name); !why.empty()) {
      RejectLog().warn("announce", "announce rejected: {}", why);
      rejected_unknown_++;
      return;
    }
    if (dds_->matchedWriter(dds_->announce_reader.get(), info.publication_handle).partition != dds::RobotPartition(name)) {
      RejectLog().warn("announce/" + name, "announce of '{}' rejected: not written in partition {}", name,
                       dds::RobotPartition(name));
      rejected_unknown_++;
      return;
    }
    slam::ScanGeometry geometry;
    if (auto why = dds::FromWire(a.geometry, &geometry); !why.empty()) {
      RejectLog().warn("announce/" + name, "announce of '{}' rejected: {}", name, why);
      return;
    }
    RobotConfig rc;
    rc.name = name;
    slam::Pose2 start;
    if (a.has_start_pose) {
      if (!dds::FromWire(a.T_map_sensor_start, &start)) {
        RejectLog().warn("announce/" + name, "announce of '{}' rejected: start pose not finite", name);
        return;
      }
      rc.T_map_sensor_start = start;
      slam::Pose2 odom;
      if (a.has_start_odom && dds::FromWire(a.T_odom_sensor_start, &odom)) rc.T_odom_sensor_start = odom;
    }
    // A footprint from the wire is taken only when it is a sensible robot size.
    constexpr float kMaxFootprintHalfSizeM = 10.0f;
    if (std::isfinite(a.footprint_half_size_m) && a.footprint_half_size_m > 0.0f &&
        a.footprint_half_size_m < kMaxFootprintHalfSizeM) {
      rc.footprint_half_size_m = a.footprint_half_size_m;
    }
    rc.slam_enabled = a.slam_enabled;
    announceRobot(rc, geometry);
  });
}

bool Server::announceRobot(const RobotConfig& config, const slam::ScanGeometry& geometry) {
  std::lock_guard<std::mutex> admission(admission_mutex_);  // one lookup-or-add at a time
  Robot* robot = findRobot(config.name);
  if (robot == nullptr) {
    if (!config_.accept_announced_robots) {
      RejectLog().warn("announce/" + config.name, "announce of '{}' refused: not configured", config.name);
      rejected_unknown_++;
      return false;
    }
    robot = addRobot(config, true);
  }
  robot->admission.setAnnouncedGeometry(geometry);
  return true;
}

void Server::handleCommands() {
  dds_->command_reader.takeEach([&](const tsdslam_wire_Command& c, const dds_sample_info_t& info) {
    const CommandOrigin from = dds_->commands.origin(dds_->command_reader.get(), info, c);
    auto refuse = [&](const std::string& why) { dds_->commands.answer(from, false, why); };
    if (c.kind == tsdslam_wire_COMMAND_SAVE_MAP) {
      const std::string name = dds::FromBounded(c.path);
      const OutputPath out = ResolveOutputPath(config_.output_dir, name);
      if (!out.refusal.empty()) return refuse("path '" + name + "': " + out.refusal);
      auto done = [this, from, dir = out.directory](size_t files, const std::string& error) {
        dds_->commands.answer(from, error.empty(),
                              error.empty() ? std::to_string(files) + " files saved to '" + dir + "'"
                                            : "saving to '" + dir + "' failed: " + error);
      };
      std::lock_guard<std::mutex> lock(save_mutex_);
      save_requests_.push_back({out.directory, done});
      grid_wake_cv_.notify_all();
      return;
    }
    const std::string name = dds::FromBounded(c.robot);
    Robot* robot = findRobot(name);
    if (robot == nullptr) return refuse("unknown robot '" + name + "'");
    slam::Pose2 pose;
    const bool has_pose = c.has_pose && dds::FromWire(c.pose, &pose);
    if (c.has_pose && !has_pose) return refuse("the pose is not finite");
    char at[96] = "";
    if (has_pose) std::snprintf(at, sizeof at, " at %.3f %.3f %.3f", pose.x, pose.y, pose.theta);
    std::string done;
    {
      std::lock_guard<std::mutex> lock(robot->mutex);
      switch (c.kind) {
        case tsdslam_wire_COMMAND_START_SLAM:
          robot->slam_enabled = true;
          if (has_pose) robot->pose_override = pose;
          done = std::string("SLAM started") + at;
          break;
        case tsdslam_wire_COMMAND_STOP_SLAM:
          robot->slam_enabled = false;
          done = "SLAM stopped";
          break;
        case tsdslam_wire_COMMAND_SET_POSE:
          if (!has_pose) return refuse("set pose without a pose");
          robot->pose_override = pose;
          done = std::string("pose set") + at;
          break;
        default:
          return refuse("unknown command kind " + std::to_string(c.kind));
      }
    }
    dds_->commands.answer(from, true, done);
  });
}

void Server::reject(Robot* robot, uint8_t reason, const std::string& robot_name, const std::string& why) {
  if (robot != nullptr && reason < kRejectReasons) {
    std::lock_guard<std::mutex> lock(robot->mutex);
    robot->counters.rejected[reason]++;
  } else {
    rejected_unknown_++;
  }
  RejectLog().warn("scan/" + robot_name + "/" + dds::RejectName(reason), "scan from '{}' rejected ({}): {}", robot_name,
                   dds::RejectName(reason), why);
}

void Server::handleScans() {
  dds_->scan_reader.takeEach([&](const tsdslam_wire_LaserScan& wire, const dds_sample_info_t& info) {
    const Clock::time_point received = Clock::now();
    const std::string name = dds::FromBounded(wire.robot);
    Robot* robot = findRobot(name);
    if (robot == nullptr) {
      reject(nullptr, tsdslam_wire_REJECT_UNKNOWN_ROBOT, name.empty() ? "?" : name, "not configured or announced");
      return;
    }
    const dds::MatchedWriter& writer = dds_->matchedWriter(dds_->scan_reader.get(), info.publication_handle);
    if (writer.partition != dds::RobotPartition(name)) {
      reject(robot, tsdslam_wire_REJECT_UNKNOWN_ROBOT, name,
             "written outside partition " + dds::RobotPartition(name) + " (another robot speaking for it?)");
      return;
    }
    slam::LaserScan scan;
    if (auto rejection = dds::FromWire(wire, &scan)) {
      reject(robot, rejection->reason, name, rejection->message);
      return;
    }
    // The writer's GUID, not its publication handle: a robot rediscovered after a blackout longer
    // than the participant lease keeps its run (and its odometry bridge); a restarted one starts a
    // new run.
    admitScan(robot, name, std::move(scan), wire.seq, received, writer.identity);
  });
}

void Server::addObserver(ServerObserver* observer) {
  if (running_) throw std::logic_error("addObserver() must come before start()");
  observers_.push_back(observer);
}

bool Server::submitScan(ScanSubmission submission) {
  Robot* robot = findRobot(submission.robot);
  if (robot == nullptr) {
    reject(nullptr, tsdslam_wire_REJECT_UNKNOWN_ROBOT, submission.robot.empty() ? "?" : submission.robot,
           "not configured or announced");
    return false;
  }
  if (auto rejection = dds::ValidateScan(submission.scan)) {
    reject(robot, rejection->reason, submission.robot, rejection->message);
    return false;
  }
  return admitScan(robot, submission.robot, std::move(submission.scan), submission.seq, Clock::now(), submission.source);
}

bool Server::admitScan(Robot* robot, const std::string& name, slam::LaserScan scan, uint32_t seq,
                       Clock::time_point received, uint64_t writer) {
  AdmissionVerdict verdict;
  {
    std::lock_guard<std::mutex> admission(admission_mutex_);
    verdict = robot->admission.admit(scan, seq, writer);
  }
  if (!verdict.accepted) {
    reject(robot, verdict.reason, name, verdict.message);
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(robot->mutex);
    if (robot->silent) {
      spdlog::info("robot '{}' back after {:.1f} s of silence: bridging with odometry", name,
                   std::chrono::duration<double>(received - *robot->last_received).count());
      robot->silent = false;
      robot->resume_odom = robot->last_scan_odom;  // re-localize from the odometry-bridged pose
    }
    if (verdict.run_start) startRun(robot, name, *verdict.run_start, received);
    robot->last_received = received;
    robot->counters.received++;
    robot->counters.lost += verdict.lost;
    if (robot->pending) robot->counters.dropped++;
    robot->pending = Robot::Pending{std::move(scan), seq, received};
  }
  robot->cv.notify_one();
  return true;
}

}  // namespace tsdslam::server
