#include "tsdslam/slam/scan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace tsdslam::slam {
namespace {

constexpr double kDeg = M_PI / 180.0;

// 180 beams 1 degree apart from -90 degrees (the geometry of the intel and aces logs).
LaserScan HalfCircleScan() {
  LaserScan scan;
  scan.geometry.angle_min_rad = -90.0 * kDeg;
  scan.geometry.angle_increment_rad = 1.0 * kDeg;
  scan.geometry.beam_count = 180;
  scan.ranges_m.assign(180, 0.0f);
  return scan;
}

// Range of beam i to the line x cos(a) + y sin(a) = d (normal angle a), or +inf.
double RangeToLine(const LaserScan& scan, int i, double a, double d) {
  const double b = scan.geometry.angleOf(i);
  const double c = std::cos(b - a);
  return c > 1e-3 ? d / c : INFINITY;
}

// Ranges quantized to 5 cm steps (as in the aces log) on a wall seen at a slant come back within
// 1 cm of the wall, where the raw ranges stray up to 2.5 cm.
TEST(SmoothRanges, QuantizedSlantedWallComesBackOntoTheWall) {
  LaserScan scan = HalfCircleScan();
  const double a = 30.0 * kDeg, d = 2.0;  // wall normal 30 degrees off the sensor's x axis
  for (int i = 0; i < 180; ++i) {
    const double r = RangeToLine(scan, i, a, d);
    scan.ranges_m[i] = r < 8.0 ? static_cast<float>(0.05 * std::round(r / 0.05)) : INFINITY;
  }
  const std::vector<float> smoothed = SmoothRanges(scan, 3, 0.02);
  double raw_worst = 0.0, smooth_sum = 0.0;
  int n = 0;
  for (int i = 0; i < 180; ++i) {
    if (!scan.isReturn(i)) continue;
    const double b = scan.geometry.angleOf(i);
    auto off_wall = [&](double r) { return std::abs(r * std::cos(b - a) - d); };
    raw_worst = std::max(raw_worst, off_wall(scan.ranges_m[i]));
    smooth_sum += off_wall(smoothed[i]);
    ++n;
  }
  ASSERT_GT(n, 60);
  EXPECT_GT(raw_worst, 0.015);
  EXPECT_LT(smooth_sum / n, 0.01);
}

// A corner (two walls meeting at 90 degrees) keeps its ranges next to the corner, and a scan
// with no flat run keeps them all.
TEST(SmoothRanges, CornerKeepsItsRanges) {
  LaserScan scan = HalfCircleScan();
  for (int i = 0; i < 180; ++i) {
    const double r = std::min(RangeToLine(scan, i, 45.0 * kDeg, 2.0), RangeToLine(scan, i, -45.0 * kDeg, 2.0));
    scan.ranges_m[i] = static_cast<float>(r);
  }
  const std::vector<float> smoothed = SmoothRanges(scan, 3, 0.02);
  // The corner lies on beam 90 (straight ahead).
  for (int i = 88; i <= 92; ++i) EXPECT_NEAR(smoothed[i], scan.ranges_m[i], 1e-4) << "beam " << i;
  // Flat parts away from the corner stay on their (exact) walls.
  for (int i = 30; i < 80; ++i) EXPECT_NEAR(smoothed[i], scan.ranges_m[i], 1e-3) << "beam " << i;
}

TEST(SmoothRanges, ZeroWindowReturnsTheRanges) {
  LaserScan scan = HalfCircleScan();
  for (int i = 0; i < 180; ++i) scan.ranges_m[i] = 1.0f + 0.01f * static_cast<float>(i % 3);
  EXPECT_EQ(SmoothRanges(scan, 0, 0.02), scan.ranges_m);
}

// SmoothedScan (one smoothing for integration, loop-closure nodes and matching) changes the
// ranges only, as SmoothRanges does.
TEST(SmoothedScan, RangesAsSmoothRangesEverythingElseKept) {
  LaserScan scan = HalfCircleScan();
  for (int i = 0; i < 180; ++i) scan.ranges_m[i] = 1.0f + 0.01f * static_cast<float>(i % 3);
  scan.stamp_s = 12.5;
  scan.T_odom_sensor = Pose2{1.0, 2.0, 0.3};
  const LaserScan smoothed = SmoothedScan(scan, 3, 0.02);
  EXPECT_EQ(smoothed.ranges_m, SmoothRanges(scan, 3, 0.02));
  EXPECT_NE(smoothed.ranges_m, scan.ranges_m);
  EXPECT_DOUBLE_EQ(smoothed.stamp_s, 12.5);
  EXPECT_EQ(smoothed.geometry.beam_count, scan.geometry.beam_count);
  ASSERT_TRUE(smoothed.T_odom_sensor.has_value());
  EXPECT_DOUBLE_EQ(smoothed.T_odom_sensor->theta, 0.3);
  EXPECT_EQ(SmoothedScan(scan, 0, 0.02).ranges_m, scan.ranges_m);
}

}  // namespace
}  // namespace tsdslam::slam
