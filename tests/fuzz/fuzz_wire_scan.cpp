// libFuzzer target: the server's validation of a scan sample from the network (every field and
// the ranges taken from the input), as handleScans runs it.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "tsdslam/dds/wire.hpp"

namespace {
template <typename T>
T Take(const uint8_t*& p, size_t& n) {
  T v{};
  if (n >= sizeof(T)) {
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
    n -= sizeof(T);
  }
  return v;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tsdslam_wire_LaserScan w{};
  const uint8_t* p = data;
  size_t n = size;
  for (char& c : w.robot) c = static_cast<char>(Take<uint8_t>(p, n) % 128);
  w.seq = Take<uint32_t>(p, n);
  w.stamp_ns = Take<int64_t>(p, n);
  w.geometry.angle_min_rad = Take<double>(p, n);
  w.geometry.angle_increment_rad = Take<double>(p, n);
  w.geometry.beam_count = Take<uint16_t>(p, n);
  w.geometry.range_min_m = Take<double>(p, n);
  w.geometry.range_max_m = Take<double>(p, n);
  w.has_odometry = Take<uint8_t>(p, n) & 1;
  w.T_odom_sensor.x_m = Take<double>(p, n);
  w.T_odom_sensor.y_m = Take<double>(p, n);
  w.T_odom_sensor.theta_rad = Take<double>(p, n);
  w.encoding = Take<uint8_t>(p, n) % 3;
  std::vector<uint8_t> ranges(p, p + n);
  w.ranges._buffer = ranges.data();
  w.ranges._length = w.ranges._maximum = static_cast<uint32_t>(ranges.size());
  tsdslam::slam::LaserScan scan;
  if (!tsdslam::dds::FromWire(w, &scan)) {
    // Accepted: it must be well formed.
    if (static_cast<int>(scan.ranges_m.size()) != scan.geometry.beam_count) __builtin_trap();
    if (!std::isfinite(scan.geometry.angle_increment_rad)) __builtin_trap();
    for (float r : scan.ranges_m) {
      if (std::isnan(r) || r < 0.0f) __builtin_trap();
    }
  }
  return 0;
}
