#include "tsdslam/slam/occupancy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "slam_test_util.hpp"

namespace tsdslam::slam {
namespace {

// A 4.01 m x 3.013 m room (two of its walls off the cell boundaries), scanned all around from
// three places.
constexpr double kWidthM = 4.01, kHeightM = 3.013;

TsdGrid ScannedBox() {
  TsdGrid grid;
  const sim::World world = sim::MakeBox(kWidthM, kHeightM);
  std::mt19937 rng(5);
  test::IntegrateScans(grid, world, {{2.0, 1.5, 0.0}, {1.1, 0.9, 1.0}, {3.1, 2.2, -2.0}},
                       test::ExactLidar(test::FullCircle(1440, -M_PI)), rng);
  return grid;
}

/// The map cell containing a world point.
int8_t CellAt(const OccupancyGrid& map, const Eigen::Vector2d& p) {
  const int ix = static_cast<int>(std::floor((p.x() - map.origin_m.x()) / map.resolution_m));
  const int iy = static_cast<int>(std::floor((p.y() - map.origin_m.y()) / map.resolution_m));
  if (ix < 0 || iy < 0 || ix >= map.width || iy >= map.height) return OccupancyGrid::kUnknown;
  return map.at(ix, iy);
}

TEST(ExportOccupancy, BoxRoomIsFreeInsideOccupiedOnTheWallsUnknownOutside) {
  const TsdGrid grid = ScannedBox();
  const OccupancyGrid map = ExportOccupancy(grid);
  EXPECT_DOUBLE_EQ(map.resolution_m, grid.cellSize());
  ASSERT_EQ(map.cells.size(), static_cast<size_t>(map.width) * map.height);
  int free = 0, occupied = 0, unknown = 0;
  for (int8_t c : map.cells) {
    ASSERT_TRUE(c == OccupancyGrid::kUnknown || c == OccupancyGrid::kFree ||
                c == OccupancyGrid::kOccupied)
        << static_cast<int>(c);
    free += c == OccupancyGrid::kFree ? 1 : 0;
    occupied += c == OccupancyGrid::kOccupied ? 1 : 0;
    unknown += c == OccupancyGrid::kUnknown ? 1 : 0;
  }
  EXPECT_GT(free, 0);
  EXPECT_GT(occupied, 0);
  EXPECT_GT(unknown, 0);
  // Inside, 10 cm off the walls: free everywhere.
  for (double y = 0.1; y < kHeightM - 0.1; y += 0.05) {
    for (double x = 0.1; x < kWidthM - 0.1; x += 0.05) {
      ASSERT_EQ(CellAt(map, {x, y}), OccupancyGrid::kFree) << x << "," << y;
    }
  }
  // Outside, beyond the truncation band: unknown.
  for (double t = 0.2; t < 2.8; t += 0.1) {
    EXPECT_EQ(CellAt(map, {-0.3, t}), OccupancyGrid::kUnknown);
    EXPECT_EQ(CellAt(map, {kWidthM + 0.3, t}), OccupancyGrid::kUnknown);
    EXPECT_EQ(CellAt(map, {t, -0.3}), OccupancyGrid::kUnknown);
    EXPECT_EQ(CellAt(map, {t, kHeightM + 0.3}), OccupancyGrid::kUnknown);
  }
  // On each wall, every 10 cm: an occupied cell within a cell of the wall line.
  const double res = map.resolution_m;
  auto occupied_near = [&](const Eigen::Vector2d& p) {
    for (double dy = -res; dy <= res + 1e-9; dy += res) {
      for (double dx = -res; dx <= res + 1e-9; dx += res) {
        if (CellAt(map, p + Eigen::Vector2d(dx, dy)) == OccupancyGrid::kOccupied) return true;
      }
    }
    return false;
  };
  for (double t = 0.2; t < 2.8; t += 0.1) {
    EXPECT_TRUE(occupied_near({0.0, t})) << "west wall at y = " << t;
    EXPECT_TRUE(occupied_near({kWidthM, t})) << "east wall at y = " << t;
    EXPECT_TRUE(occupied_near({t, 0.0})) << "south wall at x = " << t;
    EXPECT_TRUE(occupied_near({t, kHeightM})) << "north wall at x = " << t;
  }
}

TEST(ExportOccupancy, CountOccupiedOfABoxIsItsPerimeterInCells) {
  const TsdGrid grid = ScannedBox();
  const double perimeter_cells = 2.0 * (kWidthM + kHeightM) / grid.cellSize();  // 561
  const int occupied = CountOccupied(ExportOccupancy(grid));
  RecordProperty("occupied", occupied);
  EXPECT_NEAR(occupied, perimeter_cells, 0.1 * perimeter_cells);
}

TEST(ExportOccupancy, CoversTheBoundingBoxOfAllocatedPartitionsOnly) {
  TsdGrid grid;
  const int pc = grid.partitionCells();
  const double partition_m = pc * grid.cellSize();
  // Two single cells: one in partition (-2, -1), one in partition (3, 2).
  test::WriteCell(grid, -2 * pc + 5, -pc + 7, 0.05f);
  test::WriteCell(grid, 3 * pc + 1, 2 * pc + 2, 0.05f);
  ASSERT_EQ(grid.partitionCount(), 2u);
  const OccupancyGrid map = ExportOccupancy(grid);
  EXPECT_EQ(map.width, 6 * pc);
  EXPECT_EQ(map.height, 4 * pc);
  EXPECT_NEAR(map.origin_m.x(), -2 * partition_m, 1e-9);
  EXPECT_NEAR(map.origin_m.y(), -1 * partition_m, 1e-9);
  EXPECT_EQ(CountOccupied(map), 0);
  int free = 0;
  for (int8_t c : map.cells) free += c == OccupancyGrid::kFree ? 1 : 0;
  EXPECT_EQ(free, 2);
  EXPECT_EQ(map.at(5, 7), OccupancyGrid::kFree);
  EXPECT_EQ(map.at(5 * pc + 1, 3 * pc + 2), OccupancyGrid::kFree);
  // The scanned room: the map spans exactly its partitions.
  const TsdGrid room = ScannedBox();
  int px0, py0, px1, py1;
  ASSERT_TRUE(room.partitionBounds(&px0, &py0, &px1, &py1));
  const OccupancyGrid room_map = ExportOccupancy(room);
  EXPECT_EQ(room_map.width, (px1 - px0 + 1) * pc);
  EXPECT_EQ(room_map.height, (py1 - py0 + 1) * pc);
  EXPECT_NEAR(room_map.origin_m.x(), px0 * partition_m, 1e-9);
  EXPECT_NEAR(room_map.origin_m.y(), py0 * partition_m, 1e-9);
}

TEST(ExportOccupancy, EmptyGridGivesAnEmptyMap) {
  const OccupancyGrid map = ExportOccupancy(TsdGrid());
  EXPECT_EQ(map.width, 0);
  EXPECT_EQ(map.height, 0);
  EXPECT_TRUE(map.cells.empty());
  EXPECT_EQ(CountOccupied(map), 0);
}

/// One full-circle scan of the box from its middle.
TsdGrid OneScanBox() {
  TsdGrid grid;
  const sim::World world = sim::MakeBox(kWidthM, kHeightM);
  const Pose2 pose{2.0, 1.5, 0.0};
  Integrate(grid, test::ExactScan(world, pose, test::ExactLidar(test::FullCircle(1440, -M_PI))),
            pose, {});
  return grid;
}

TEST(ExportOccupancy, ASingleScanShowsItsWallsWithTheDefaultConfig) {
  // OccupancyConfig::min_weight defaults to "any observation counts".
  const TsdGrid grid = OneScanBox();
  const double perimeter_cells = 2.0 * (kWidthM + kHeightM) / grid.cellSize();
  EXPECT_NEAR(CountOccupied(ExportOccupancy(grid)), perimeter_cells, 0.1 * perimeter_cells);
}

TEST(ExportOccupancy, CellsBelowTheMinimumWeightAreUnknown) {
  // One scan gives no cell more than the weight of one head-on observation (1): with min_weight
  // 1.5 nothing is known yet.
  const TsdGrid grid = OneScanBox();
  OccupancyConfig config;
  config.min_weight = 1.5f;
  const OccupancyGrid map = ExportOccupancy(grid, config);
  ASSERT_FALSE(map.cells.empty());
  for (int8_t c : map.cells) ASSERT_EQ(c, OccupancyGrid::kUnknown);
}

}  // namespace
}  // namespace tsdslam::slam
