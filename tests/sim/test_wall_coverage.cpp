// The wall check of the soak (tsdslam-eval --walls-of): a map drawn from the world itself holds
// every wall the poses see, a map with one wall erased loses that wall's share, and walls no ray
// reaches do not count. The phantom check: a map of the world has no wall where the world has
// none; a copy of the box drawn rotated shows as its share of phantom cells.

#include "tsdslam/sim/wall_coverage.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace tsdslam::sim {
namespace {

// A 10 m x 6 m box drawn into a 2.5 cm occupancy grid: its four walls occupied, inside free.
slam::OccupancyGrid DrawBox(bool with_north_wall) {
  slam::OccupancyGrid map;
  map.resolution_m = 0.025;
  map.origin_m = {-0.5, -0.5};
  map.width = 440;
  map.height = 280;
  map.cells.assign(static_cast<size_t>(map.width) * map.height, slam::OccupancyGrid::kFree);
  for (int iy = 0; iy < map.height; ++iy) {
    for (int ix = 0; ix < map.width; ++ix) {
      const Eigen::Vector2d c = map.cellCenter(ix, iy);
      const bool inside_x = c.x() > -0.02 && c.x() < 10.02, inside_y = c.y() > -0.02 && c.y() < 6.02;
      const bool west = inside_y && std::abs(c.x()) < 0.02, east = inside_y && std::abs(c.x() - 10.0) < 0.02;
      const bool south = inside_x && std::abs(c.y()) < 0.02, north = inside_x && std::abs(c.y() - 6.0) < 0.02;
      if (west || east || south || (north && with_north_wall)) map.at(ix, iy) = slam::OccupancyGrid::kOccupied;
    }
  }
  return map;
}

TEST(WallCoverage, AMapOfTheWorldHoldsEverySeenWall) {
  const World box = MakeBox(10.0, 6.0);
  const std::vector<slam::Pose2> path{{2.0, 3.0, 0.0}, {5.0, 3.0, 0.0}, {8.0, 3.0, 0.0}};
  const WallCoverage c = CheckWallCoverage(box, DrawBox(true), path);
  EXPECT_EQ(c.poses, 3);
  EXPECT_GT(c.seen, 1500);  // 720 rays from each pose, nearly all within 10 m
  EXPECT_EQ(c.mapped, c.seen);
  EXPECT_DOUBLE_EQ(c.ratio(), 1.0);
}

TEST(WallCoverage, AnErasedWallShowsAsSeenButNotMapped) {
  const World box = MakeBox(10.0, 6.0);
  const std::vector<slam::Pose2> path{{5.0, 3.0, 0.0}};
  const WallCoverage c = CheckWallCoverage(box, DrawBox(false), path);
  // From the centre of the box the north wall takes the rays between the angles to its corners.
  const double north_share = (std::atan2(3.0, -5.0) - std::atan2(3.0, 5.0)) / (2.0 * M_PI);
  EXPECT_NEAR(1.0 - c.ratio(), north_share, 0.01);
}

TEST(WallCoverage, PosesCloserThanTheSpacingCountOnceAndFarWallsNotAtAll) {
  const World box = MakeBox(10.0, 6.0);
  WallCoverageConfig config;
  config.max_range_m = 2.5;  // from (1, 3): only the west wall (1 m) and no other
  const std::vector<slam::Pose2> path{{1.0, 3.0, 0.0}, {1.1, 3.0, 0.0}};
  const WallCoverage c = CheckWallCoverage(box, DrawBox(true), path, config);
  EXPECT_EQ(c.poses, 1);
  // Rays reaching the west wall within 2.5 m: those within acos(1 / 2.5) of west.
  EXPECT_NEAR(c.seen, 720.0 * 2.0 * std::acos(1.0 / 2.5) / (2.0 * M_PI), 3.0);
  config.tolerance_m = -1.0;
  EXPECT_THROW(CheckWallCoverage(box, DrawBox(true), path, config), std::invalid_argument);
}

TEST(MapPhantoms, AMapOfTheWorldHasNoneAndARotatedCopyShows) {
  const World box = MakeBox(10.0, 6.0);
  const slam::OccupancyGrid map = DrawBox(true);
  const MapPhantoms clean = CheckMapPhantoms(box, map);
  EXPECT_GT(clean.occupied, 1000);
  EXPECT_EQ(clean.phantom, 0);
  // The same box turned by 25 deg about its centre and drawn over the map: apart from the cells
  // near where the two copies cross, every cell of the copy is a phantom (near each of the eight
  // crossings 2 x 0.1 m / sin 25 deg = 0.47 m of the copy's 32 m lies within 0.1 m of a wall:
  // 12 %).
  slam::OccupancyGrid both = map;
  const double a = 25.0 * M_PI / 180.0;
  const Eigen::Vector2d centre(5.0, 3.0);
  int copy = 0;
  for (int iy = 0; iy < map.height; ++iy) {
    for (int ix = 0; ix < map.width; ++ix) {
      if (map.at(ix, iy) != slam::OccupancyGrid::kOccupied) continue;
      const Eigen::Vector2d d = map.cellCenter(ix, iy) - centre;
      const Eigen::Vector2d p = centre + Eigen::Vector2d(std::cos(a) * d.x() - std::sin(a) * d.y(),
                                                         std::sin(a) * d.x() + std::cos(a) * d.y());
      const Eigen::Vector2d at = (p - map.origin_m) / map.resolution_m;
      const int jx = static_cast<int>(std::floor(at.x())), jy = static_cast<int>(std::floor(at.y()));
      if (jx < 0 || jy < 0 || jx >= map.width || jy >= map.height) continue;
      if (both.at(jx, jy) != slam::OccupancyGrid::kOccupied) ++copy;
      both.at(jx, jy) = slam::OccupancyGrid::kOccupied;
    }
  }
  const MapPhantoms rotated = CheckMapPhantoms(box, both);
  EXPECT_EQ(rotated.occupied, clean.occupied + copy);
  EXPECT_GT(rotated.phantom, 0.8 * copy);
  EXPECT_LE(rotated.phantom, copy);
  EXPECT_THROW(CheckMapPhantoms(box, map, -0.1), std::invalid_argument);
}

}  // namespace
}  // namespace tsdslam::sim
