// The wall check of the soak (tsdslam-eval --walls-of): a map drawn from the world itself holds
// every wall the poses see, a map with one wall erased loses that wall's share, and walls no ray
// reaches do not count.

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
      const bool west = std::abs(c.x()) < 0.02, east = std::abs(c.x() - 10.0) < 0.02;
      const bool south = std::abs(c.y()) < 0.02, north = std::abs(c.y() - 6.0) < 0.02;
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

}  // namespace
}  // namespace tsdslam::sim
