#include "tsdslam/client/robot_client.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <stdexcept>

#include "tsdslam/io/range_codec.hpp"
#include "tsdslam/dds/qos.hpp"
#include "tsdslam/dds/wire.hpp"

namespace tsdslam::client {
namespace {
using Clock = std::chrono::steady_clock;

// Tiles kept while the map info is not there yet (a 500 x 500 m map at 0.025 m has 25,000).
constexpr size_t kMaxPendingTiles = 65536;

bool WaitFor(const std::function<bool()>& done, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}
}  // namespace

struct RobotClient::Dds {
  Dds(const ClientConfig& c, dds::LinkProfile p)
      : profile(p),
        participant({c.domain_id, c.dds_config}),
        scan_topic(participant),
        pose_topic(participant),
        announce_topic(participant),
        publisher(dds::CreatePublisher(participant, dds::RobotPartition(c.robot))),
        subscriber(dds::CreateSubscriber(participant, dds::RobotPartition(c.robot))),
        scan_writer(publisher.get(), scan_topic, dds::ScanQos(p)),
        announce_writer(publisher.get(), announce_topic, dds::AnnounceQos(p)),
        pose_reader(subscriber.get(), pose_topic, dds::PoseQos(p)),
        waitset(participant),
        wake(participant) {
    waitset.attach(pose_reader.condition());
    waitset.attach(wake.get());
  }
  dds::LinkProfile profile;
  dds::Participant participant;
  dds::Topic<tsdslam_wire_LaserScan> scan_topic;
  dds::Topic<tsdslam_wire_RobotPoses> pose_topic;
  dds::Topic<tsdslam_wire_Announce> announce_topic;
  // The robot's own partition, for its scans and announces as for its poses: DDS Security can
  // then grant each identity its partition only, and the server checks it.
  dds::Entity publisher;
  dds::Entity subscriber;
  dds::Writer<tsdslam_wire_LaserScan> scan_writer;
  dds::Writer<tsdslam_wire_Announce> announce_writer;
  dds::Reader<tsdslam_wire_RobotPoses> pose_reader;
  dds::WaitSet waitset;
  dds::GuardCondition wake;
  std::mutex sent_mutex;
  struct Sent {
    Clock::time_point time;
    double stamp_s;
    std::optional<slam::Pose2> T_odom_sensor;
  };
  std::map<uint32_t, Sent> sent;  // seq -> send time and stamp
};

RobotClient::RobotClient(const ClientConfig& config) : config_(config), rate_(config.rate) {
  if (auto why = dds::ValidateRobotName(config.robot); !why.empty()) throw std::invalid_argument(why);
  if (auto why = config.geometry.validate(); !why.empty()) throw std::invalid_argument(why);
  if (!(config.reannounce_interval_s >= 0.0)) throw std::invalid_argument("reannounce_interval_s must not be negative");
  dds_ = std::make_unique<Dds>(config_, dds::ParseLinkProfile(config.link_profile));
  announce(config.T_map_sensor_start, std::nullopt);
  thread_ = std::thread([this] { receiveLoop(); });
}

void RobotClient::announce(const std::optional<slam::Pose2>& T_map_sensor, const std::optional<slam::Pose2>& T_odom_sensor) {
  tsdslam_wire_Announce a{};
  dds::CopyBounded(a.robot, config_.robot);
  a.geometry = dds::ToWire(config_.geometry);
  a.footprint_half_size_m = static_cast<float>(config_.footprint_half_size_m);
  a.has_start_pose = T_map_sensor.has_value();
  if (T_map_sensor) a.T_map_sensor_start = dds::ToWire(*T_map_sensor);
  a.slam_enabled = config_.slam_enabled;
  a.has_start_odom = T_map_sensor.has_value() && T_odom_sensor.has_value();
  if (a.has_start_odom) a.T_odom_sensor_start = dds::ToWire(*T_odom_sensor);
  dds_->announce_writer.write(a);
}

RobotClient::~RobotClient() {
  running_ = false;
  if (dds_) dds_->wake.raise();
  if (thread_.joinable()) thread_.join();
}

uint32_t RobotClient::publishScan(const slam::LaserScan& scan) {
  dds::WireScan wire;
  const uint32_t seq = next_seq_++;
  dds::ToWire(scan, config_.robot, seq,
              config_.compact_ranges ? tsdslam_wire_RANGES_COMPACT : tsdslam_wire_RANGES_UINT16_MM,
              &wire);
  {
    std::lock_guard<std::mutex> lock(dds_->sent_mutex);
    dds_->sent[seq] = {Clock::now(), scan.stamp_s, scan.T_odom_sensor};
    while (dds_->sent.size() > 1024) dds_->sent.erase(dds_->sent.begin());
  }
  dds_->scan_writer.write(wire.sample);
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.scans_sent++;
  return seq;
}

bool RobotClient::offerScan(const slam::LaserScan& scan) {
  bool send = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    send = rate_.offer(scan.stamp_s);
  }
  if (send) publishScan(scan);
  return send;
}

double RobotClient::currentRateHz() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rate_.rateHz();
}

void RobotClient::onPose(std::function<void(const PoseUpdate&)> callback) {
  std::lock_guard<std::mutex> lock(mutex_);
  callback_ = std::move(callback);
}

std::optional<PoseUpdate> RobotClient::latestPose() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

ClientCounters RobotClient::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

bool RobotClient::waitForServer(double timeout_s) const {
  return WaitFor([this] {
    return dds_->scan_writer.matchedReaders() > 0 && dds_->pose_reader.matchedWriters() > 0;
  }, timeout_s);
}

void RobotClient::receiveLoop() {
  // The latest tracked pose (and the odometry of its scan) not yet re-announced.
  std::optional<slam::Pose2> tracked_pose, tracked_odom;
  Clock::time_point last_announce = Clock::now();
  while (running_) {
    dds_->waitset.wait(DDS_MSECS(200));
    if (tracked_pose && config_.reannounce_interval_s > 0.0 &&
        Clock::now() - last_announce >= std::chrono::duration<double>(config_.reannounce_interval_s)) {
      announce(tracked_pose, tracked_odom);
      tracked_pose.reset();
      last_announce = Clock::now();
    }
    dds_->pose_reader.takeEach([&](const tsdslam_wire_RobotPoses& w, const dds_sample_info_t&) {
      const Clock::time_point now = Clock::now();
      if (dds::FromBounded(w.robot) != config_.robot) {
        std::lock_guard<std::mutex> lock(mutex_);
        counters_.poses_for_other_robots += w.poses._length;
        return;
      }
      for (uint32_t k = 0; k < w.poses._length && w.poses._buffer != nullptr; ++k) {
        const tsdslam_wire_PoseEntry& e = w.poses._buffer[k];
        PoseUpdate u;
        if (!std::isfinite(e.x_m) || !std::isfinite(e.y_m) || !std::isfinite(e.theta_rad)) continue;
        u.T_map_sensor = {e.x_m, e.y_m, e.theta_rad};
        u.scan_seq = e.scan_seq;
        u.state = e.state;
        u.corrections = e.corrections;
        u.covariance = Eigen::Vector3d(e.sigma_xy_m * e.sigma_xy_m, e.sigma_xy_m * e.sigma_xy_m,
                                       e.sigma_theta_rad * e.sigma_theta_rad).asDiagonal();
        u.latency_s = std::numeric_limits<double>::quiet_NaN();
        u.scan_stamp_s = std::numeric_limits<double>::quiet_NaN();
        std::optional<slam::Pose2> odom;
        bool known = false;
        {
          std::lock_guard<std::mutex> lock(dds_->sent_mutex);
          if (auto it = dds_->sent.find(e.scan_seq); it != dds_->sent.end()) {
            u.latency_s = std::chrono::duration<double>(now - it->second.time).count();
            u.scan_stamp_s = it->second.stamp_s;
            odom = it->second.T_odom_sensor;
            known = true;
          }
        }
        // Only a tracked pose of a scan this client sent is worth re-announcing.
        if (known && e.state == tsdslam_wire_STATE_TRACKING) {
          tracked_pose = u.T_map_sensor;
          tracked_odom = odom;
        }
        std::function<void(const PoseUpdate&)> callback;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          latest_ = u;
          counters_.poses_received++;
          rate_.onAnswer(u.latency_s);
          callback = callback_;
        }
        if (callback) callback(u);
      }
    });
  }
}

struct MapClient::Dds {
  Dds(uint32_t domain, const std::string& config, dds::LinkProfile p)
      : participant({domain, config}),
        tile_topic(participant),
        info_topic(participant),
        tiles(participant.get(), tile_topic, dds::MapTileQos(p)),
        infos(participant.get(), info_topic, dds::MapInfoQos(p)) {}
  dds::Participant participant;
  dds::Topic<tsdslam_wire_MapTile> tile_topic;
  dds::Topic<tsdslam_wire_MapInfo> info_topic;
  dds::Reader<tsdslam_wire_MapTile> tiles;
  dds::Reader<tsdslam_wire_MapInfo> infos;
};

MapClient::MapClient(uint32_t domain_id, const std::string& dds_config, const std::string& link_profile)
    : dds_(std::make_unique<Dds>(domain_id, dds_config, dds::ParseLinkProfile(link_profile))) {}
MapClient::~MapClient() = default;

int MapClient::poll() {
  dds_->infos.takeEach([&](const tsdslam_wire_MapInfo& info, const dds_sample_info_t&) {
    io::MapTileLayout layout;
    layout.resolution_m = info.resolution_m;
    layout.tile_cells = info.tile_cells;
    if (io::ValidateTileLayout(layout).empty()) tiles_.setLayout(layout.resolution_m, layout.tile_cells);
  });
  int taken = 0;
  auto insert = [&](int tx, int ty, uint32_t version, const uint8_t* data, size_t size) {
    const int n = tiles_.tileCells();
    const io::DecodeCellsResult d = io::DecodeCellsRle(data, size, n * n);
    if (!d.ok || !tiles_.insert({tx, ty, d.cells}, version)) {
      ++rejected_;
      return;
    }
    ++taken;
  };
  if (tiles_.tileCells() > 0) {
    for (const Pending& p : pending_) insert(p.tx, p.ty, p.version, p.encoded.data(), p.encoded.size());
    pending_.clear();
  }
  dds_->tiles.takeEach([&](const tsdslam_wire_MapTile& t, const dds_sample_info_t&) {
    if (t.encoding != tsdslam_wire_CELLS_RLE || (t.cells._length > 0 && t.cells._buffer == nullptr)) {
      ++rejected_;
      return;
    }
    if (tiles_.tileCells() > 0) {
      insert(t.tx, t.ty, t.version, t.cells._buffer, t.cells._length);
    } else if (pending_.size() < kMaxPendingTiles) {
      // The map info (reliable, transient local) is on its way: keep the tile until it comes.
      pending_.push_back({t.tx, t.ty, t.version, std::vector<uint8_t>(t.cells._buffer, t.cells._buffer + t.cells._length)});
    } else {
      ++rejected_;
    }
  });
  return taken;
}

int MapClient::tileCount() const { return tiles_.tileCount(); }

slam::OccupancyGrid MapClient::map() const { return tiles_.assemble(); }

struct CommandClient::Dds {
  Dds(uint32_t domain, const std::string& config, dds::LinkProfile p)
      : participant({domain, config}),
        topic(participant),
        writer(participant.get(), topic, dds::CommandQos(p)),
        reply_topic(participant),
        reply_reader(participant.get(), reply_topic, dds::CommandReplyQos(p)) {}
  dds::Participant participant;
  dds::Topic<tsdslam_wire_Command> topic;
  dds::Writer<tsdslam_wire_Command> writer;
  dds::Topic<tsdslam_wire_CommandReply> reply_topic;
  dds::Reader<tsdslam_wire_CommandReply> reply_reader;
};

CommandClient::CommandClient(uint32_t domain_id, const std::string& dds_config,
                             const std::string& link_profile)
    : dds_(std::make_unique<Dds>(domain_id, dds_config, dds::ParseLinkProfile(link_profile))) {}
CommandClient::~CommandClient() = default;

CommandResult CommandClient::send(uint8_t kind, const std::string& robot,
                                  const std::optional<slam::Pose2>& pose, const std::string& path,
                                  double timeout_s) {
  CommandResult result;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  auto left_s = [&] { return std::chrono::duration<double>(deadline - Clock::now()).count(); };
  // Replies are volatile: the reply reader must be matched before the command goes out.
  if (!WaitFor([this] { return dds_->writer.matchedReaders() > 0 && dds_->reply_reader.matchedWriters() > 0; },
               timeout_s)) {
    return result;
  }
  dds_guid_t own{};
  dds_get_guid(dds_->writer.get(), &own);
  tsdslam_wire_Command c{};
  c.id = next_id_++;
  c.kind = kind;
  dds::CopyBounded(c.robot, robot);
  c.has_pose = pose.has_value();
  if (pose) c.pose = dds::ToWire(*pose);
  dds::CopyBounded(c.path, path);
  result.sent = dds_->writer.write(c);
  if (!result.sent) return result;
  // Matched on this side is not yet matched on the server's (with DDS Security the server's
  // side waits for this participant's keys): the command, or its volatile reply, can be lost in
  // that moment. The same command (the same id) goes out again every kResendS until answered;
  // the commands are idempotent (a pose set twice, a map saved twice to the same place).
  constexpr double kResendS = 3.0;
  while (!result.answered && left_s() > 0.0) {
    WaitFor([&] {
      dds_->reply_reader.takeEach([&](const tsdslam_wire_CommandReply& r, const dds_sample_info_t&) {
        if (r.id != c.id || std::memcmp(r.sender, own.v, sizeof r.sender) != 0) return;  // not ours
        result.answered = true;
        result.accepted = r.accepted;
        result.detail = dds::FromBounded(r.detail);
      });
      return result.answered;
    }, std::max(0.0, std::min(kResendS, left_s())));
    if (!result.answered && left_s() > 0.0) dds_->writer.write(c);
  }
  return result;
}

CommandResult CommandClient::startSlam(const std::string& robot, const std::optional<slam::Pose2>& pose,
                                       double timeout_s) {
  return send(tsdslam_wire_COMMAND_START_SLAM, robot, pose, "", timeout_s);
}
CommandResult CommandClient::stopSlam(const std::string& robot, double timeout_s) {
  return send(tsdslam_wire_COMMAND_STOP_SLAM, robot, std::nullopt, "", timeout_s);
}
CommandResult CommandClient::setPose(const std::string& robot, const slam::Pose2& pose, double timeout_s) {
  return send(tsdslam_wire_COMMAND_SET_POSE, robot, pose, "", timeout_s);
}
CommandResult CommandClient::saveMap(const std::string& name, double timeout_s) {
  return send(tsdslam_wire_COMMAND_SAVE_MAP, "", std::nullopt, name, timeout_s);
}

}  // namespace tsdslam::client
