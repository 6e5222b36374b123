// What the server puts out: the grid thread (map tiles, status, periodic snapshots, save
// requests), the map in the map's frame, stats with corrected trajectories, files, snapshots.
#include <malloc.h>

#include <algorithm>
#include <filesystem>
#include <shared_mutex>

#include "server_internal.hpp"
#include "tsdslam/server/map_outputs.hpp"
#include "tsdslam/io/range_codec.hpp"
#include "tsdslam/slam/integrator.hpp"
#include "tsdslam/slam/occupancy.hpp"

namespace tsdslam::server {

void Server::gridLoop() {
  const auto map_period = std::chrono::duration<double>(1.0 / config_.map_publish_rate_hz);
  const auto status_period = std::chrono::duration<double>(1.0 / config_.status_rate_hz);
  auto next_map = Clock::now() + std::chrono::duration_cast<Clock::duration>(map_period);
  auto next_status = Clock::now();
  const bool periodic_snapshots = config_.snapshot_interval_s > 0.0;
  const auto snapshot_period = std::chrono::duration<double>(periodic_snapshots ? config_.snapshot_interval_s : 1e9);
  auto next_snapshot = Clock::now() + std::chrono::duration_cast<Clock::duration>(snapshot_period);
  // The published map takes new scans and advances a rebuild this often, a slice at a time.
  constexpr auto kExportPeriod = std::chrono::milliseconds(100);
  constexpr double kExportSliceS = 0.03;
  auto next_export = Clock::now();
  // Freed memory back to the system this often. The threads allocate in arenas of their own,
  // and the nodes' scans, the snapshots' buffers and the search tables come and go in sizes
  // that leave free pages between live blocks: without a trim the resident size grows tens of
  // MiB a minute while the heap in use stays flat (deploy/soak.sh).
  constexpr auto kTrimPeriod = std::chrono::seconds(10);
  auto next_trim = Clock::now() + kTrimPeriod;
  while (running_) {
    std::vector<SaveRequest> saves;
    {
      std::unique_lock<std::mutex> lock(grid_wake_mutex_);
      grid_wake_cv_.wait_until(lock, std::min({next_map, next_status, next_snapshot, next_export}), [&] {
        std::lock_guard<std::mutex> save_lock(save_mutex_);
        return !running_ || !save_requests_.empty();
      });
    }
    if (!running_) return;
    {
      std::lock_guard<std::mutex> lock(save_mutex_);
      saves.swap(save_requests_);
    }
    for (const SaveRequest& save : saves) {
      size_t files = 0;
      std::string error;
      try {
        files = saveOutputs(save.directory).size();
      } catch (const std::exception& e) {
        error = e.what();
        spdlog::error("saving to '{}' failed: {}", save.directory, error);
      }
      if (save.done) save.done(files, error);
    }
    const auto now = Clock::now();
    if (now >= next_export) {
      updateExport(kExportSliceS, false);
      next_export = Clock::now() + kExportPeriod;
    }
    if (now >= next_status) {
      publishStatus();
      next_status = now + std::chrono::duration_cast<Clock::duration>(status_period);
    }
    if (periodic_snapshots && now >= next_snapshot) {
      try {
        writeSnapshot();
      } catch (const std::exception& e) {
        spdlog::error("snapshot failed: {}", e.what());
      }
      next_snapshot = Clock::now() + std::chrono::duration_cast<Clock::duration>(snapshot_period);
    }
    if (now >= next_map) {
      publishMap();
      next_map = Clock::now() + std::chrono::duration_cast<Clock::duration>(map_period);
    }
    if (now >= next_trim) {
      malloc_trim(0);
      next_trim = Clock::now() + kTrimPeriod;
    }
  }
}

void Server::publishMap() {
  const slam::OccupancyGrid occupancy = exportMap();
  if (occupancy.width == 0) return;
  const std::vector<io::MapTile> changed = dds_->tiles.changed(occupancy);
  if (changed.empty()) return;
  const uint32_t version = ++dds_->map_round;
  map_version_ = version;
  {
    std::lock_guard<std::mutex> lock(published_mutex_);
    published_map_ = occupancy;
    published_version_ = version;
  }
  const io::MapTileLayout layout = dds_->tiles.layout(occupancy.resolution_m);
  // Pace the writes over half the publish period so a radio queue never sees one burst.
  const double spread_s = 0.5 / config_.map_publish_rate_hz;
  const double gap_s = dds_->profile == dds::LinkProfile::kLan ? 0.0 : spread_s / changed.size();
  constexpr double kMinPacingS = 0.001;  // below this a sleep costs more than it spreads
  for (const io::MapTile& c : changed) {
    if (!running_) return;
    std::vector<uint8_t> encoded = io::EncodeCellsRle(c.cells);
    tsdslam_wire_MapTile tile{};
    tile.tx = c.tx;
    tile.ty = c.ty;
    tile.version = version;
    tile.encoding = tsdslam_wire_CELLS_RLE;
    tile.cells._buffer = encoded.data();
    tile.cells._length = tile.cells._maximum = static_cast<uint32_t>(encoded.size());
    tile.cells._release = false;
    dds_->tile_writer.write(tile);
    tiles_published_++;
    if (gap_s > kMinPacingS) std::this_thread::sleep_for(std::chrono::duration<double>(gap_s));
  }
  tsdslam_wire_MapInfo info{};
  info.resolution_m = static_cast<float>(layout.resolution_m);
  info.tile_cells = static_cast<uint16_t>(layout.tile_cells);
  info.version = version;
  info.tile_count = static_cast<uint32_t>(dds_->tiles.tileCount());
  info.min_tile_x = layout.min_tx;
  info.min_tile_y = layout.min_ty;
  info.max_tile_x = layout.max_tx;
  info.max_tile_y = layout.max_ty;
  dds_->info_writer.write(info);
  for (ServerObserver* observer : observers_) observer->onMapTiles(version, layout, changed);
}

void Server::checkSilentRobots() {
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(robots_mutex_);
  for (auto& r : robots_) {
    std::lock_guard<std::mutex> robot_lock(r->mutex);
    if (r->silent || !r->last_received) continue;
    const double quiet_s = std::chrono::duration<double>(now - *r->last_received).count();
    if (quiet_s > config_.silent_after_s) {
      r->silent = true;
      r->state = tsdslam_wire_STATE_LOST;
      spdlog::warn("robot '{}' silent for {:.1f} s: reported lost", r->config.name, quiet_s);
    }
  }
}

void Server::publishStatus() {
  checkSilentRobots();
  const ServerStats all = stats();
  for (const RobotSnapshot& r : all.robots) {
    tsdslam_wire_RobotStatus s{};
    dds::CopyBounded(s.robot, r.name);
    s.state = r.state;
    s.scans_received = r.counters.received;
    s.scans_localized = r.counters.localized;
    s.scans_integrated = r.counters.integrated;
    s.scans_dropped = r.counters.dropped;
    s.scans_lost = r.counters.lost;
    for (int k = 0; k < kRejectReasons; ++k) s.rejected[k] = r.counters.rejected[k];
    s.registration_failures = r.counters.registration_failures;
    s.last_latency_ms = r.counters.last_latency_ms;
    s.queue_overflows = r.counters.queue_overflows;
    s.loops_closed = r.counters.loops_closed;
    s.loops_with_others = r.counters.loops_with_others;
    s.map_corrections = all.corrections;
    const SecurityCounters security = ReadSecurityCounters();
    s.unauthenticated_participants_refused = security.unauthenticated_participants_refused;
    s.auth_handshakes_refused = security.auth_handshakes_refused;
    s.commands_refused = security.commands_refused;
    s.runs = r.counters.runs;
    s.last_run_gap_s = r.counters.last_run_gap_s;
    dds_->status_writer.write(s);
  }
}

io::Trajectory Server::correctedTrajectory(const Robot& robot) const {
  io::Trajectory out;
  out.reserve(robot.trajectory.size());
  const std::vector<int>& nodes = node_of_item_[static_cast<size_t>(robot.index)];
  for (const Robot::Answered& a : robot.trajectory) {
    const int node = NodeOfItem(nodes, a.anchor_item);
    out.push_back({a.stamp_s, node >= 0 ? global_.graph().pose(node) * a.T_anchor_sensor : a.T_map_sensor});
  }
  return out;
}

ServerStats Server::stats(bool with_trajectories) const {
  ServerStats s;
  std::unique_lock<std::mutex> global_lock(global_mutex_, std::defer_lock);
  if (with_trajectories) global_lock.lock();
  {
    std::lock_guard<std::mutex> lock(robots_mutex_);
    for (const auto& r : robots_) {
      std::lock_guard<std::mutex> robot_lock(r->mutex);
      s.robots.push_back({r->config.name, r->state, r->T_map_sensor, r->counters,
                          with_trajectories ? correctedTrajectory(*r) : io::Trajectory{}, r->config.footprint_half_size_m});
    }
  }
  if (with_trajectories) s.recent_loops.assign(recent_loops_.begin(), recent_loops_.end());
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    s.queue_max_depth = queue_max_depth_;
    s.queue_overflows = queue_overflows_;
  }
  s.scans_rejected_unknown = rejected_unknown_;
  s.map_tiles_published = tiles_published_;
  s.map_version = map_version_;
  s.nodes = nodes_count_;
  s.nodes_released = nodes_released_;
  s.loops_closed = loops_closed_;
  s.loops_between_robots = loops_between_robots_;
  s.corrections = corrections_published_;
  s.map_rebuilds = map_rebuilds_;
  return s;
}

void Server::updateExport(double budget_s, bool finish) {
  std::lock_guard<std::mutex> build(export_build_mutex_);
  const auto start = Clock::now();
  std::vector<PendingScan> pending;
  {
    std::lock_guard<std::mutex> lock(export_pending_mutex_);
    pending.swap(export_pending_);
  }
  for (const PendingScan& p : pending) {
    const std::vector<uint8_t>* excluded = p.excluded.empty() ? nullptr : &p.excluded;
    {
      std::lock_guard<std::mutex> lock(export_mutex_);
      slam::Integrate(export_grid_, p.integrated, p.T_map_sensor, unsmoothed_integration_, excluded);
    }
    // A rebuild under way holds the nodes up to its snapshot; later ones join it here.
    if (export_next_ && p.node >= export_snapshot_nodes_) {
      slam::Integrate(*export_next_, p.integrated, p.T_map_sensor, unsmoothed_integration_, excluded);
    }
  }
  if (!export_next_ && export_stale_ && (finish || SecondsSince(export_rebuilt_) >= config_.map_rebuild_interval_s)) {
    // Every node at its pose now; a correction during the rebuild marks it stale again.
    export_stale_ = false;
    std::lock_guard<std::mutex> lock(global_mutex_);
    export_todo_.clear();
    for (int k = 0; k < global_.nodeCount(); ++k) {
      const slam::GlobalSlam::NodeScan n = global_.nodeScan(k);
      if (!n.probe && n.scan) export_todo_.emplace_back(n, global_.graph().pose(k));
    }
    export_snapshot_nodes_ = global_.nodeCount();
    export_cursor_ = 0;
    export_next_.emplace(config_.slam.grid);
  }
  if (!export_next_) return;
  while (export_cursor_ < export_todo_.size() && (finish || SecondsSince(start) < budget_s)) {
    const auto& [n, T_map_node] = export_todo_[export_cursor_++];
    slam::Integrate(*export_next_, *n.scan, T_map_node, unsmoothed_integration_, n.excluded->empty() ? nullptr : n.excluded.get());
  }
  if (export_cursor_ < export_todo_.size()) return;
  {
    std::lock_guard<std::mutex> lock(export_mutex_);
    std::swap(export_grid_, *export_next_);
  }
  export_next_.reset();
  export_todo_.clear();
  export_rebuilt_ = Clock::now();
}

slam::OccupancyGrid Server::publishedMap(uint32_t* version_out) const {
  std::lock_guard<std::mutex> lock(published_mutex_);
  if (version_out != nullptr) *version_out = published_version_;
  return published_map_;
}

slam::OccupancyGrid Server::exportMap() const {
  std::lock_guard<std::mutex> lock(export_mutex_);
  return slam::ExportOccupancy(export_grid_, config_.slam.occupancy);
}

std::vector<std::string> Server::saveOutputs(const std::string& directory) {
  std::filesystem::create_directories(directory);
  if (!running_) {
    // Shut down: nothing will change any more, so the final refinement (RefinementConfig) runs.
    std::lock_guard<std::mutex> lock(global_mutex_);
    if (global_.refine().solved) export_stale_ = true;
  }
  // The whole map at the corrected poses.
  updateExport(0.0, true);
  if (export_stale_) updateExport(0.0, true);
  const slam::OccupancyGrid occupancy = exportMap();
  const ServerStats s = stats(true);
  std::vector<std::string> written;
  for (const RobotSnapshot& r : s.robots) {
    const std::string path = directory + "/" + r.name + ".tum";
    io::WriteTum(path, r.trajectory);
    written.push_back(path);
  }
  if (occupancy.width > 0) {
    io::WriteMapServer(directory + "/map", occupancy);
    io::WriteMapPng(directory + "/map.png", occupancy, DrawnTrajectories(s));
    written.push_back(directory + "/map.pgm");
    written.push_back(directory + "/map.yaml");
    written.push_back(directory + "/map.png");
  }
  spdlog::info("saved {} files to '{}'", written.size(), directory);
  return written;
}

void Server::restore(const Snapshot& snapshot) {
  if (running_) throw std::logic_error("restore() must come before start()");
  for (const RobotSnapshotState& r : snapshot.robots) {
    if (auto why = dds::ValidateRobotName(r.name); !why.empty()) throw std::runtime_error("snapshot: " + why);
  }
  if (!restoreGraph(snapshot)) {
    slam::TsdGrid grid(config_.slam.grid), published(config_.slam.grid);
    RestoreGrid(snapshot, &grid);
    RestoreGrid(snapshot, &published);
    {
      std::unique_lock<WriterPreferringSharedMutex> lock(grid_mutex_);
      grid_ = std::move(grid);
    }
    {
      std::lock_guard<std::mutex> lock(export_mutex_);
      export_grid_ = std::move(published);
    }
  }
  restored_robots_ = snapshot.robots;
  // The map exists already: every robot localizes in it before it integrates.
  if (!grid_.empty()) map_seed_time_ns_ = 1;
  spdlog::info("restored a snapshot: {} robots, {}", snapshot.robots.size(),
               snapshot.graph ? "the map from the pose graph" : std::to_string(snapshot.partitions.size()) + " partitions");
}

std::string Server::writeSnapshot() {
  std::lock_guard<std::mutex> writer(snapshot_mutex_);
  Snapshot snapshot;
  // With loop closure the graph holds the map (its nodes' scans), without it the grid does.
  snapshot.cell_size_m = config_.slam.grid.cell_size_m;
  snapshot.partition_cells = config_.slam.grid.partition_cells;
  if (!config_.slam.loop_closure.enabled) {
    std::lock_guard<std::mutex> lock(export_mutex_);
    CopyGrid(export_grid_, &snapshot);
  }
  {
    std::lock_guard<std::mutex> global_lock(global_mutex_);
    snapshotGraph(&snapshot);
    std::lock_guard<std::mutex> lock(robots_mutex_);
    for (const auto& r : robots_) {
      std::lock_guard<std::mutex> robot_lock(r->mutex);
      snapshot.robots.push_back({r->config.name, r->T_map_sensor, r->config.footprint_half_size_m, r->slam_enabled,
                                 r->last_scan_odom, correctedTrajectory(*r), trajectoryAnchors(*r)});
    }
  }
  const std::string dir = config_.snapshot_dir.empty() ? config_.output_dir : config_.snapshot_dir;
  const auto t0 = Clock::now();
  const size_t bytes = WriteSnapshot(dir, snapshot);
  spdlog::debug("snapshot: {:.1f} MiB in {:.0f} ms ({} graph nodes)", bytes / 1048576.0, SecondsSince(t0) * 1e3,
                snapshot.graph ? snapshot.graph->nodes.size() : 0);
  return dir + "/" + kSnapshotFileName;
}

}  // namespace tsdslam::server
