#include "tsdslam/slam/raycaster.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <tuple>

#include "slam_test_util.hpp"

namespace tsdslam::slam {
namespace {

using test::kDeg;

Eigen::Vector2d Dir(double angle_rad) { return {std::cos(angle_rad), std::sin(angle_rad)}; }

/// Writes the TSD of a straight surface through p0 whose free side faces normal (unit): the
/// signed distance n.(c - p0), in the band a ray needs (truncation plus a cell either side), over
/// half_length either side of p0 along the surface.
void WriteSurface(TsdGrid& grid, const Eigen::Vector2d& p0, const Eigen::Vector2d& normal,
                  double half_length) {
  const double band = grid.config().truncation_m + grid.cellSize();
  const Eigen::Vector2d tangent(-normal.y(), normal.x());
  const Eigen::Vector2d reach = Eigen::Vector2d::Constant(half_length + band);
  test::WriteField(grid, p0 - reach, p0 + reach, [&](const Eigen::Vector2d& c) {
    const double d = normal.dot(c - p0);
    if (std::abs(d) > band || std::abs(tangent.dot(c - p0)) > half_length) {
      return std::numeric_limits<double>::quiet_NaN();
    }
    return d;
  });
}

// ---------------------------------------------------------------------------------------------
// Axis-aligned rays: every axis direction, near and far walls, walls off the cell boundaries.

class AxisAlignedRay : public ::testing::TestWithParam<std::tuple<int, double>> {};

TEST_P(AxisAlignedRay, HitsTheWallWithinHalfACellFacingTheSensor) {
  const auto [quarter, distance_m] = GetParam();
  const Eigen::Vector2d dir = Dir(quarter * 90.0 * kDeg);
  const Eigen::Vector2d origin(0.1, -0.2);
  TsdGrid grid;
  WriteSurface(grid, origin + distance_m * dir, -dir, 1.0);

  const RayHit hit = CastRay(grid, origin, dir, 30.0);
  ASSERT_TRUE(hit.hit);
  const double half_cell = 0.5 * grid.cellSize();
  EXPECT_NEAR(hit.range_m, distance_m, half_cell);
  EXPECT_NEAR((hit.point_map - (origin + hit.range_m * dir)).norm(), 0.0, 1e-9);
  EXPECT_GT(hit.normal_map.dot(-dir), 0.99) << hit.normal_map.transpose();
  EXPECT_NEAR(hit.normal_map.norm(), 1.0, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Directions, AxisAlignedRay,
                         ::testing::Combine(::testing::Values(0, 1, 2, 3),
                                            ::testing::Values(0.5, 2.013, 7.3)));

// ---------------------------------------------------------------------------------------------

TEST(CastRay, DiagonalRayToAnAxisAlignedWall) {
  TsdGrid grid;
  const Eigen::Vector2d origin(0.03, 0.01);
  WriteSurface(grid, {2.013, 0.0}, {-1.0, 0.0}, 3.0);
  for (const double angle_deg : {45.0, -37.0, 20.0}) {
    const Eigen::Vector2d dir = Dir(angle_deg * kDeg);
    const RayHit hit = CastRay(grid, origin, dir, 30.0);
    ASSERT_TRUE(hit.hit) << angle_deg;
    EXPECT_NEAR(hit.point_map.x(), 2.013, 0.5 * grid.cellSize()) << angle_deg;
    EXPECT_NEAR(hit.range_m, (2.013 - origin.x()) / dir.x(), 0.5 * grid.cellSize() / dir.x());
    EXPECT_GT(hit.normal_map.dot(Eigen::Vector2d(-1.0, 0.0)), 0.99) << hit.normal_map.transpose();
  }
}

TEST(CastRay, AxisAlignedRayToADiagonalWall) {
  TsdGrid grid;
  // A wall through (3, 0) tilted by 30 deg, its free side towards the origin.
  const Eigen::Vector2d normal = -Dir(30.0 * kDeg);
  const Eigen::Vector2d p0(3.0, 0.0);
  WriteSurface(grid, p0, normal, 2.0);
  const RayHit hit = CastRay(grid, {0.0, 0.0}, {1.0, 0.0}, 30.0);
  ASSERT_TRUE(hit.hit);
  EXPECT_LT(std::abs(normal.dot(hit.point_map - p0)), 0.5 * grid.cellSize());
  EXPECT_GT(hit.normal_map.dot(normal), 0.98) << hit.normal_map.transpose();
}

TEST(CastRay, StartingInsideAnObstacleFindsTheNextRealSurface) {
  TsdGrid grid;
  // The ray starts in the negative band behind the back face of an object (x = 0.5), leaves it
  // (negative to positive: not a surface) and meets a wall at x = 2.0.
  test::WriteField(grid, {0.0, -0.5}, {2.2, 0.5},
                   [](const Eigen::Vector2d& c) { return std::min(c.x() - 0.5, 2.0 - c.x()); });
  const RayHit hit = CastRay(grid, {0.2, 0.0}, {1.0, 0.0}, 30.0);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.range_m, 1.8, 0.5 * grid.cellSize());
  EXPECT_GT(hit.normal_map.dot(Eigen::Vector2d(-1.0, 0.0)), 0.99) << hit.normal_map.transpose();
}

TEST(CastRay, NegativeToPositiveIsNotASurface) {
  TsdGrid grid;
  // Only the back face of an object: the ray from inside it must not report a hit.
  test::WriteField(grid, {0.0, -0.5}, {1.5, 0.5},
                   [](const Eigen::Vector2d& c) { return c.x() - 0.5; });
  EXPECT_FALSE(CastRay(grid, {0.2, 0.0}, {1.0, 0.0}, 30.0).hit);
  // The same surface cast from its free side is a surface.
  const RayHit hit = CastRay(grid, {1.2, 0.0}, {-1.0, 0.0}, 30.0);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.range_m, 0.7, 0.5 * grid.cellSize());
}

TEST(CastRay, RayLeavingTheMapReturnsNoHit) {
  TsdGrid grid;
  WriteSurface(grid, {2.0, 0.0}, {-1.0, 0.0}, 1.0);
  // Away from the only surface, from inside and from outside the allocated area.
  EXPECT_FALSE(CastRay(grid, {1.95, 0.0}, {-1.0, 0.0}, 30.0).hit);
  EXPECT_FALSE(CastRay(grid, {-5.0, 3.0}, Dir(135.0 * kDeg), 30.0).hit);
  // Parallel to the surface, in its free band.
  EXPECT_FALSE(CastRay(grid, {1.97, -0.9}, {0.0, 1.0}, 30.0).hit);
  // Towards it, but the range limit ends the ray first.
  EXPECT_FALSE(CastRay(grid, {0.0, 0.0}, {1.0, 0.0}, 1.9).hit);
  EXPECT_TRUE(CastRay(grid, {0.0, 0.0}, {1.0, 0.0}, 2.1).hit);
  // An empty grid has nothing to hit.
  EXPECT_FALSE(CastRay(TsdGrid(), {0.0, 0.0}, {1.0, 0.0}, 30.0).hit);
}

TEST(CastRay, CrossesUnallocatedPartitionsToTheFarWall) {
  TsdGrid grid;
  const double trunc = grid.config().truncation_m;
  // Known free space around the origin, then nothing for 9 m, then a wall at x = 10.02 and one at
  // x = -9.51.
  test::WriteField(grid, {-0.4, -0.4}, {0.4, 0.4}, [&](const Eigen::Vector2d&) { return trunc; });
  WriteSurface(grid, {10.02, 2.0}, {-1.0, 0.0}, 4.0);
  WriteSurface(grid, {-9.51, -2.0}, {1.0, 0.0}, 4.0);
  const double partition_m = grid.cellSize() * grid.partitionCells();
  // Partitions entirely between the free area and the walls are unallocated.
  for (int px = 1; (px + 1) * partition_m < 10.02 - 0.1; ++px) {
    ASSERT_EQ(grid.partition(px, 0), nullptr) << px;
  }
  for (int px = 1; (px + 1) * partition_m < 9.51 - 0.1; ++px) {
    ASSERT_EQ(grid.partition(-px - 1, -1), nullptr) << -px - 1;
  }
  const double half_cell = 0.5 * grid.cellSize();
  for (const double angle_deg : {0.0, 20.0, -10.0}) {
    const Eigen::Vector2d dir = Dir(angle_deg * kDeg);
    const RayHit hit = CastRay(grid, {0.0, 0.0}, dir, 30.0);
    ASSERT_TRUE(hit.hit) << angle_deg;
    EXPECT_NEAR(hit.point_map.x(), 10.02, half_cell) << angle_deg;
  }
  for (const double angle_deg : {180.0, 195.0, 170.0}) {
    const RayHit hit = CastRay(grid, {0.0, 0.0}, Dir(angle_deg * kDeg), 30.0);
    ASSERT_TRUE(hit.hit) << angle_deg;
    EXPECT_NEAR(hit.point_map.x(), -9.51, half_cell) << angle_deg;
  }
}

TEST(Raycast, VirtualScanOfAnIntegratedRoomMatchesTheWorld) {
  const sim::World world = sim::MakeBox(4.0, 3.0);
  TsdGrid grid;
  const Pose2 pose{1.7, 1.4, 0.3};
  Integrate(grid, test::ExactScan(world, pose, test::ExactLidar(test::FullCircle(1440, -M_PI))),
            pose, {});
  // From the integration pose and from a pose 0.3 m away, every beam hits the wall where the
  // world has it.
  for (const Pose2& from : {pose, Pose2{1.95, 1.55, -1.0}}) {
    const ScanGeometry g = test::FullCircle(360, 0.0);
    const VirtualScan scan = Raycast(grid, from, g, {});
    ASSERT_EQ(scan.hits.size(), 360u);
    EXPECT_EQ(scan.hitCount(), 360);
    double max_error = 0.0;
    for (int i = 0; i < g.beam_count; ++i) {
      const Eigen::Vector2d dir = Dir(from.theta + g.angleOf(i));
      const double truth = sim::CastWorldRay(world, from.translation(), dir);
      if (!scan.hits[i].hit) continue;
      max_error = std::max(max_error, std::abs(scan.hits[i].range_m - truth));
    }
    EXPECT_LT(max_error, grid.cellSize()) << "from " << from.x << "," << from.y;
  }
}

}  // namespace
}  // namespace tsdslam::slam
