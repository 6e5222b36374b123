// Pose graph optimization and the loop-closure submap rendering.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tsdslam/slam/loop_closure.hpp"
#include "tsdslam/slam/pose_graph.hpp"
#include "tsdslam/slam/sequential_slam.hpp"
#include "tsdslam/slam/slam_config.hpp"

namespace tsdslam::slam {
namespace {

Eigen::Matrix3d Info(double sigma_m, double sigma_rad) {
  return Eigen::Vector3d(1 / (sigma_m * sigma_m), 1 / (sigma_m * sigma_m), 1 / (sigma_rad * sigma_rad)).asDiagonal();
}

// A robot drives a 10 m x 10 m square (40 steps of 1 m, turning 90 deg at the corners) with
// odometry that drifts 1 deg per step; one loop edge says it came back to the start. Without
// the edge the end lands ~6 m away; with it the end is back within 1 cm.
TEST(PoseGraph, SquareLoopClosesWithOneEdge) {
  std::vector<Pose2> truth{{0, 0, 0}};
  for (int k = 1; k <= 40; ++k) {
    const double turn = (k % 10 == 0) ? M_PI / 2 : 0.0;
    truth.push_back(truth.back() * Pose2{1.0, 0.0, turn});
  }
  PoseGraph graph;
  Pose2 drifted = truth.front();
  graph.addNode(drifted);
  graph.addPrior(0, truth.front(), Info(1e-3, 1e-4));
  for (int k = 1; k <= 40; ++k) {
    const Pose2 step = Between(truth[k - 1], truth[k]);
    const Pose2 measured{step.x, step.y, step.theta + 0.0175};
    drifted = drifted * measured;
    graph.addNode(drifted);
    graph.addEdge({k - 1, k, measured, Info(0.05, 0.02), 0.0});
  }
  const double before = (graph.pose(40).translation() - truth[40].translation()).norm();
  EXPECT_GT(before, 3.0);
  graph.addEdge({0, 40, Between(truth[0], truth[40]), Info(0.01, 0.002), 3.0});
  const PoseGraphOptimizeResult result = graph.optimize({});
  EXPECT_TRUE(result.solved);
  EXPECT_LT(result.final_chi2, result.initial_chi2 * 1e-2);
  const double after = (graph.pose(40).translation() - truth[40].translation()).norm();
  RecordProperty("end_error_m", std::to_string(after));
  EXPECT_LT(after, 0.01);
  double worst = 0.0;
  for (int k = 0; k <= 40; ++k) worst = std::max(worst, (graph.pose(k).translation() - truth[k].translation()).norm());
  EXPECT_LT(worst, 0.6);  // the drift is spread over the loop, not left at its end
}

// A wrong loop edge under the Cauchy kernel moves the graph far less than a plain one.
TEST(PoseGraph, RobustKernelBoundsAWrongClosure) {
  auto run = [](double robust_scale) {
    PoseGraph graph;
    for (int k = 0; k <= 20; ++k) graph.addNode({static_cast<double>(k), 0.0, 0.0});
    graph.addPrior(0, {0, 0, 0}, Info(1e-3, 1e-4));
    for (int k = 1; k <= 20; ++k) graph.addEdge({k - 1, k, {1.0, 0.0, 0.0}, Info(0.05, 0.01), 0.0});
    graph.addEdge({0, 20, {18.0, 1.0, 0.0}, Info(0.05, 0.01), robust_scale});  // 2.2 m wrong
    graph.optimize({});
    return (graph.pose(20).translation() - Eigen::Vector2d(20, 0)).norm();
  };
  const double plain = run(0.0), robust = run(3.0);
  EXPECT_GT(plain, 1.0);
  EXPECT_LT(robust, 0.5 * plain);
}

// A flat wall 4 m ahead, seen by a 180-beam scan, rendered from a view 1 m closer: the rays that
// hit lie on the wall (x = 3 m in the view frame) within 1 mm, with normals facing the view.
TEST(LoopClosure, RenderedCloudsLieOnTheSurface) {
  LaserScan scan;
  scan.geometry.beam_count = 181;
  scan.geometry.angle_min_rad = -M_PI / 4;
  scan.geometry.angle_increment_rad = (M_PI / 2) / 180;
  for (int i = 0; i < 181; ++i) scan.ranges_m.push_back(static_cast<float>(4.0 / std::cos(scan.geometry.angleOf(i))));
  const ScanCloud cloud = MakeScanCloud(scan, 30.0);
  EXPECT_GT(cloud.points_sensor.size(), 170u);
  const Pose2 T_map_sensor{2.0, 1.0, 0.3};
  const Pose2 T_map_view = T_map_sensor * Pose2{1.0, 0.0, 0.0};
  const VirtualScan model = RenderClouds({{&cloud, T_map_sensor}}, T_map_view, 720, 30.0);
  int hits = 0;
  for (const RayHit& h : model.hits) {
    if (!h.hit) continue;
    ++hits;
    const Eigen::Vector2d p_view = T_map_view.inverse() * h.point_map;
    EXPECT_NEAR(p_view.x(), 3.0, 1e-3);
    const Eigen::Vector2d n_view = T_map_view.inverse().rotation() * h.normal_map;
    EXPECT_LT(n_view.x(), -0.99);
  }
  EXPECT_GT(hits, 100);
}

// The refinement's settings are checked like every other section's, and a run without loop
// closure (no graph) has nothing to refine.
TEST(Refinement, BadSettingsAreNamedAndNoGraphMeansNoRefinement) {
  RefinementConfig config;
  EXPECT_TRUE(config.validate().empty());
  config.max_pairs_per_node = 0;
  EXPECT_NE(config.validate().find("max_pairs_per_node"), std::string::npos);
  config = RefinementConfig{};
  config.radius_m = -1.0;
  EXPECT_NE(config.validate().find("radius_m"), std::string::npos);
  config = RefinementConfig{};
  config.max_points = 5;
  EXPECT_NE(config.validate().find("max_points"), std::string::npos);

  SlamConfig slam_config;
  slam_config.refinement.max_rms_m = 0.0;
  EXPECT_EQ(slam_config.validate().rfind("refinement: ", 0), 0u);
  slam_config = SlamConfig{};
  slam_config.loop_closure.enabled = false;
  SequentialSlam slam(slam_config);
  slam.addRobot(Pose2{});
  const RefinementResult result = slam.refine();
  EXPECT_EQ(result.pairs_tried, 0);
  EXPECT_FALSE(result.solved);
}

// A 180-beam scan of a wall across its view at distance x_m (ranges x / cos(bearing), none
// beyond 30 m), and its end points.
LaserScan WallScan(double x_m) {
  LaserScan scan;
  for (int i = 0; i < scan.geometry.beam_count; ++i) {
    const double c = std::cos(scan.geometry.angleOf(i));
    scan.ranges_m.push_back(c > x_m / 30.0 ? static_cast<float>(x_m / c) : std::numeric_limits<float>::infinity());
  }
  return scan;
}

// The free-space check of a loop match: scan b sees a wall 5 m ahead. The same wall seen from
// the same pose conflicts nowhere; a wall 2 m nearer sits inside the space b saw free (every
// point it can judge conflicts); a wall 3 m farther is hidden behind b's wall (b judges none of
// it); and b's wall seen from a pose 2 m back, in a's own frame at 7 m, agrees again.
TEST(LoopClosure, FreeSpaceConflictsTellAWallInsideObservedFreeSpace) {
  const LaserScan b = WallScan(5.0);
  const Pose2 T_map_b{1.0, 2.0, 0.3};
  auto conflicts = [&](double wall_m, const Pose2& T_b_a) {
    FreeSpaceConflicts counts;
    CountFreeSpaceConflicts(ScanToPoints(WallScan(wall_m), 30.0), T_map_b * T_b_a, b, T_map_b, 0.3, &counts);
    return counts;
  };
  const FreeSpaceConflicts same = conflicts(5.0, {});
  EXPECT_GT(same.informed, 100);
  EXPECT_EQ(same.conflicting, 0);
  const FreeSpaceConflicts nearer = conflicts(3.0, {});
  EXPECT_GT(nearer.informed, 100);
  EXPECT_DOUBLE_EQ(nearer.ratio(), 1.0);
  const FreeSpaceConflicts hidden = conflicts(8.0, {});
  EXPECT_EQ(hidden.informed, 0);
  EXPECT_DOUBLE_EQ(hidden.ratio(), 0.0);
  const FreeSpaceConflicts moved = conflicts(7.0, {-2.0, 0.0, 0.0});
  EXPECT_GT(moved.informed, 100);
  EXPECT_LT(moved.ratio(), 0.01);
}

// The loop closure's new settings are checked with the others.
TEST(LoopClosure, FreeSpaceCandidateAndRetrySettingsAreValidated) {
  LoopClosureConfig config;
  EXPECT_TRUE(config.validate().empty());
  config.max_free_space_conflict_ratio = -0.1;
  EXPECT_NE(config.validate().find("max_free_space_conflict_ratio"), std::string::npos);
  config = LoopClosureConfig{};
  config.wide_candidates = 0;
  EXPECT_NE(config.validate().find("wide_candidates"), std::string::npos);
  config = LoopClosureConfig{};
  config.retry_min_correction_m = -1.0;
  EXPECT_NE(config.validate().find("retry_min_correction_m"), std::string::npos);
  config = LoopClosureConfig{};
  config.retry_spacing_m = 0.0;  // would retry every moved node
  EXPECT_NE(config.validate().find("retry_spacing_m"), std::string::npos);
  config.retry_spacing_m = std::nan("");
  EXPECT_NE(config.validate().find("retry_spacing_m"), std::string::npos);
}

}  // namespace
}  // namespace tsdslam::slam
