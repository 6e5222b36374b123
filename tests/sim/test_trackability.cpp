// The shipped paths are trackable by a point-to-line scan matcher: at every pose along them the
// exact scan constrains the translation in every direction (office, maze), while the corridor is
// the hard case it is meant to be (almost no constraint along it).
//
// Figure: the smallest eigenvalue of the translational point-to-line information per return,
// lambda_min(sum_i n_i n_i^T) / returns, where n_i is the normal of the wall that beam i hits.
// 0.5 is a round room; 0 is a straight corridor with nothing across it. Measured: office demo
// 0.11, late-join 0.11, maze 0.042 (its 8.4 m top lane), corridor 0.0009.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "sim_test_util.hpp"
#include "tsdslam/sim/scenario.hpp"

namespace tsdslam::sim {
namespace {

using test::DistanceToSegment;
using test::WorldsPath;

// The weakest-direction constraint of the exact scan from pose (see above).
double WeakestConstraint(const World& world, const slam::Pose2& T_world_sensor,
                         const LidarModel& lidar) {
  const slam::ScanGeometry& g = lidar.geometry;
  Eigen::Matrix2d info = Eigen::Matrix2d::Zero();
  int returns = 0;
  for (int i = 0; i < g.beam_count; ++i) {
    const double angle = T_world_sensor.theta + g.angleOf(i);
    const Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
    const double range = CastWorldRay(world, T_world_sensor.translation(), dir);
    if (!std::isfinite(range) || range >= g.range_max_m) continue;
    const Eigen::Vector2d hit = T_world_sensor.translation() + range * dir;
    for (const Segment& s : world.walls) {
      if (DistanceToSegment(hit, s) > 1e-7) continue;
      const Eigen::Vector2d t = (s.b_m - s.a_m).normalized();
      const Eigen::Vector2d n(-t.y(), t.x());
      info += n * n.transpose();
      ++returns;
      break;
    }
  }
  if (returns == 0) return 0.0;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(info / returns).eigenvalues()(0);
}

// The smallest figure over every robot's path, sampled every 0.5 s.
double WorstAlongPaths(const Scenario& scenario) {
  double worst = 1.0;
  for (int r = 0; r < static_cast<int>(scenario.robots.size()); ++r) {
    for (double t = scenario.robots[static_cast<size_t>(r)].start_time_s; t <= scenario.duration_s;
         t += 0.5) {
      worst = std::min(worst, WeakestConstraint(WorldAt(scenario, t, r), TruePose(scenario, r, t),
                                                scenario.robots[static_cast<size_t>(r)].lidar));
    }
  }
  return worst;
}

TEST(Trackability, OfficeAndMazePathsAreConstrainedInEveryDirection) {
  for (const char* file : {"demo-office.yaml", "late-join.yaml", "maze-run.yaml"}) {
    const double worst = WorstAlongPaths(LoadScenario(WorldsPath(file)));
    RecordProperty(std::string("weakest_") + file, std::to_string(worst));
    // At least 3 % of the returns constrain the weakest direction (about 30 Hokuyo beams).
    EXPECT_GT(worst, 0.03) << file;
  }
}

TEST(Trackability, CorridorIsDegenerateAlongItsAxis) {
  const Scenario scenario = LoadScenario(WorldsPath("corridor-run.yaml"));
  const double worst = WorstAlongPaths(scenario);
  RecordProperty("weakest_corridor", std::to_string(worst));
  EXPECT_LT(worst, 0.005);
}

}  // namespace
}  // namespace tsdslam::sim
