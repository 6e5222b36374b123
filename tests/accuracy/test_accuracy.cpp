// Accuracy on real laser logs (../shared/datasets): the default settings, scored with the
// relations metric of the datasets' README. These figures are the project's regression guard.
#include <gtest/gtest.h>

#include <string>

#include "tsdslam/common/carmen_log.hpp"
#include "tsdslam/common/evaluation.hpp"
#include "tsdslam/slam/sequential_slam.hpp"

namespace tsdslam {
namespace {

struct LogRun {
  common::RelationErrors errors;
  int failed = 0;
};

LogRun RunLog(const std::string& name, bool use_odometry) {
  const std::string dir = TSDSLAM_DATASETS_DIR;
  const common::CarmenLog log = common::ReadCarmenLog(dir + "/" + name + ".clf");
  slam::SlamConfig config;
  config.localizer.use_odometry = use_odometry;
  slam::SequentialSlam slam_system(config);
  const int robot = slam_system.addRobot(log.scans.front().T_odom_sensor.value_or(slam::Pose2{}));
  common::Trajectory trajectory;
  LogRun run;
  for (const auto& scan : log.scans) {
    const auto result = slam_system.process(robot, scan);
    if (!result.localize.seeded && !result.localize.registration.accepted) ++run.failed;
    trajectory.push_back({scan.stamp_s, result.localize.T_map_sensor});
  }
  run.errors = common::EvaluateRelations(trajectory, common::ReadRelations(dir + "/" + name + ".rel"));
  return run;
}

TEST(Accuracy, IntelWithOdometry) {
  const LogRun run = RunLog("intel", true);
  RecordProperty("translation_mean_m", std::to_string(run.errors.translation_mean_m));
  EXPECT_EQ(run.errors.relations_matched, run.errors.relations_total);
  EXPECT_LT(run.errors.translation_mean_m, 0.10);
  EXPECT_LT(run.errors.rotation_mean_deg, 1.0);
}

}  // namespace
}  // namespace tsdslam
