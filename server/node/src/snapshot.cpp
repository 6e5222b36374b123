#include "tsdslam/server/snapshot.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <zlib.h>

#include "tsdslam/io/atomic_file.hpp"

namespace tsdslam::server {
namespace {

constexpr char kMagic[8] = {'T', 'S', 'D', 'S', 'N', 'A', 'P', '1'};
// Version 2 added the trajectory anchors and the pose graph (released nodes without their
// scans); version 1 files still load.
constexpr uint32_t kVersion = 2;
constexpr uint32_t kMaxCount = 50'000'000;
// Limits a corrupt file could exceed: no robot name comes near them (names are at most 31
// characters, and a server serves a few robots, not thousands).
constexpr uint32_t kMaxStringBytes = 1024;
constexpr uint32_t kMaxRobots = 10000;
// Beams of one scan (the wire's bound is lower).
constexpr uint32_t kMaxBeams = 1u << 16;

class Writer {
 public:
  template <typename T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  void putString(const std::string& s) {
    put(static_cast<uint32_t>(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
  }
  void putPose(const slam::Pose2& p) {
    put(p.x);
    put(p.y);
    put(p.theta);
  }
  void putMatrix(const Eigen::Matrix3d& m) {
    for (int k = 0; k < 9; ++k) put(m(k / 3, k % 3));
  }
  void putFloats(const std::vector<float>& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size() * sizeof(float));
  }
  std::vector<uint8_t> bytes;
};

class Reader {
 public:
  Reader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string getString() {
    const uint32_t n = get<uint32_t>();
    if (n > kMaxStringBytes) throw std::runtime_error("snapshot: string of " + std::to_string(n) + " bytes");
    need(n);
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }
  void getFloats(size_t count, std::vector<float>* out) {
    need(count * sizeof(float));
    out->resize(count);
    std::memcpy(out->data(), data_ + pos_, count * sizeof(float));
    pos_ += count * sizeof(float);
  }
  void getBytes(size_t count, std::vector<uint8_t>* out) {
    need(count);
    out->assign(data_ + pos_, data_ + pos_ + count);
    pos_ += count;
  }
  /// A count of elements of at least min_bytes each, refused when the bytes left cannot hold
  /// them or it exceeds limit (nothing is allocated for a count a corrupt file made up).
  uint32_t getCount(size_t min_bytes, uint32_t limit, const char* what) {
    const uint32_t n = get<uint32_t>();
    if (n > limit || n > (size_ - pos_) / min_bytes) throw std::runtime_error(std::string("snapshot: bad ") + what + " count");
    return n;
  }
  slam::Pose2 getPose() {
    slam::Pose2 p;
    p.x = get<double>();
    p.y = get<double>();
    p.theta = get<double>();
    return p;
  }
  Eigen::Matrix3d getMatrix() {
    Eigen::Matrix3d m;
    for (int k = 0; k < 9; ++k) m(k / 3, k % 3) = get<double>();
    return m;
  }
  bool atEnd() const { return pos_ == size_; }

 private:
  void need(size_t n) const {
    if (size_ - pos_ < n) throw std::runtime_error("snapshot: content ends early");
  }
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

uint32_t Crc32(const uint8_t* data, size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const uInt chunk = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = crc32(crc, data, chunk);
    data += chunk;
    size -= chunk;
  }
  return static_cast<uint32_t>(crc);
}

// The pose graph (GlobalSlam::State), after the robots.
void PutGraph(Writer& w, const slam::GlobalSlam::State& g, const std::vector<std::string>& names) {
  w.put(static_cast<uint32_t>(g.robots.size()));
  for (size_t i = 0; i < g.robots.size(); ++i) {
    const slam::GlobalSlam::State::Robot& r = g.robots[i];
    w.putString(i < names.size() ? names[i] : std::string());
    w.put(static_cast<int32_t>(r.last_node));
    w.putPose(r.T_grid_last_node);
    w.put(r.travel_m);
    w.put(r.last_attempt_travel_m);
    w.put(r.last_closure_travel_m);
    w.put(static_cast<int32_t>(r.failed_since_closure));
    w.put(r.last_rebuild_travel_m);
    w.put(static_cast<uint32_t>(r.to_release.size()));
    for (int k : r.to_release) w.put(static_cast<int32_t>(k));
  }
  w.put(static_cast<uint32_t>(g.nodes.size()));
  for (const slam::GlobalSlam::State::Node& n : g.nodes) {
    w.put(static_cast<int32_t>(n.robot));
    w.put(n.travel_m);
    w.put(n.step_m);
    w.put(static_cast<uint8_t>(n.probe));
    w.put(static_cast<uint8_t>(n.in_grid));
    w.put(static_cast<uint8_t>(n.covered));
    w.putPose(n.T_map_node);
    w.putPose(n.T_grid_mapped);
    w.put(n.stamp_s);
    w.put(static_cast<uint8_t>(n.T_odom_sensor.has_value()));
    w.putPose(n.T_odom_sensor.value_or(slam::Pose2{}));
    // A released node's scan is gone: only the flag.
    w.put(static_cast<uint8_t>(n.has_scan));
    if (!n.has_scan) continue;
    const slam::LaserScan& scan = n.scan;
    w.put(scan.geometry.angle_min_rad);
    w.put(scan.geometry.angle_increment_rad);
    w.put(static_cast<int32_t>(scan.geometry.beam_count));
    w.put(scan.geometry.range_min_m);
    w.put(scan.geometry.range_max_m);
    w.put(static_cast<uint32_t>(scan.ranges_m.size()));
    w.putFloats(scan.ranges_m);
    // No beam left out is as good as none listed.
    const bool any_excluded = std::any_of(n.excluded.begin(), n.excluded.end(), [](uint8_t e) { return e != 0; });
    w.put(static_cast<uint32_t>(any_excluded ? n.excluded.size() : 0));
    if (any_excluded) w.bytes.insert(w.bytes.end(), n.excluded.begin(), n.excluded.end());
  }
  w.put(static_cast<uint32_t>(g.edges.size()));
  for (const slam::PoseGraphEdge& e : g.edges) {
    w.put(static_cast<int32_t>(e.from));
    w.put(static_cast<int32_t>(e.to));
    w.putPose(e.T_from_to);
    w.putMatrix(e.information);
    w.put(e.robust_scale);
  }
  w.put(static_cast<uint32_t>(g.priors.size()));
  for (const slam::PoseGraph::Prior& p : g.priors) {
    w.put(static_cast<int32_t>(p.node));
    w.putPose(p.T_map_node);
    w.putMatrix(p.information);
  }
  w.put(static_cast<uint32_t>(g.loop_closures.size()));
  for (const slam::GlobalSlam::LoopClosure& l : g.loop_closures) {
    w.put(static_cast<int32_t>(l.candidate));
    w.put(static_cast<int32_t>(l.node));
    w.put(l.candidate_stamp_s);
    w.put(l.node_stamp_s);
    w.putPose(l.T_candidate_node);
    w.put(static_cast<uint8_t>(l.retry));
  }
  const slam::GlobalSlamStats& st = g.stats;
  for (int v : {st.nodes, st.probe_nodes, st.loop_attempts, st.loops_closed, st.loops_between_robots, st.loop_retries,
                st.map_rebuilds, st.released_nodes, st.corrections}) {
    w.put(static_cast<int32_t>(v));
  }
  w.put(st.loop_closure_s);
  w.put(st.rebuild_s);
  w.putPose(g.T_map_grid);
  w.put(static_cast<uint8_t>(g.unapplied));
  w.put(static_cast<int32_t>(g.refined_nodes));
}

// The structure only: GlobalSlam::invalidState judges whether the indices fit together.
void GetGraph(Reader& r, slam::GlobalSlam::State* g, std::vector<std::string>* names) {
  const uint32_t robots = r.getCount(4 + 4 + 4 + 7 * 8 + 4, kMaxRobots, "graph robot");
  g->robots.resize(robots);
  names->resize(robots);
  for (uint32_t i = 0; i < robots; ++i) {
    slam::GlobalSlam::State::Robot& rs = g->robots[i];
    (*names)[i] = r.getString();
    rs.last_node = r.get<int32_t>();
    rs.T_grid_last_node = r.getPose();
    rs.travel_m = r.get<double>();
    rs.last_attempt_travel_m = r.get<double>();
    rs.last_closure_travel_m = r.get<double>();
    rs.failed_since_closure = r.get<int32_t>();
    rs.last_rebuild_travel_m = r.get<double>();
    rs.to_release.resize(r.getCount(4, kMaxCount, "node to release"));
    for (int& k : rs.to_release) k = r.get<int32_t>();
  }
  // A released node's bytes (a node with its scan holds more).
  constexpr size_t kNodeMinBytes = 4 + 2 * 8 + 3 + 6 * 8 + 8 + 1 + 3 * 8 + 1;
  const uint32_t nodes = r.getCount(kNodeMinBytes, kMaxCount, "graph node");
  g->nodes.resize(nodes);
  for (slam::GlobalSlam::State::Node& n : g->nodes) {
    n.robot = r.get<int32_t>();
    n.travel_m = r.get<double>();
    n.step_m = r.get<double>();
    n.probe = r.get<uint8_t>() != 0;
    n.in_grid = r.get<uint8_t>() != 0;
    n.covered = r.get<uint8_t>() != 0;
    n.T_map_node = r.getPose();
    n.T_grid_mapped = r.getPose();
    n.stamp_s = r.get<double>();
    const bool has_odom = r.get<uint8_t>() != 0;
    const slam::Pose2 odom = r.getPose();
    if (has_odom) n.T_odom_sensor = odom;
    n.has_scan = r.get<uint8_t>() != 0;
    if (!n.has_scan) continue;
    slam::LaserScan& scan = n.scan;
    scan.stamp_s = n.stamp_s;
    scan.T_odom_sensor = n.T_odom_sensor;
    scan.geometry.angle_min_rad = r.get<double>();
    scan.geometry.angle_increment_rad = r.get<double>();
    scan.geometry.beam_count = r.get<int32_t>();
    scan.geometry.range_min_m = r.get<double>();
    scan.geometry.range_max_m = r.get<double>();
    r.getFloats(r.getCount(sizeof(float), kMaxBeams, "range"), &scan.ranges_m);
    r.getBytes(r.getCount(1, kMaxBeams, "excluded beam"), &n.excluded);
  }
  const uint32_t edges = r.getCount(2 * 4 + 3 * 8 + 9 * 8 + 8, kMaxCount, "graph edge");
  g->edges.resize(edges);
  for (slam::PoseGraphEdge& e : g->edges) {
    e.from = r.get<int32_t>();
    e.to = r.get<int32_t>();
    e.T_from_to = r.getPose();
    e.information = r.getMatrix();
    e.robust_scale = r.get<double>();
  }
  const uint32_t priors = r.getCount(4 + 3 * 8 + 9 * 8, kMaxCount, "graph prior");
  g->priors.resize(priors);
  for (slam::PoseGraph::Prior& p : g->priors) {
    p.node = r.get<int32_t>();
    p.T_map_node = r.getPose();
    p.information = r.getMatrix();
  }
  const uint32_t loops = r.getCount(2 * 4 + 2 * 8 + 3 * 8 + 1, kMaxCount, "loop closure");
  g->loop_closures.resize(loops);
  for (slam::GlobalSlam::LoopClosure& l : g->loop_closures) {
    l.candidate = r.get<int32_t>();
    l.node = r.get<int32_t>();
    l.candidate_stamp_s = r.get<double>();
    l.node_stamp_s = r.get<double>();
    l.T_candidate_node = r.getPose();
    l.retry = r.get<uint8_t>() != 0;
  }
  slam::GlobalSlamStats& st = g->stats;
  for (int* v : {&st.nodes, &st.probe_nodes, &st.loop_attempts, &st.loops_closed, &st.loops_between_robots,
                 &st.loop_retries, &st.map_rebuilds, &st.released_nodes, &st.corrections}) {
    *v = r.get<int32_t>();
  }
  st.loop_closure_s = r.get<double>();
  st.rebuild_s = r.get<double>();
  g->T_map_grid = r.getPose();
  g->unapplied = r.get<uint8_t>() != 0;
  g->refined_nodes = r.get<int32_t>();
}

}  // namespace

void CopyGrid(const slam::TsdGrid& grid, Snapshot* snapshot) {
  snapshot->cell_size_m = grid.cellSize();
  snapshot->partition_cells = grid.partitionCells();
  snapshot->partitions.clear();
  snapshot->partitions.reserve(grid.partitionCount());
  grid.forEachPartition([&](int px, int py, const slam::TsdGrid::Partition& p) {
    snapshot->partitions.push_back({px, py, p.tsd_m, p.weight});
  });
}

void RestoreGrid(const Snapshot& snapshot, slam::TsdGrid* grid) {
  if (std::abs(snapshot.cell_size_m - grid->cellSize()) > 1e-12 ||
      snapshot.partition_cells != grid->partitionCells()) {
    throw std::runtime_error("snapshot: cell size " + std::to_string(snapshot.cell_size_m) + " m / " +
                             std::to_string(snapshot.partition_cells) +
                             " cells per partition differ from the configured grid");
  }
  const size_t n = static_cast<size_t>(grid->partitionCells()) * grid->partitionCells();
  for (const PartitionData& d : snapshot.partitions) {
    if (d.tsd_m.size() != n || d.weight.size() != n) throw std::runtime_error("snapshot: partition size");
    slam::TsdGrid::Partition& p = grid->partitionForWrite(d.px, d.py);
    p.tsd_m = d.tsd_m;
    p.weight = d.weight;
    p.version++;
  }
}

std::vector<uint8_t> SerializeSnapshot(const Snapshot& s) {
  Writer w;
  for (char c : kMagic) w.put(c);
  w.put(kVersion);
  w.put(s.cell_size_m);
  w.put(static_cast<int32_t>(s.partition_cells));
  w.put(static_cast<uint32_t>(s.partitions.size()));
  for (const PartitionData& p : s.partitions) {
    w.put(static_cast<int32_t>(p.px));
    w.put(static_cast<int32_t>(p.py));
    w.putFloats(p.tsd_m);
    w.putFloats(p.weight);
  }
  w.put(static_cast<uint32_t>(s.robots.size()));
  for (const RobotSnapshotState& r : s.robots) {
    w.putString(r.name);
    w.putPose(r.T_map_sensor);
    w.put(r.footprint_half_size_m);
    w.put(static_cast<uint8_t>(r.slam_enabled));
    w.put(static_cast<uint8_t>(r.T_odom_sensor_last.has_value()));
    w.putPose(r.T_odom_sensor_last.value_or(slam::Pose2{}));
    w.put(static_cast<uint32_t>(r.trajectory.size()));
    for (const auto& p : r.trajectory) {
      w.put(p.stamp_s);
      w.putPose(p.pose);
    }
    const bool anchored = r.anchors.size() == r.trajectory.size();
    w.put(static_cast<uint32_t>(anchored ? r.anchors.size() : 0));
    for (size_t k = 0; anchored && k < r.anchors.size(); ++k) {
      w.put(static_cast<int32_t>(r.anchors[k].node));
      w.putPose(r.anchors[k].T_node_sensor);
    }
  }
  w.put(static_cast<uint8_t>(s.graph.has_value()));
  if (s.graph) PutGraph(w, *s.graph, s.graph_robots);
  w.put(static_cast<uint64_t>(w.bytes.size() + sizeof(uint64_t) + sizeof(uint32_t)));  // total size
  w.put(Crc32(w.bytes.data(), w.bytes.size()));
  return std::move(w.bytes);
}

Snapshot ParseSnapshot(const uint8_t* data, size_t size) {
  constexpr size_t kTrailer = sizeof(uint64_t) + sizeof(uint32_t);
  if (size < sizeof(kMagic) + sizeof(uint32_t) + kTrailer) {
    throw std::runtime_error("snapshot: truncated (" + std::to_string(size) + " bytes)");
  }
  if (std::memcmp(data, kMagic, sizeof(kMagic)) != 0) throw std::runtime_error("snapshot: not a tsdslam snapshot");
  uint64_t total = 0;
  uint32_t crc = 0;
  std::memcpy(&total, data + size - kTrailer, sizeof total);
  std::memcpy(&crc, data + size - sizeof(uint32_t), sizeof crc);
  if (total != size) {
    throw std::runtime_error("snapshot: truncated or extended (" + std::to_string(size) +
                             " bytes, header says " + std::to_string(total) + ")");
  }
  if (Crc32(data, size - sizeof(uint32_t)) != crc) throw std::runtime_error("snapshot: checksum mismatch (corrupt)");
  Reader r(data + sizeof(kMagic), size - sizeof(kMagic) - kTrailer);
  const uint32_t version = r.get<uint32_t>();
  if (version < 1 || version > kVersion) throw std::runtime_error("snapshot: version " + std::to_string(version) + " not supported");
  Snapshot s;
  s.cell_size_m = r.get<double>();
  s.partition_cells = r.get<int32_t>();
  if (!(s.cell_size_m > 0.0 && s.cell_size_m < 10.0) || s.partition_cells < 1 || s.partition_cells > 1024) {
    throw std::runtime_error("snapshot: bad grid geometry");
  }
  const size_t n = static_cast<size_t>(s.partition_cells) * s.partition_cells;
  const uint32_t partitions = r.getCount(2 * 4 + 2 * n * sizeof(float), kMaxCount, "partition");
  s.partitions.resize(partitions);
  for (PartitionData& p : s.partitions) {
    p.px = r.get<int32_t>();
    p.py = r.get<int32_t>();
    r.getFloats(n, &p.tsd_m);
    r.getFloats(n, &p.weight);
  }
  const uint32_t robots = r.getCount(4 + 3 * 8 + 8 + 2 + 3 * 8 + 4, kMaxRobots, "robot");
  s.robots.resize(robots);
  for (RobotSnapshotState& rs : s.robots) {
    rs.name = r.getString();
    rs.T_map_sensor = r.getPose();
    rs.footprint_half_size_m = r.get<double>();
    rs.slam_enabled = r.get<uint8_t>() != 0;
    const bool has_odom = r.get<uint8_t>() != 0;
    const slam::Pose2 odom = r.getPose();
    if (has_odom) rs.T_odom_sensor_last = odom;
    rs.trajectory.resize(r.getCount(4 * 8, kMaxCount, "trajectory pose"));
    for (auto& p : rs.trajectory) {
      p.stamp_s = r.get<double>();
      p.pose = r.getPose();
    }
    if (version < 2) continue;
    const uint32_t anchors = r.getCount(4 + 3 * 8, kMaxCount, "trajectory anchor");
    if (anchors != 0 && anchors != rs.trajectory.size()) throw std::runtime_error("snapshot: trajectory anchors do not fit");
    rs.anchors.resize(anchors);
    for (RobotSnapshotState::Anchor& a : rs.anchors) {
      a.node = r.get<int32_t>();
      a.T_node_sensor = r.getPose();
    }
  }
  if (version >= 2 && r.get<uint8_t>() != 0) {
    s.graph.emplace();
    GetGraph(r, &*s.graph, &s.graph_robots);
  }
  if (!r.atEnd()) throw std::runtime_error("snapshot: trailing content");
  return s;
}

size_t WriteSnapshot(const std::string& directory, const Snapshot& snapshot) {
  std::filesystem::create_directories(directory);
  const std::vector<uint8_t> bytes = SerializeSnapshot(snapshot);
  io::WriteFileAtomically(directory + "/" + kSnapshotFileName, bytes.data(), bytes.size());
  return bytes.size();
}

Snapshot ReadSnapshot(const std::string& path) {
  std::string file = path;
  if (std::filesystem::is_directory(path)) file = path + "/" + kSnapshotFileName;
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": no snapshot there");
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  try {
    return ParseSnapshot(bytes.data(), bytes.size());
  } catch (const std::exception& e) {
    throw std::runtime_error(file + ": " + e.what());
  }
}

}  // namespace tsdslam::server
