// The simulator the other tests rely on: exact ranges, its noise and dropout model, the office.

#include "tsdslam/sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "slam_test_util.hpp"

namespace tsdslam::sim {
namespace {

using slam::test::kDeg;

TEST(SimWorld, LidarModelsHaveTheirDatasheetGeometry) {
  const LidarModel hokuyo = Hokuyo1081();
  EXPECT_EQ(hokuyo.geometry.beam_count, 1081);
  EXPECT_NEAR(hokuyo.geometry.angle_min_rad, -135.0 * kDeg, 1e-12);
  EXPECT_NEAR(hokuyo.geometry.angleOf(1080), 135.0 * kDeg, 1e-9);
  EXPECT_NEAR(hokuyo.geometry.angle_increment_rad, 0.25 * kDeg, 1e-12);
  EXPECT_DOUBLE_EQ(hokuyo.geometry.range_max_m, 30.0);
  EXPECT_TRUE(hokuyo.geometry.validate().empty());
  const LidarModel sick = Sick180();
  EXPECT_EQ(sick.geometry.beam_count, 180);
  EXPECT_NEAR(sick.geometry.angle_min_rad, -90.0 * kDeg, 1e-12);
  EXPECT_NEAR(sick.geometry.angleOf(179), 89.0 * kDeg, 1e-9);
  EXPECT_DOUBLE_EQ(sick.geometry.range_max_m, 80.0);
  EXPECT_TRUE(sick.geometry.validate().empty());
}

TEST(SimWorld, ExactRangesInABox) {
  const World box = MakeBox(4.0, 3.0);
  ASSERT_EQ(box.walls.size(), 4u);
  std::mt19937 rng(1);
  const slam::Pose2 pose{1.0, 1.2, 0.0};
  const slam::LaserScan scan =
      SimulateScan(box, pose, slam::test::ExactLidar(slam::test::FullCircle(360, 0.0)), rng, 4.5);
  EXPECT_DOUBLE_EQ(scan.stamp_s, 4.5);
  EXPECT_FALSE(scan.T_odom_sensor.has_value());
  ASSERT_EQ(scan.ranges_m.size(), 360u);
  EXPECT_NEAR(scan.ranges_m[0], 3.0, 1e-6);    // east wall
  EXPECT_NEAR(scan.ranges_m[90], 1.8, 1e-6);   // north wall
  EXPECT_NEAR(scan.ranges_m[180], 1.0, 1e-6);  // west wall
  EXPECT_NEAR(scan.ranges_m[270], 1.2, 1e-6);  // south wall
  EXPECT_NEAR(scan.ranges_m[45], 1.8 * std::sqrt(2.0), 1e-5);
  for (int i = 0; i < 360; ++i) ASSERT_TRUE(scan.isReturn(i)) << i;
  // The sensor's heading rotates the beams.
  const slam::LaserScan turned = SimulateScan(
      box, {1.0, 1.2, M_PI / 2}, slam::test::ExactLidar(slam::test::FullCircle(360, 0.0)), rng, 0);
  EXPECT_NEAR(turned.ranges_m[0], 1.8, 1e-6);
}

TEST(SimWorld, NoHitAndBeyondMaximumRangeReadInfinity) {
  World world;
  AddWall(world, {2.0, -1.0}, {2.0, 1.0});
  AddWall(world, {-40.0, -100.0}, {-40.0, 100.0});  // beyond the Hokuyo's 30 m
  std::mt19937 rng(1);
  const slam::LaserScan scan = SimulateScan(world, {0.0, 0.0, 0.0}, Hokuyo1081(), rng, 0.0);
  EXPECT_NEAR(scan.ranges_m[540], 2.0, 1e-6);       // straight ahead
  EXPECT_TRUE(std::isinf(scan.ranges_m[0]));        // -135 deg: the far wall at 56 m
  EXPECT_TRUE(std::isinf(scan.ranges_m[540 + 360]));  // +90 deg: nothing
  EXPECT_FALSE(scan.isReturn(0));
}

TEST(SimWorld, ThickWallHasTwoFaces) {
  World world;
  AddWall(world, {0.0, -1.0}, {0.0, 1.0}, 0.05);
  ASSERT_EQ(world.walls.size(), 4u);
  EXPECT_NEAR(CastWorldRay(world, {-1.0, 0.3}, {1.0, 0.0}), 0.975, 1e-12);
  EXPECT_NEAR(CastWorldRay(world, {1.0, -0.3}, {-1.0, 0.0}), 0.975, 1e-12);
  EXPECT_NEAR(CastWorldRay(world, {0.0, 2.0}, {0.0, -1.0}), 1.0, 1e-12);  // the end cap
  EXPECT_TRUE(std::isinf(CastWorldRay(world, {-1.0, 1.5}, {1.0, 0.0})));  // past its end
}

TEST(SimWorld, NoiseAndDropoutsFollowTheModel) {
  const World box = MakeBox(10.0, 10.0);
  LidarModel lidar = Hokuyo1081();
  lidar.range_noise_sigma_m = 0.02;
  lidar.dropout_probability = 0.05;
  const slam::Pose2 pose{5.0, 5.0, 0.3};
  const slam::LaserScan exact = slam::test::ExactScan(box, pose, lidar);
  std::mt19937 rng(42);
  double sum = 0.0, sum2 = 0.0;
  int returns = 0, beams = 0;
  for (int k = 0; k < 20; ++k) {
    const slam::LaserScan scan = SimulateScan(box, pose, lidar, rng, k);
    for (int i = 0; i < 1081; ++i) {
      ++beams;
      if (!scan.isReturn(i)) continue;
      const double e = scan.ranges_m[i] - exact.ranges_m[i];
      sum += e;
      sum2 += e * e;
      ++returns;
    }
  }
  const double mean = sum / returns;
  EXPECT_NEAR(mean, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sum2 / returns - mean * mean), 0.02, 0.001);
  EXPECT_NEAR(1.0 - static_cast<double>(returns) / beams, 0.05, 0.01);

  // The same seed gives the same scan.
  std::mt19937 a(9), b(9);
  EXPECT_EQ(SimulateScan(box, pose, lidar, a, 0).ranges_m, SimulateScan(box, pose, lidar, b, 0).ranges_m);
}

TEST(SimWorld, OfficeIsClosedAndRichInWalls) {
  const World office = MakeOfficeWorld();
  EXPECT_GE(office.walls.size(), 80u);
  EXPECT_LE(office.walls.size(), 200u);
  for (const Segment& s : office.walls) {
    for (const Eigen::Vector2d& p : {s.a_m, s.b_m}) {
      ASSERT_GE(p.x(), -1e-9);
      ASSERT_LE(p.x(), 20.0 + 1e-9);
      ASSERT_GE(p.y(), -1e-9);
      ASSERT_LE(p.y(), 12.0 + 1e-9);
    }
  }
  // From the documented free places every beam of a full circle returns, and nothing is within
  // 0.3 m (the places are free).
  const slam::ScanGeometry circle = slam::test::FullCircle(720, 0.0);
  for (const slam::Pose2& pose : slam::test::OfficeMapPoses()) {
    const slam::LaserScan scan = slam::test::ExactScan(office, pose, slam::test::ExactLidar(circle));
    for (int i = 0; i < circle.beam_count; ++i) {
      ASSERT_TRUE(scan.isReturn(i)) << pose.x << "," << pose.y << " beam " << i;
      ASSERT_GT(scan.ranges_m[i], 0.3) << pose.x << "," << pose.y << " beam " << i;
    }
  }
}

}  // namespace
}  // namespace tsdslam::sim
