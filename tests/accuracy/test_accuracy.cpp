// Accuracy on real laser logs (../shared/datasets): the default settings, scored with the
// relations metric of the datasets' README. These figures are the project's regression guard.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "tsdslam/common/carmen_log.hpp"
#include "tsdslam/common/evaluation.hpp"
#include "tsdslam/common/trajectory_io.hpp"
#include "tsdslam/slam/sequential_slam.hpp"

namespace tsdslam {
namespace {

struct LogRun {
  common::RelationErrors errors;
  common::RelationErrors errors_unrefined;  // before the final refinement
  slam::RefinementResult refinement;
  int failed = 0;
  slam::SequentialSlamStats stats;
  common::Trajectory trajectory;        // the final poses, one per scan
  std::vector<slam::LaserScan> scans;   // as they were fed
};

/// Runs the default settings (loop closure on) over a log whose whole frame (the odometry and
/// so the start pose) is moved by T_shift, which leaves every relation unchanged.
/// With `reversed` the scans run last to first with mirrored stamps (deploy/reversed.sh): the
/// robot drives backwards, its laser looking where it came from.
LogRun RunLog(const std::string& name, const slam::Pose2& T_shift = {}, bool loop_closure = true,
              const slam::LoopClosureConfig& loop_config = {}, size_t stride = 1, bool reversed = false) {
  const std::string dir = TSDSLAM_DATASETS_DIR;
  common::CarmenLog log = common::ReadCarmenLog(dir + "/" + name + ".clf");
  if (stride > 1) {  // every stride-th scan: larger motion between scans
    std::vector<slam::LaserScan> kept;
    for (size_t k = 0; k < log.scans.size(); k += stride) kept.push_back(log.scans[k]);
    log.scans = std::move(kept);
  }
  std::vector<common::Relation> relations = common::ReadRelations(dir + "/" + name + ".rel");
  if (reversed) {
    const double mirror_s = log.scans.front().stamp_s + log.scans.back().stamp_s;
    std::reverse(log.scans.begin(), log.scans.end());
    for (auto& scan : log.scans) scan.stamp_s = mirror_s - scan.stamp_s;
    for (auto& relation : relations) {
      relation.stamp1_s = mirror_s - relation.stamp1_s;
      relation.stamp2_s = mirror_s - relation.stamp2_s;
    }
  }
  for (auto& scan : log.scans) {
    if (scan.T_odom_sensor) scan.T_odom_sensor = T_shift * *scan.T_odom_sensor;
  }
  slam::SlamConfig config;
  config.loop_closure = loop_config;
  config.loop_closure.enabled = loop_closure;
  slam::SequentialSlam slam_system(config);
  const int robot = slam_system.addRobot(log.scans.front().T_odom_sensor.value_or(slam::Pose2{}));
  common::Trajectory trajectory;
  std::vector<slam::ProcessResult> results;
  LogRun run;
  for (const auto& scan : log.scans) {
    results.push_back(slam_system.process(robot, scan));
    const auto& result = results.back();
    if (!result.localize.seeded && !result.localize.registration.accepted) ++run.failed;
    trajectory.push_back({scan.stamp_s, result.localize.T_map_sensor});
  }
  run.stats = slam_system.stats();  // before the final rebuild
  for (size_t k = 0; k < results.size(); ++k) trajectory[k].pose = slam_system.correctedPose(results[k]);
  run.errors_unrefined = common::EvaluateRelations(trajectory, relations);
  run.refinement = slam_system.refine();
  slam_system.finish();
  for (size_t k = 0; k < results.size(); ++k) trajectory[k].pose = slam_system.correctedPose(results[k]);
  run.errors = common::EvaluateRelations(trajectory, relations);
  run.trajectory = std::move(trajectory);
  run.scans = std::move(log.scans);
  return run;
}

// The frames of the shifted-frame tests (deploy/shifted-frames.sh uses the same among its twelve).
const slam::Pose2 kShifts[] = {{0.003, -0.002, 0.002}, {-0.004, 0.005, -0.004}};

// Measured: 0.0451 m, 0.57 deg (0.0462 m before the final refinement); 278 loops closed, 21 map
// rebuilds during the run (corrections that move the map around the robot rigidly move the
// grid's frame instead); 4,884 refinement matches.
TEST(Accuracy, Intel) {
  const LogRun run = RunLog("intel");
  RecordProperty("translation_mean_m", std::to_string(run.errors.translation_mean_m));
  RecordProperty("unrefined_translation_mean_m", std::to_string(run.errors_unrefined.translation_mean_m));
  RecordProperty("map_rebuilds", std::to_string(run.stats.map_rebuilds));
  EXPECT_EQ(run.errors.relations_matched, run.errors.relations_total);
  EXPECT_LT(run.errors.translation_mean_m, 0.05);
  EXPECT_LT(run.errors.rotation_mean_deg, 0.7);
  EXPECT_GE(run.stats.loops_closed, 150);
  EXPECT_LE(run.stats.map_rebuilds, 30);
  EXPECT_GE(run.refinement.pairs_matched, 3000);
  EXPECT_LT(run.errors.translation_mean_m, run.errors_unrefined.translation_mean_m);

  // The relations come from the reference (the published corrected poses), which the scans do
  // not quite agree with: registered against the scan before it at the reference's poses, a scan
  // moves 0.0296 m on average (aces 0.0493 m), about the consecutive relations' error (0.0285 m).
  // At the poses tsdslam puts them the scans agree better (0.0119 m): the reference carries much
  // of that error. `build/bin/tsdslam-eval T.tum --scans ../shared/datasets/intel.clf`
  const common::Trajectory reference = common::ReadTum(std::string(TSDSLAM_DATASETS_DIR) + "/intel.ref.tum");
  const common::ScanConsistency of_reference = common::EvaluateScanConsistency(run.scans, reference);
  const common::ScanConsistency of_run = common::EvaluateScanConsistency(run.scans, run.trajectory);
  RecordProperty("scan_consistency_reference_m", std::to_string(of_reference.mean_m));
  RecordProperty("scan_consistency_run_m", std::to_string(of_run.mean_m));
  EXPECT_GE(of_reference.registered, 900);
  EXPECT_GE(of_run.registered, 900);
  EXPECT_GT(of_reference.mean_m, 0.02);
  EXPECT_LT(of_reference.mean_m, 0.04);
  EXPECT_LT(of_run.mean_m, 0.6 * of_reference.mean_m);
  // A trajectory with every other pose moved 0.1 m sideways: its scans move back by about that.
  common::Trajectory jittered = reference;
  for (size_t k = 1; k < jittered.size(); k += 2) jittered[k].pose = jittered[k].pose * slam::Pose2{0.0, 0.1, 0.0};
  EXPECT_GT(common::EvaluateScanConsistency(run.scans, jittered).mean_m, 0.08);
}

// ACES: long corridors seen end-on, a 150 m first loop. Measured: 0.0598 m, 0.54 deg (0.0720 m,
// 0.72 deg before the final refinement, which brings its revisit relations from 0.064 m to
// 0.048 m), 35 loops closed (1.60 m without loop closure: most of its relations are revisits).
TEST(Accuracy, Aces) {
  const LogRun run = RunLog("aces");
  RecordProperty("translation_mean_m", std::to_string(run.errors.translation_mean_m));
  RecordProperty("unrefined_translation_mean_m", std::to_string(run.errors_unrefined.translation_mean_m));
  EXPECT_EQ(run.errors.relations_matched, run.errors.relations_total);
  EXPECT_LT(run.errors.translation_mean_m, 0.065);
  EXPECT_LT(run.errors.rotation_mean_deg, 0.7);
  EXPECT_GE(run.stats.loops_closed, 10);
  EXPECT_LT(run.errors.translation_mean_m, run.errors_unrefined.translation_mean_m - 0.005);
}

// Tracking alone (tsdslam-offline --no-loop-closure, the server's settings). Measured: 0.0619 m,
// 0.61 deg, no failed registration.
TEST(Accuracy, IntelTrackingOnly) {
  const LogRun run = RunLog("intel", {}, false);
  RecordProperty("translation_mean_m", std::to_string(run.errors.translation_mean_m));
  EXPECT_EQ(run.errors.relations_matched, run.errors.relations_total);
  EXPECT_LT(run.errors.translation_mean_m, 0.075);
  EXPECT_LT(run.errors.rotation_mean_deg, 0.7);
  EXPECT_LE(run.failed, 2);
}

// The same log with its frame moved by a few millimetres and a fraction of a degree must score
// about the same: the result must not hinge on where the map's cells happen to fall.
// Measured: 0.0460 m and 0.0461 m (base 0.0451 m).
TEST(Accuracy, IntelShiftedFrameScoresTheSame) {
  const LogRun base = RunLog("intel");
  for (const slam::Pose2& shift : kShifts) {
    const LogRun run = RunLog("intel", shift);
    RecordProperty("shifted_translation_mean_m", std::to_string(run.errors.translation_mean_m));
    EXPECT_EQ(run.errors.relations_matched, run.errors.relations_total);
    EXPECT_LT(run.errors.translation_mean_m, 0.05);
    EXPECT_NEAR(run.errors.translation_mean_m, base.errors.translation_mean_m, 0.01);
    EXPECT_LT(run.errors.rotation_mean_deg, 0.7);
  }
}

// Measured: 0.0591 m and 0.0602 m (base 0.0598 m; before the final refinement 0.0690 m and
// 0.0651 m, base 0.0720 m).
TEST(Accuracy, AcesShiftedFrameScoresTheSame) {
  const LogRun base = RunLog("aces");
  for (const slam::Pose2& shift : kShifts) {
    const LogRun run = RunLog("aces", shift);
    RecordProperty("shifted_translation_mean_m", std::to_string(run.errors.translation_mean_m));
    EXPECT_LT(run.errors.translation_mean_m, 0.065);
    EXPECT_NEAR(run.errors.translation_mean_m, base.errors.translation_mean_m, 0.01);
    EXPECT_LT(run.errors.rotation_mean_deg, 0.7);
  }
}

// ACES with every second scan (about 2 m between scans): tracking comes back to the start of the
// first loop with more drift than the closure window's cap of 3 m and fails to register there;
// a robot that failed to register twice since its last closure searches up to 4.5 m
// (loop_closure.lost_max_window_translation_m). Measured: 0.1039 m over the relations whose
// scans are kept, 0.58 m without the wider search.
TEST(Accuracy, AcesEverySecondScanClosesItsFirstLoop) {
  const LogRun run = RunLog("aces", {}, true, {}, 2);
  slam::LoopClosureConfig narrow;
  narrow.lost_max_window_translation_m = 0.0;
  const LogRun without = RunLog("aces", {}, true, narrow, 2);
  RecordProperty("translation_mean_m", std::to_string(run.errors.translation_mean_m));
  RecordProperty("without_wider_search_m", std::to_string(without.errors.translation_mean_m));
  EXPECT_GT(run.errors.relations_matched, 500);
  EXPECT_LT(run.errors.translation_mean_m, 0.15);
  EXPECT_GT(without.errors.translation_mean_m, 0.3);
}

// A robot driving backwards: its laser looks where it came from, so each scan sees what the
// map saw from nearer, and new ground comes into view only as the robot turns. Measured: intel
// 0.1087 m (forwards 0.0451 m; its corridors come out bowed), aces 0.0752 m (forwards 0.0598 m).
// A known gap (README), guarded here against getting worse.
TEST(Accuracy, LogsDrivenBackwards) {
  const LogRun intel = RunLog("intel", {}, true, {}, 1, true);
  const LogRun aces = RunLog("aces", {}, true, {}, 1, true);
  RecordProperty("intel_translation_mean_m", std::to_string(intel.errors.translation_mean_m));
  RecordProperty("aces_translation_mean_m", std::to_string(aces.errors.translation_mean_m));
  EXPECT_EQ(intel.errors.relations_matched, intel.errors.relations_total);
  EXPECT_EQ(aces.errors.relations_matched, aces.errors.relations_total);
  EXPECT_LT(intel.errors.translation_mean_m, 0.14);
  EXPECT_LT(aces.errors.translation_mean_m, 0.10);
  EXPECT_LT(intel.errors.rotation_mean_deg, 1.0);
  EXPECT_LT(aces.errors.rotation_mean_deg, 1.0);
}

// Two robots mapping one building at once (deploy/two-robots.sh does the same from the shell):
// the first half of intel's scans is robot A, the second half robot B, moved back in time so
// that both drive at once and starting at its reference pose; one shared map, scored together,
// relations between the two robots included. Measured: 0.0737 m (0.0818 m before the final
// refinement; one robot: 0.0451 m; the script, whose logs pass through text at 6 decimals,
// 0.0731 m / 0.0789 m, and 0.0855 m tracking alone). Not yet as good as one robot: a known
// gap, guarded here against getting worse.
TEST(Accuracy, IntelAsTwoRobotsAtOnce) {
  const std::string dir = TSDSLAM_DATASETS_DIR;
  const common::CarmenLog log = common::ReadCarmenLog(dir + "/intel.clf");
  const common::Trajectory reference = common::ReadTum(dir + "/intel.ref.tum");
  ASSERT_EQ(reference.size(), log.scans.size());
  const size_t half = log.scans.size() / 2;
  const double shift_s = log.scans[half].stamp_s - log.scans.front().stamp_s;
  // B's odometry frame moved so that its first pose is its reference pose.
  const slam::Pose2 T_map_odom_b = reference[half].pose * log.scans[half].T_odom_sensor.value().inverse();
  std::vector<slam::LaserScan> b(log.scans.begin() + static_cast<std::ptrdiff_t>(half), log.scans.end());
  for (auto& scan : b) {
    scan.T_odom_sensor = T_map_odom_b * *scan.T_odom_sensor;
    scan.stamp_s -= shift_s;
  }
  slam::SequentialSlam slam_system(slam::SlamConfig{});
  const int robot_a = slam_system.addRobot(*log.scans.front().T_odom_sensor);
  const int robot_b = slam_system.addRobot(*b.front().T_odom_sensor);
  std::vector<slam::ProcessResult> results_a, results_b;
  size_t ia = 0, ib = 0;
  while (ia < half || ib < b.size()) {
    if (ib >= b.size() || (ia < half && log.scans[ia].stamp_s <= b[ib].stamp_s)) {
      results_a.push_back(slam_system.process(robot_a, log.scans[ia++]));
    } else {
      results_b.push_back(slam_system.process(robot_b, b[ib++]));
    }
  }
  auto both = [&]() {
    common::Trajectory trajectory;
    for (size_t k = 0; k < half; ++k) trajectory.push_back({log.scans[k].stamp_s, slam_system.correctedPose(results_a[k])});
    for (size_t k = 0; k < b.size(); ++k) trajectory.push_back({b[k].stamp_s + shift_s, slam_system.correctedPose(results_b[k])});
    return trajectory;
  };
  const std::vector<common::Relation> relations = common::ReadRelations(dir + "/intel.rel");
  const common::RelationErrors unrefined = common::EvaluateRelations(both(), relations);
  slam_system.refine();
  const common::RelationErrors errors = common::EvaluateRelations(both(), relations);
  RecordProperty("translation_mean_m", std::to_string(errors.translation_mean_m));
  RecordProperty("unrefined_translation_mean_m", std::to_string(unrefined.translation_mean_m));
  EXPECT_EQ(errors.relations_matched, errors.relations_total);
  EXPECT_LT(errors.translation_mean_m, 0.1);
  EXPECT_LT(errors.rotation_mean_deg, 0.8);
  EXPECT_LT(errors.translation_mean_m, unrefined.translation_mean_m);
}

}  // namespace
}  // namespace tsdslam
