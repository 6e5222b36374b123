#include "tsdslam/slam/tsd_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "slam_test_util.hpp"

namespace tsdslam::slam {
namespace {

using test::WriteCell;

TEST(TsdGrid, UnknownCellsAreNanWithZeroWeight) {
  TsdGrid grid;
  EXPECT_TRUE(grid.empty());
  EXPECT_TRUE(std::isnan(grid.tsd(0, 0)));
  EXPECT_TRUE(std::isnan(grid.tsd(-12345, 6789)));
  EXPECT_EQ(grid.weight(0, 0), 0.0f);
  EXPECT_TRUE(std::isnan(grid.interpolate({0.3, -0.7})));

  // A freshly allocated partition is unknown everywhere until a cell is written.
  const TsdGrid::Partition& p = grid.partitionForWrite(0, 0);
  for (size_t i = 0; i < p.tsd_m.size(); ++i) {
    ASSERT_TRUE(std::isnan(p.tsd_m[i])) << "cell " << i;
    ASSERT_EQ(p.weight[i], 0.0f);
  }
  EXPECT_TRUE(std::isnan(grid.tsd(5, 7)));
  WriteCell(grid, 5, 7, 0.05f);
  EXPECT_FLOAT_EQ(grid.tsd(5, 7), 0.05f);
  EXPECT_TRUE(std::isnan(grid.tsd(6, 7)));
  // Interpolation needs all four cells around the point.
  EXPECT_TRUE(std::isnan(grid.interpolate(grid.cellCenter(5, 7) + Eigen::Vector2d(0.001, 0.001))));
}

TEST(TsdGrid, PartitionsAllocateLazilyInEveryDirection) {
  TsdGrid grid;
  const int pc = grid.partitionCells();
  // One cell in each quadrant, far apart, including negative coordinates.
  const std::pair<int, int> cells[] = {{3, 4}, {-1, -1}, {-40 * pc - 5, 7}, {9, -25 * pc + 2},
                                       {60 * pc + 1, 33 * pc}, {-7 * pc, -9 * pc}};
  std::set<std::pair<int, int>> partitions;
  for (const auto& [ix, iy] : cells) {
    WriteCell(grid, ix, iy, -0.01f * static_cast<float>(partitions.size() + 1));
    partitions.insert({ix >> grid.shift(), iy >> grid.shift()});
    EXPECT_EQ(grid.partitionCount(), partitions.size());
  }
  // Every write reads back through the cell accessors; its partition exists, its neighbours not.
  float expected = 0.0f;
  for (const auto& [ix, iy] : cells) {
    expected -= 0.01f;
    EXPECT_FLOAT_EQ(grid.tsd(ix, iy), expected) << ix << "," << iy;
    EXPECT_EQ(grid.weight(ix, iy), 1.0f);
    const int px = ix >> grid.shift(), py = iy >> grid.shift();
    EXPECT_NE(grid.partition(px, py), nullptr);
    if (!partitions.count({px + 1, py})) {
      EXPECT_EQ(grid.partition(px + 1, py), nullptr);
    }
    if (!partitions.count({px, py - 1})) {
      EXPECT_EQ(grid.partition(px, py - 1), nullptr);
    }
  }
  // Cell -1 lies in partition -1: floor division, not truncation towards zero.
  EXPECT_NE(grid.partition(-1, -1), nullptr);
  int px0, py0, px1, py1;
  ASSERT_TRUE(grid.partitionBounds(&px0, &py0, &px1, &py1));
  EXPECT_EQ(px0, -41);
  EXPECT_EQ(py0, -25);
  EXPECT_EQ(px1, 60);
  EXPECT_EQ(py1, 33);

  int visited = 0;
  grid.forEachPartition([&](int px, int py, const TsdGrid::Partition&) {
    EXPECT_TRUE(partitions.count({px, py})) << px << "," << py;
    ++visited;
  });
  EXPECT_EQ(visited, static_cast<int>(partitions.size()));
}

TEST(TsdGrid, IntegrationAtNegativeCoordinatesAllocatesThere) {
  TsdGrid grid;
  // A room entirely in the negative quadrant, scanned from its middle.
  sim::World world;
  sim::AddWall(world, {-6.0, -5.0}, {-2.0, -5.0});
  sim::AddWall(world, {-2.0, -5.0}, {-2.0, -2.0});
  sim::AddWall(world, {-2.0, -2.0}, {-6.0, -2.0});
  sim::AddWall(world, {-6.0, -2.0}, {-6.0, -5.0});
  const Pose2 pose{-4.0, -3.5, 0.2};
  const IntegrationResult r = Integrate(
      grid, test::ExactScan(world, pose, test::ExactLidar(test::FullCircle(1440, -M_PI))), pose, {});
  EXPECT_EQ(static_cast<size_t>(r.partitions_allocated), grid.partitionCount());
  int px0, py0, px1, py1;
  ASSERT_TRUE(grid.partitionBounds(&px0, &py0, &px1, &py1));
  const double partition_m = grid.cellSize() * grid.partitionCells();
  // The allocated area covers the room (plus the truncation band) and nothing far beyond it.
  EXPECT_LE(px0 * partition_m, -6.0);
  EXPECT_GE((px1 + 1) * partition_m, -2.0);
  EXPECT_LE(py0 * partition_m, -5.0);
  EXPECT_GE((py1 + 1) * partition_m, -2.0);
  EXPECT_GT(px0 * partition_m, -6.0 - partition_m - 0.2);
  EXPECT_LT((px1 + 1) * partition_m, -2.0 + partition_m + 0.2);
  EXPECT_LT(px1, 0);
  EXPECT_LT(py1, 0);
  EXPECT_GT(grid.tsd(grid.cellOf({-4.0, -3.5}).x, grid.cellOf({-4.0, -3.5}).y), 0.0f);
}

TEST(TsdGrid, MemoryFollowsAllocatedPartitionsNotTheirBoundingBox) {
  TsdGrid grid;
  const size_t cells = static_cast<size_t>(grid.partitionCells()) * grid.partitionCells();
  // A cell needs at least its distance and weight.
  const size_t min_partition_bytes = cells * 2 * sizeof(float);

  // Compact blocks of 8 x 8 and 16 x 16 partitions: four times the partitions, four times the
  // memory.
  auto block_bytes = [&](int side) {
    TsdGrid block;
    for (int py = 0; py < side; ++py) {
      for (int px = 0; px < side; ++px) block.partitionForWrite(px - side / 2, py - side / 2);
    }
    EXPECT_EQ(block.partitionCount(), static_cast<size_t>(side * side));
    EXPECT_GE(block.memoryBytes(), static_cast<size_t>(side * side) * min_partition_bytes);
    return static_cast<double>(block.memoryBytes());
  };
  EXPECT_NEAR(block_bytes(16) / block_bytes(8), 4.0, 0.4);
  // An empty grid holds no partition memory.
  EXPECT_LT(grid.memoryBytes(), min_partition_bytes);

  // Two partitions 500 partitions (400 m) apart: the bounding box holds 250,000 partitions. At
  // most an index of the box may grow with it (a pointer per slot): under 0.5 % of a dense grid.
  TsdGrid sparse;
  sparse.partitionForWrite(-250, -250);
  sparse.partitionForWrite(250, 250);
  EXPECT_EQ(sparse.partitionCount(), 2u);
  const double bbox_dense_bytes = 501.0 * 501.0 * static_cast<double>(min_partition_bytes);
  EXPECT_LT(static_cast<double>(sparse.memoryBytes()), 0.005 * bbox_dense_bytes);
}

TEST(TsdGrid, CellOfAndCellCenterAgree) {
  for (const double cell_m : {0.025, 0.05, 0.1}) {
    TsdGridConfig config;
    config.cell_size_m = cell_m;
    config.truncation_m = 3.0 * cell_m;
    config.thin_wall_depth_m = cell_m;
    const TsdGrid grid(config);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> coord(-500.0, 500.0);
    for (int k = 0; k < 2000; ++k) {
      const Eigen::Vector2d p(coord(rng), coord(rng));
      const CellIndex c = grid.cellOf(p);
      const Eigen::Vector2d centre = grid.cellCenter(c.x, c.y);
      // The point lies in its cell: within half a cell of the centre along each axis.
      ASSERT_LE((p - centre).cwiseAbs().maxCoeff(), 0.5 * cell_m + 1e-9) << p.transpose();
      const CellIndex back = grid.cellOf(centre);
      ASSERT_EQ(back.x, c.x);
      ASSERT_EQ(back.y, c.y);
    }
    // Cell (ix, iy) covers [ix, ix + 1) cell sizes: the boundary belongs to the upper cell.
    EXPECT_EQ(grid.cellOf({0.0, 0.0}).x, 0);
    EXPECT_EQ(grid.cellOf({-1e-9, -1e-9}).x, -1);
    EXPECT_EQ(grid.cellOf({-1e-9, -1e-9}).y, -1);
    EXPECT_EQ(grid.cellOf({-cell_m * 2.5, 0.0}).x, -3);
    EXPECT_NEAR(grid.cellCenter(-1, -1).x(), -0.5 * cell_m, 1e-12);
    EXPECT_NEAR(grid.cellCenter(4, 0).x(), 4.5 * cell_m, 1e-12);
  }
}

TEST(TsdGrid, InterpolateIsBilinearBetweenCellCentres) {
  TsdGrid grid;
  // A field linear in x and y is reproduced exactly by bilinear interpolation.
  auto field = [](const Eigen::Vector2d& c) { return 0.3 * c.x() - 0.2 * c.y() + 0.01; };
  for (int iy = -3; iy <= 3; ++iy) {
    for (int ix = -3; ix <= 3; ++ix) {
      WriteCell(grid, ix, iy, static_cast<float>(field(grid.cellCenter(ix, iy))));
    }
  }
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(-0.031, 0.017),
                                  Eigen::Vector2d(0.04, -0.05)}) {
    EXPECT_NEAR(grid.interpolate(p), field(p), 1e-6) << p.transpose();
  }
}

}  // namespace
}  // namespace tsdslam::slam
