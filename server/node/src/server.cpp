// The server's lifecycle, the robot table, the localize threads and the mapping thread (the DDS
// receive side is server_input.cpp). See server.hpp for threads, frames and locks.
#include <algorithm>
#include <cmath>
#include <limits>
#include <shared_mutex>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "server_internal.hpp"
#include "tsdslam/io/config.hpp"
#include "tsdslam/server/output_paths.hpp"
#include "tsdslam/server/security_config.hpp"
#include "tsdslam/slam/integrator.hpp"

namespace tsdslam::server {

RateLimitedLog& RejectLog() {
  static RateLimitedLog log;
  return log;
}

uint8_t WireState(slam::TrackingState state) {
  switch (state) {
    case slam::TrackingState::kWaiting: return tsdslam_wire_STATE_WAITING;
    case slam::TrackingState::kJoining: return tsdslam_wire_STATE_JOINING;
    case slam::TrackingState::kTracking: return tsdslam_wire_STATE_TRACKING;
    case slam::TrackingState::kLost: return tsdslam_wire_STATE_LOST;
    case slam::TrackingState::kSlamOff: return tsdslam_wire_STATE_SLAM_OFF;
  }
  return tsdslam_wire_STATE_WAITING;
}

Server::Dds::Dds(const ServerConfig& config, const std::string& participant_config)
    : profile(dds::ParseLinkProfile(config.link_profile)),
      participant({config.domain_id, participant_config}),
      scan_topic(participant),
      pose_topic(participant),
      info_topic(participant),
      tile_topic(participant),
      status_topic(participant),
      announce_topic(participant),
      command_topic(participant),
      robots_subscriber(dds::CreateSubscriber(participant, "robot/*")),
      scan_reader(robots_subscriber.get(), scan_topic, dds::ScanQos(profile)),
      announce_reader(robots_subscriber.get(), announce_topic, dds::AnnounceQos(profile)),
      command_reader(participant.get(), command_topic, dds::CommandQos(profile)),
      commands(participant, profile),
      info_writer(participant.get(), info_topic, dds::MapInfoQos(profile)),
      tile_writer(participant.get(), tile_topic, dds::MapTileQos(profile)),
      status_writer(participant.get(), status_topic, dds::StatusQos(profile)),
      waitset(participant),
      wake(participant),
      tiles(config.slam.grid.partition_cells) {
  waitset.attach(scan_reader.condition());
  waitset.attach(announce_reader.condition());
  waitset.attach(command_reader.condition());
  waitset.attach(wake.get());
}

const dds::MatchedWriter& Server::Dds::matchedWriter(dds_entity_t reader, dds_instance_handle_t handle) {
  // Writers come and go (a robot restarting makes a new one); the table is a cache.
  constexpr size_t kMaxWritersRemembered = 4096;
  auto it = matched_writers.find(handle);
  if (it == matched_writers.end()) {
    if (matched_writers.size() > kMaxWritersRemembered) matched_writers.clear();
    it = matched_writers.emplace(handle, dds::DescribeWriter(reader, handle)).first;
  }
  return it->second;
}

namespace {

const ServerConfig& Validated(const ServerConfig& config) {
  if (auto why = config.validate(); !why.empty()) throw std::invalid_argument(why);
  return config;
}

}  // namespace

Server::Server(ServerConfig config)
    : config_(Validated(config)),
      grid_(config_.slam.grid),
      unsmoothed_integration_(slam::WithoutSmoothing(config_.slam.integration)),
      export_grid_(config_.slam.grid),
      global_(config_.slam) {
  pose_batch_ = config_.pose_batch > 0 ? config_.pose_batch
                : dds::ParseLinkProfile(config_.link_profile) == dds::LinkProfile::kLan ? 1 : 2;
}

Server::~Server() { shutdown(); }

void Server::start() {
  if (running_) return;
  const SecurityPlan security = PrepareSecurity(config_);  // throws when security files are missing
  dds_ = std::make_unique<Dds>(config_, security.participant_config);
  const std::string security_line = CheckRunningSecurity(dds_->participant.get(), security, config_.require_security);
  running_ = true;
  for (const RobotConfig& r : config_.robots) {
    bool restored = false;
    for (const RobotSnapshotState& rs : restored_robots_) restored |= rs.name == r.name;
    if (!restored) addRobot(r, false);
  }
  for (const RobotSnapshotState& rs : restored_robots_) {
    RobotConfig rc;
    rc.name = rs.name;
    rc.T_map_sensor_start = rs.T_map_sensor;
    rc.footprint_half_size_m = rs.footprint_half_size_m;
    rc.slam_enabled = rs.slam_enabled;
    Robot* robot = addRobot(rc, false);
    restoreTrajectory(robot, rs);
    std::lock_guard<std::mutex> lock(robot->mutex);
    robot->resume_odom = rs.T_odom_sensor_last;
    robot->last_scan_odom = rs.T_odom_sensor_last;
  }
  receive_thread_ = std::thread([this] { receiveLoop(); });
  mapping_thread_ = std::thread([this] { mappingLoop(); });
  global_thread_ = std::thread([this] { globalLoop(); });
  grid_thread_ = std::thread([this] { gridLoop(); });
  spdlog::info("server up: domain {}, profile {}, {} configured robots, loop closure {}; {}", config_.domain_id,
               config_.link_profile, config_.robots.size(), config_.slam.loop_closure.enabled ? "on" : "off",
               security_line);
}

void Server::shutdown() {
  if (!running_.exchange(false)) return;
  dds_->wake.raise();
  queue_cv_.notify_all();
  node_queue_cv_.notify_all();
  grid_wake_cv_.notify_all();
  if (receive_thread_.joinable()) receive_thread_.join();
  std::vector<Robot*> robots;
  {
    std::lock_guard<std::mutex> lock(robots_mutex_);
    for (auto& r : robots_) robots.push_back(r.get());
  }
  for (Robot* r : robots) {
    {
      std::lock_guard<std::mutex> lock(r->mutex);
      r->stop = true;
    }
    r->cv.notify_all();
    if (r->thread.joinable()) r->thread.join();
  }
  if (mapping_thread_.joinable()) mapping_thread_.join();
  if (global_thread_.joinable()) global_thread_.join();
  if (grid_thread_.joinable()) grid_thread_.join();
  spdlog::info("server stopped");
}

Server::Robot* Server::findRobot(const std::string& name) {
  std::lock_guard<std::mutex> lock(robots_mutex_);
  for (auto& r : robots_) {
    if (r->config.name == name) return r.get();
  }
  return nullptr;
}

Server::Robot* Server::addRobot(const RobotConfig& config, bool from_announce) {
  int index = 0;
  bool last_node_covered = false;  // a restored robot's, for the spacing of its next node
  {
    std::lock_guard<std::mutex> lock(global_mutex_);
    if (const std::optional<int> restored = takeRestoredGraphIndex(config.name)) {
      index = *restored;
      last_node_covered = global_.lastNodeCovered(index);
    } else {
      index = global_.addRobot();
      node_of_item_.emplace_back();
      robot_names_.push_back(config.name);
    }
  }
  AdmissionConfig admission;
  admission.max_stamp_jump_s = config_.max_stamp_jump_s;
  auto robot = std::make_unique<Robot>(config, index, admission);
  robot->slam_enabled = config.slam_enabled;
  robot->last_node_covered = last_node_covered;
  const slam::Pose2 start = config.T_map_sensor_start.value_or(slam::Pose2::Identity());
  {
    // The start pose is in the map's frame; the tracker works in the grid's.
    std::shared_lock<WriterPreferringSharedMutex> lock(grid_mutex_);
    const std::optional<slam::Pose2> start_in_grid =
        config.T_map_sensor_start ? std::optional<slam::Pose2>(T_map_grid_.inverse() * start) : std::nullopt;
    robot->tracker.emplace(config_.slam.localizer, config_.slam.tracker, config_.slam.footprint, start_in_grid,
                           config.slam_enabled);
    robot->epoch = epoch_;
  }
  robot->T_map_sensor = start;
  robot->has_pose = config.T_map_sensor_start.has_value();
  robot->resume_odom = config.T_odom_sensor_start;  // the first scan is bridged from it
  robot->publisher = dds::CreatePublisher(dds_->participant, dds::RobotPartition(config.name));
  robot->pose_writer = std::make_unique<dds::Writer<tsdslam_wire_RobotPoses>>(robot->publisher.get(), dds_->pose_topic,
                                                                              dds::PoseQos(dds_->profile));
  Robot* raw = robot.get();
  {
    std::lock_guard<std::mutex> lock(robots_mutex_);
    robots_.push_back(std::move(robot));
  }
  raw->thread = std::thread([this, raw] { localizeLoop(raw); });
  spdlog::info("robot '{}' added ({}), start pose {:.3f} {:.3f} {:.3f}{}{}", config.name,
               from_announce ? "announced" : "configured", start.x, start.y, start.theta,
               config.T_odom_sensor_start ? " (its latest pose, re-announced; bridged with odometry)" : "",
               config.slam_enabled ? "" : ", SLAM off");
  return raw;
}

namespace {

const slam::MapCorrection::RobotMove* MoveOf(const std::vector<slam::MapCorrection::RobotMove>& moves, int index) {
  for (const auto& m : moves) {
    if (m.robot == index) return &m;
  }
  return nullptr;
}

}  // namespace

slam::Pose2 Server::toCurrentEpoch(int index, uint32_t from, const slam::Pose2& T_grid_sensor) const {
  slam::Pose2 pose = T_grid_sensor;
  for (uint32_t e = std::max(from, corrections_base_) + 1; e <= epoch_; ++e) {
    const Correction& c = corrections_[e - corrections_base_ - 1];
    const slam::MapCorrection::RobotMove* move = MoveOf(c.moves, index);
    pose = move != nullptr ? move->T_grid_node_new * slam::Between(move->T_grid_node_old, pose) : c.T_new_old * pose;
  }
  return pose;
}

void Server::localizeLoop(Robot* robot) {
  const slam::LoopClosureConfig& lc = config_.slam.loop_closure;
  const bool loops = lc.enabled;
  for (;;) {
    Robot::Pending item;
    bool slam_enabled = true;
    std::optional<slam::Pose2> override_map, resume_odom;
    bool new_run = false;
    {
      std::unique_lock<std::mutex> lock(robot->mutex);
      robot->cv.wait(lock, [&] { return robot->stop || robot->pending.has_value(); });
      if (robot->stop) return;
      item = std::move(*robot->pending);
      robot->pending.reset();
      robot->busy = true;
      slam_enabled = robot->slam_enabled;
      override_map = robot->pose_override;
      robot->pose_override.reset();
      resume_odom = robot->resume_odom;
      robot->resume_odom.reset();
      if (override_map) robot->has_pose = true;
      new_run = robot->new_run;
      robot->new_run = false;
      if (new_run) resume_odom = robot->new_run_same_odometry ? robot->last_scan_odom : std::nullopt;
    }
    slam::RobotTracker& tracker = *robot->tracker;
    tracker.setSlamEnabled(slam_enabled);
    if (new_run) {
      tracker.startRun(resume_odom);  // re-joins from the last pose before it integrates
    } else if (resume_odom && item.scan.T_odom_sensor) {
      tracker.bridgeFrom(*resume_odom);
    }
    if (slam_enabled && config_.own_integration_wait_ms > 0) {
      // The robot's previous scan should be in the map, and through the global SLAM (its loop
      // search, and the correction a closure brings), before its next one is tracked; a slow
      // step (a rebuild) is not waited for beyond the bound: tracking goes on, and the
      // correction reaches it a scan or two later.
      std::unique_lock<std::mutex> lock(robot->mutex);
      robot->cv.wait_for(lock, std::chrono::milliseconds(config_.own_integration_wait_ms), [&] {
        return robot->stop || (robot->integrations_pending == 0 && robot->items_settled >= robot->next_item);
      });
    }
    // Robots switched on together at known poses found the map together: a robot whose first
    // scan comes within founding_window_s of the map's first scan seeds at its given pose.
    const int64_t seeded_ns = map_seed_time_ns_.load();
    const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    const double map_age_s = seeded_ns == 0 ? 0.0 : (now_ns - seeded_ns) * 1e-9;
    const bool may_found = robot->config.T_map_sensor_start.has_value() && map_age_s <= config_.slam.tracker.founding_window_s;

    slam::TrackResult tracked;
    slam::Pose2 T_map_grid;
    uint32_t epoch = 0;
    {
      std::shared_lock<WriterPreferringSharedMutex> lock(grid_mutex_);
      // Corrections published since this robot's last scan move its tracker (and its anchor).
      if (robot->epoch != epoch_) {
        if (robot->anchor_item >= 0) robot->T_grid_anchor = toCurrentEpoch(robot->index, robot->epoch, robot->T_grid_anchor);
        if (robot->T_grid_last_forwarded) {
          robot->T_grid_last_forwarded = toCurrentEpoch(robot->index, robot->epoch, *robot->T_grid_last_forwarded);
        }
        for (uint32_t e = std::max(robot->epoch, corrections_base_) + 1; e <= epoch_; ++e) {
          const Correction& c = corrections_[e - corrections_base_ - 1];
          if (const slam::MapCorrection::RobotMove* move = MoveOf(c.moves, robot->index)) {
            tracker.correct(move->T_grid_node_old, move->T_grid_node_new);
          } else {
            tracker.moveFrame(c.T_new_old);
          }
        }
        robot->epoch = epoch_;
      }
      T_map_grid = T_map_grid_;
      epoch = epoch_;
      if (override_map) tracker.setPose(T_map_grid.inverse() * *override_map);
      const std::vector<slam::RobotFootprint> others = otherFootprints(robot, T_map_grid.inverse());
      tracked = tracker.track(grid_, item.scan, others, may_found, lc.lost_min_contradiction_ratio, lc.lost_max_inlier_ratio);
      int64_t expected = 0;
      if (tracked.localize.seeded) map_seed_time_ns_.compare_exchange_strong(expected, now_ns);
    }
    if (tracked.failed) robot->failed_since_item++;

    // Integration (and, with loop closure, a graph node), or a lost robot's failed scan as a
    // probe for the global SLAM, no closer than a loop attempt's spacing to the last one sent.
    bool forward = tracked.integrate;
    bool probe = false;
    if (!forward && loops && lc.probe_when_lost && tracked.failed && tracked.state == slam::TrackingState::kLost &&
        !tracked.localize.guarded && robot->T_grid_last_forwarded) {
      const slam::Pose2 step = slam::Between(*robot->T_grid_last_forwarded, tracked.T_grid_sensor);
      probe = std::hypot(step.x, step.y) >= lc.attempt_every_m;
      forward = probe;
    }
    // A graph node when far enough from the robot's last one (with loop closure): forwarded
    // to the global SLAM, which the robot's next scan waits for.
    const bool node = loops && !probe && forward &&
                      (robot->anchor_item < 0 ||
                       slam::NodeStepWanted(lc, robot->T_grid_anchor, tracked.T_grid_sensor, robot->last_node_covered.load()));
    if (forward) {
      auto mapping = std::make_unique<MappingItem>();
      mapping->robot = robot;
      mapping->scan = item.scan;
      mapping->T_grid_sensor = tracked.T_grid_sensor;
      mapping->epoch = epoch;
      mapping->item = robot->next_item;
      mapping->node = node || !loops;
      mapping->probe = probe;
      mapping->localize = tracked.localize;
      mapping->failed = robot->failed_since_item;
      bool queued = false;
      {
        std::lock_guard<std::mutex> lock(queue_mutex_);
        if (queue_.size() < static_cast<size_t>(config_.mapping_queue_capacity)) {
          {
            std::lock_guard<std::mutex> robot_lock(robot->mutex);
            robot->integrations_pending++;
          }
          queue_.push_back(std::move(mapping));
          queue_max_depth_ = std::max(queue_max_depth_, queue_.size());
          queued = true;
        } else {
          queue_overflows_++;
        }
      }
      if (queued) {
        if (!probe) tracker.markIntegrated(tracked.T_grid_sensor);
        if (node || probe || !loops) {
          robot->next_item++;
          robot->failed_since_item = 0;
          robot->T_grid_last_forwarded = tracked.T_grid_sensor;
        }
        if (node) {
          robot->anchor_item = robot->next_item - 1;
          robot->T_grid_anchor = tracked.T_grid_sensor;
        }
        queue_cv_.notify_one();
      } else {
        std::lock_guard<std::mutex> lock(robot->mutex);
        robot->counters.queue_overflows++;
      }
    }

    const slam::Pose2 pose = T_map_grid * tracked.T_grid_sensor;
    const uint8_t state = WireState(tracked.state);
    const Eigen::Matrix3d covariance = tracked.covariance;
    answer(robot, item.seq, item.received, item.scan.stamp_s, pose, covariance, state, epoch);

    std::lock_guard<std::mutex> lock(robot->mutex);
    robot->T_map_sensor = pose;
    robot->has_pose = true;
    robot->state = state;
    robot->counters.localized++;
    if (tracked.state == slam::TrackingState::kLost) robot->counters.registration_failures++;
    robot->counters.last_latency_ms = static_cast<float>(SecondsSince(item.received) * 1e3);
    robot->trajectory.push_back({item.scan.stamp_s, pose, robot->anchor_item,
                                 robot->anchor_item >= 0 ? slam::Between(robot->T_grid_anchor, tracked.T_grid_sensor)
                                                         : slam::Pose2::Identity()});
    if (item.scan.T_odom_sensor) robot->last_scan_odom = item.scan.T_odom_sensor;
    robot->busy = false;
  }
}

void Server::answer(Robot* robot, uint32_t seq, Clock::time_point received, double stamp_s, const slam::Pose2& pose,
                    const Eigen::Matrix3d& covariance, uint8_t state, uint32_t epoch) {
  tsdslam_wire_PoseEntry entry{};
  entry.scan_seq = seq;
  entry.x_m = static_cast<float>(pose.x);
  entry.y_m = static_cast<float>(pose.y);
  entry.theta_rad = static_cast<float>(pose.theta);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> xy(covariance.topLeftCorner<2, 2>());
  entry.sigma_xy_m = static_cast<float>(std::sqrt(std::max(0.0, xy.eigenvalues().maxCoeff())));
  entry.sigma_theta_rad = static_cast<float>(std::sqrt(std::max(0.0, covariance(2, 2))));
  entry.state = state;
  entry.corrections = epoch;
  robot->pose_batch.push_back(entry);
  // Batch poses only for fast robots (a slow robot's pose must not wait for its next scan): scans
  // closer than this come from a stream faster than 25 Hz.
  constexpr auto kFastScanInterval = std::chrono::milliseconds(40);
  const bool fast = robot->last_scan_time && received - *robot->last_scan_time < kFastScanInterval;
  robot->last_scan_time = received;
  if (!fast || static_cast<int>(robot->pose_batch.size()) >= pose_batch_) {
    tsdslam_wire_RobotPoses out{};
    dds::CopyBounded(out.robot, robot->config.name);
    out.poses._buffer = robot->pose_batch.data();
    out.poses._length = out.poses._maximum = static_cast<uint32_t>(robot->pose_batch.size());
    out.poses._release = false;
    robot->pose_writer->write(out);
    robot->pose_batch.clear();
  }
  if (!observers_.empty()) {
    const PoseEvent event{robot->config.name, seq, stamp_s, pose, covariance, state, epoch};
    for (ServerObserver* observer : observers_) observer->onPose(event);
  }
}

void Server::mappingLoop() {
  std::vector<uint8_t> excluded;
  const slam::IntegrationConfig& ci = config_.slam.integration;
  while (true) {
    std::unique_ptr<MappingItem> item;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait(lock, [&] { return !running_ || !queue_.empty(); });
      if (!running_) return;
      item = std::move(queue_.front());
      queue_.pop_front();
      mapping_busy_ = 1;
    }
    Robot* robot = item->robot;
    NodeItem node;
    node.robot = robot;
    node.item = item->item;
    node.probe = item->probe;
    node.failed = item->failed;
    node.localize = std::move(item->localize);
    // The scan as integration sees it, smoothed once: now, in the published map and at rebuilds.
    node.integrated = slam::SmoothedScan(item->scan, ci.smoothing_half_window_beams, ci.smoothing_max_residual_m);
    bool enabled = true;
    {
      std::lock_guard<std::mutex> lock(robot->mutex);
      enabled = robot->slam_enabled;
    }
    {
      std::unique_lock<WriterPreferringSharedMutex> lock(grid_mutex_);
      // A correction since it was tracked moves the scan into the grid's present frame.
      node.T_grid_sensor = toCurrentEpoch(robot->index, item->epoch, item->T_grid_sensor);
      node.epoch = epoch_;
      if (!item->probe && enabled) {
        // Footprints of every other robot at its current pose (Algorithm 4).
        const std::vector<slam::RobotFootprint> others = otherFootprints(robot, T_map_grid_.inverse());
        excluded.assign(item->scan.ranges_m.size(), 0);
        slam::MarkBeamsOnRobots(item->scan, node.T_grid_sensor, others, config_.slam.footprint, &excluded);
        slam::Integrate(grid_, node.integrated, node.T_grid_sensor, unsmoothed_integration_, &excluded);
        node.excluded = excluded;
      }
      node.scan = std::move(item->scan);
      // Into the global SLAM's queue before the lock is released: every node in the grid is in
      // the graph or on its way there when a correction drains the queue.
      if (item->probe || (item->node && enabled)) {
        std::lock_guard<std::mutex> queue_lock(node_queue_mutex_);
        node_queue_.push_back(std::move(node));
      }
    }
    node_queue_cv_.notify_one();
    {
      std::lock_guard<std::mutex> lock(robot->mutex);
      if (!item->probe && enabled) robot->counters.integrated++;
      if (item->node && !item->probe && !enabled) robot->items_settled++;  // SLAM went off: never reaches the graph
      robot->integrations_pending--;
    }
    robot->cv.notify_all();
    std::lock_guard<std::mutex> lock(queue_mutex_);
    mapping_busy_ = 0;
  }
}

std::vector<slam::RobotFootprint> Server::otherFootprints(const Robot* self, const slam::Pose2& T_grid_map) const {
  std::vector<slam::RobotFootprint> others;
  std::lock_guard<std::mutex> lock(robots_mutex_);
  for (const auto& r : robots_) {
    if (r.get() == self) continue;
    std::lock_guard<std::mutex> robot_lock(r->mutex);
    if (r->has_pose) others.push_back({T_grid_map * r->T_map_sensor, slam::SquareFootprint(r->config.footprint_half_size_m)});
  }
  return others;
}

bool Server::waitUntilIdle(double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    bool idle = true;
    {
      std::lock_guard<std::mutex> lock(robots_mutex_);
      for (auto& r : robots_) {
        std::lock_guard<std::mutex> robot_lock(r->mutex);
        idle &= !r->pending && !r->busy;
      }
    }
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      idle &= queue_.empty() && mapping_busy_ == 0;
    }
    {
      std::lock_guard<std::mutex> lock(node_queue_mutex_);
      idle &= node_queue_.empty() && !global_busy_;
    }
    {
      // The published map holds every node at its pose: nothing waits to join it, and no
      // rebuild is due or under way.
      std::lock_guard<std::mutex> build(export_build_mutex_);
      std::lock_guard<std::mutex> lock(export_pending_mutex_);
      idle &= export_pending_.empty() && !export_next_ && !export_stale_;
    }
    if (idle) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

}  // namespace tsdslam::server
