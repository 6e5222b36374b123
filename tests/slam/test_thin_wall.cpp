// The paper's Fig. 21 problem: a wall thinner than the truncation band, seen from both sides,
// must survive both sides' updates (TsdGridConfig::thin_wall_depth_m).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include "slam_test_util.hpp"
#include "tsdslam/slam/occupancy.hpp"

namespace tsdslam::slam {
namespace {

constexpr double kThicknessM = 0.05;
constexpr double kHalfLengthM = 2.0;
constexpr int kScansPerSide = 20;

// Parameters: x of the wall's centre line (on and off the cell boundaries), range noise sigma.
class ThinWall : public ::testing::TestWithParam<std::tuple<double, double>> {
 protected:
  void SetUp() override {
    const auto [x0, sigma] = GetParam();
    x0_ = x0;
    sim::World world;
    sim::AddWall(world, {x0, -kHalfLengthM}, {x0, kHalfLengthM}, kThicknessM);
    sim::LidarModel lidar = sim::Hokuyo1081();
    lidar.range_noise_sigma_m = sigma;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> distance(1.0, 3.0), along(-0.8, 0.8), turn(-0.3, 0.3);
    // Alternately from the left and from the right, 1-3 m away, facing the wall.
    std::vector<Pose2> poses;
    for (int k = 0; k < kScansPerSide; ++k) {
      poses.push_back({x0 - distance(rng), along(rng), turn(rng)});
      poses.push_back({x0 + distance(rng), along(rng), M_PI + turn(rng)});
    }
    test::IntegrateScans(grid_, world, poses, lidar, rng);
  }

  double x0_ = 0.0;
  TsdGrid grid_;
};

TEST_P(ThinWall, RaysFromBothSidesStillHitTheirFace) {
  const double tolerance = 1.5 * grid_.cellSize();
  const double left_face = x0_ - 0.5 * kThicknessM, right_face = x0_ + 0.5 * kThicknessM;
  int rays = 0;
  double worst_m = 0.0;
  for (int k = -30; k <= 30; ++k) {
    const double y = 0.05 * k;
    const RayHit from_left = CastRay(grid_, {x0_ - 1.5, y}, {1.0, 0.0}, 30.0);
    ASSERT_TRUE(from_left.hit) << "from the left at y = " << y;
    EXPECT_NEAR(from_left.point_map.x(), left_face, tolerance) << "from the left at y = " << y;
    const RayHit from_right = CastRay(grid_, {x0_ + 1.5, y}, {-1.0, 0.0}, 30.0);
    ASSERT_TRUE(from_right.hit) << "from the right at y = " << y;
    EXPECT_NEAR(from_right.point_map.x(), right_face, tolerance) << "from the right at y = " << y;
    worst_m = std::max({worst_m, std::abs(from_left.point_map.x() - left_face),
                        std::abs(from_right.point_map.x() - right_face)});
    ++rays;
  }
  EXPECT_EQ(rays, 61);
  RecordProperty("worst_face_error_um", static_cast<int>(1e6 * worst_m));
}

TEST_P(ThinWall, OccupancyCoversTheWall) {
  const OccupancyGrid map = ExportOccupancy(grid_);
  const double res = map.resolution_m;
  // Rows along the wall's length: covered when an occupied cell lies within a cell of the wall.
  int rows = 0, covered = 0;
  for (double y = -kHalfLengthM + 0.5 * res; y < kHalfLengthM; y += res) {
    const int iy = static_cast<int>(std::floor((y - map.origin_m.y()) / res));
    bool hit = false;
    for (double x = x0_ - 0.5 * kThicknessM - res; x <= x0_ + 0.5 * kThicknessM + res; x += res) {
      const int ix = static_cast<int>(std::floor((x - map.origin_m.x()) / res));
      if (ix >= 0 && iy >= 0 && ix < map.width && iy < map.height &&
          map.at(ix, iy) == OccupancyGrid::kOccupied) {
        hit = true;
      }
    }
    ++rows;
    covered += hit ? 1 : 0;
  }
  EXPECT_EQ(rows, 160);
  RecordProperty("rows_covered", covered);
  EXPECT_GE(static_cast<double>(covered) / rows, 0.9) << covered << " of " << rows << " rows";
}

INSTANTIATE_TEST_SUITE_P(Offsets, ThinWall,
                         ::testing::Combine(::testing::Values(0.0, 0.0125, 0.31),
                                            ::testing::Values(0.0, 0.01)));

}  // namespace
}  // namespace tsdslam::slam
