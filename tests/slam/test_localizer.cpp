#include "tsdslam/slam/localizer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "slam_test_util.hpp"
#include "tsdslam/slam/integrator.hpp"

namespace tsdslam::slam {
namespace {

using test::kDeg;

constexpr int kPoses = 200;
constexpr double kStepM = 0.1;

/// 200 poses 0.1 m apart along a route through the office: east along the corridor, south
/// through a door into a room and across it. The heading follows the chord over +-0.25 m of
/// route, so the robot turns over half a metre at the corners.
std::vector<Pose2> OfficeRoute() {
  const std::vector<Eigen::Vector2d> waypoints = {
      {1.5, 6.0}, {13.5, 6.0}, {13.5, 2.5}, {12.2, 2.5}, {12.2, 1.8}, {14.8, 1.8}};
  auto at = [&](double s) {
    s = std::max(0.0, s);
    for (size_t k = 1; k < waypoints.size(); ++k) {
      const double len = (waypoints[k] - waypoints[k - 1]).norm();
      if (s <= len || k + 1 == waypoints.size()) {
        return Eigen::Vector2d(waypoints[k - 1] + (waypoints[k] - waypoints[k - 1]) * (std::min(s, len) / len));
      }
      s -= len;
    }
    return waypoints.back();
  };
  std::vector<Pose2> poses;
  for (int i = 0; i < kPoses; ++i) {
    const double s = i * kStepM;
    const Eigen::Vector2d p = at(s), chord = at(s + 0.25) - at(s - 0.25);
    poses.push_back({p.x(), p.y(), std::atan2(chord.y(), chord.x())});
  }
  return poses;
}

TEST(OfficeRoute, Has200PosesAtTenCentimetreSteps) {
  const std::vector<Pose2> route = OfficeRoute();
  ASSERT_EQ(route.size(), 200u);
  for (size_t i = 1; i < route.size(); ++i) {
    ASSERT_NEAR(test::TranslationError(route[i], route[i - 1]), kStepM, 1e-6) << i;
  }
}

TEST(Localizer, TracksTheOfficeRouteWithNoisyOdometry) {
  const sim::World world = sim::MakeOfficeWorld();
  const std::vector<Pose2> truth = OfficeRoute();
  sim::LidarModel lidar = sim::Hokuyo1081();
  lidar.range_noise_sigma_m = 0.01;
  std::mt19937 rng(2024);
  std::normal_distribution<double> normal(0.0, 1.0);

  // Wheel odometry in its own frame: the true step plus noise (5 % of the step in x and y;
  // heading 0.02 rad per metre plus 0.005 per radian turned, as the datasets' odometry).
  Pose2 T_odom_sensor{-3.0, 7.0, 1.0};
  Localizer localizer({}, truth.front());
  TsdGrid grid;
  int accepted = 0;
  double max_error_m = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (i > 0) {
      Pose2 step = Between(truth[i - 1], truth[i]);
      const double len = std::hypot(step.x, step.y);
      step.x += 0.05 * len * normal(rng);
      step.y += 0.05 * len * normal(rng);
      step.theta += (0.02 * len + 0.005 * std::abs(step.theta)) * normal(rng);
      T_odom_sensor = T_odom_sensor * step;
    }
    LaserScan scan = sim::SimulateScan(world, truth[i], lidar, rng, 0.1 * static_cast<double>(i));
    scan.T_odom_sensor = T_odom_sensor;
    const LocalizeResult r = localizer.localize(grid, scan);
    ASSERT_TRUE(r.T_map_sensor.isFinite()) << "scan " << i;
    if (i == 0) {
      EXPECT_TRUE(r.seeded);
    } else {
      accepted += r.registration.accepted ? 1 : 0;
    }
    if (r.integrate) {
      Integrate(grid, scan, r.T_map_sensor, {});
      localizer.markIntegrated(r.T_map_sensor);
    }
    max_error_m = std::max(max_error_m, test::TranslationError(r.T_map_sensor, truth[i]));
  }
  const Pose2& final_pose = localizer.pose();
  RecordProperty("final_error_mm",
                 static_cast<int>(1000.0 * test::TranslationError(final_pose, truth.back())));
  RecordProperty("max_error_mm", static_cast<int>(1000.0 * max_error_m));
  RecordProperty("accepted", accepted);
  EXPECT_LT(test::TranslationError(final_pose, truth.back()), 0.05);
  EXPECT_LT(test::RotationErrorDeg(final_pose, truth.back()), 1.0);
  EXPECT_LT(max_error_m, 0.1);
  EXPECT_GE(accepted, 190);
}

}  // namespace
}  // namespace tsdslam::slam
