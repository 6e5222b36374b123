// Faults: the server killed with SIGKILL mid-run and restarted with --resume continues the map and
// the poses, losing at most about one snapshot interval; corrupt and truncated snapshots are
// refused. A robot process restarted mid-run, and pauses of minutes in a robot's stamps, start
// new runs of its scan stream instead of locking it out.

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "tsdslam/test/datasets.hpp"
#include "tsdslam/io/evaluation.hpp"
#include "tsdslam/io/map_io.hpp"
#include "tsdslam/slam/occupancy.hpp"
#include "tsdslam/io/trajectory_io.hpp"

namespace tsdslam {
namespace {

using test::DatasetsDir;

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Reliability, ServerKilledAndResumedContinuesMapAndPoses) {
  const std::string out = ::testing::TempDir() + "/tsdslam-crash-" + std::to_string(getpid());
  std::filesystem::remove_all(out);
  const std::string command = std::string(TSDSLAM_SOURCE_DIR) + "/tests/reliability/crash_resume.sh " +
                              TSDSLAM_BIN_DIR + " " + TSDSLAM_SOURCE_DIR + " " + out + " > " + out +
                              ".log 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadText(out + ".log");

  // Resumed: the server restored the map and the robot.
  const std::string log2 = ReadText(out + "/server2.log");
  EXPECT_NE(log2.find("restored a snapshot"), std::string::npos) << log2;

  // The server's trajectory runs across the crash; the hole is the downtime plus at most one
  // snapshot interval (2 s) of lost work.
  const io::Trajectory server = io::ReadTum(out + "/r1.tum");
  ASSERT_GT(server.size(), 500u);
  double largest_gap_s = 0.0;
  for (size_t i = 1; i < server.size(); ++i) {
    largest_gap_s = std::max(largest_gap_s, server[i].stamp_s - server[i - 1].stamp_s);
  }
  EXPECT_LT(largest_gap_s, 2.0 + 2.5) << "work lost beyond one snapshot interval";
  EXPECT_GT(server.back().stamp_s, 35.0);  // poses continued to the end of the run

  // Poses stayed accurate after the restart.
  const io::Trajectory truth = io::ReadTum(out + "/r1.gt.tum");
  const io::AteResult ate = io::AbsoluteTrajectoryError(server, truth, false, 0.01);
  EXPECT_GT(ate.matched, 500);
  EXPECT_LE(ate.rmse_m, 0.05);

  // Corrupt and truncated snapshots are refused with a clear message (exit code 3).
  const std::string statuses = ReadText(out + "/corrupt.status");
  EXPECT_NE(statuses.find("corrupt_exit=3"), std::string::npos) << statuses;
  EXPECT_NE(statuses.find("truncated_exit=3"), std::string::npos) << statuses;
  EXPECT_NE(ReadText(out + "/corrupt.log").find("checksum"), std::string::npos);
  EXPECT_NE(ReadText(out + "/truncated.log").find("truncated"), std::string::npos);
}

TEST(Reliability, ASilentRobotIsReportedLostAndRecoversWhenItReturns) {
  const std::string out = ::testing::TempDir() + "/tsdslam-silent-" + std::to_string(getpid());
  std::filesystem::remove_all(out);
  const std::string command = std::string(TSDSLAM_SOURCE_DIR) + "/tests/reliability/silent_robot.sh " +
                              TSDSLAM_BIN_DIR + " " + TSDSLAM_SOURCE_DIR + " " + out + " > " + out +
                              ".log 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadText(out + ".log");
  const std::string log = ReadText(out + "/server.log");
  EXPECT_NE(log.find("robot 'r1' silent for"), std::string::npos) << log;
  EXPECT_NE(log.find("reported lost"), std::string::npos) << log;
  EXPECT_NE(log.find("robot 'r1' back after"), std::string::npos) << log;
  const io::Trajectory server = io::ReadTum(out + "/r1.tum");
  const io::Trajectory truth = io::ReadTum(out + "/r1.gt.tum");
  int after = 0;
  for (const auto& p : server) after += p.stamp_s > 25.5 ? 1 : 0;
  EXPECT_GT(after, 250);  // 14.5 s at 20 Hz after the blackout
  const io::AteResult ate = io::AbsoluteTrajectoryError(server, truth, false, 0.01);
  EXPECT_GT(ate.matched, 550);
  EXPECT_LE(ate.rmse_m, 0.05);
}

// The "registration failures" count of `robot` in tsdslam-server's closing summary, -1 if absent.
int RegistrationFailures(const std::string& server_log, const std::string& robot) {
  std::istringstream lines(server_log);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(robot + ": ", 0) != 0) continue;
    const size_t end = line.rfind(" registration failures");
    if (end == std::string::npos) continue;
    const size_t begin = line.rfind(' ', end - 1);
    return std::stoi(line.substr(begin + 1, end - begin - 1));
  }
  return -1;
}

// With the default settings: the registration guard suspends r2 while its LIDAR sees the floor
// and reports it lost (its scans count as registration failures), and r2 resumes after the
// fault (15 s to 35 s).
TEST(Reliability, ATiltedLidarOnOneRobotLeavesTheOthersAndTheMapIntact) {
  const std::string base = ::testing::TempDir() + "/tsdslam-tilt-" + std::to_string(getpid());
  std::filesystem::remove_all(base);
  const std::string run = std::string(TSDSLAM_SOURCE_DIR) + "/deploy/run-sim.sh --scenario " +
                          TSDSLAM_SOURCE_DIR + "/deploy/worlds/";
  const std::string env = std::string("TSDSLAM_BIN_DIR=") + TSDSLAM_BIN_DIR + " ";
  // The fault-free run and the run with r2's LIDAR pitched down, side by side.
  const std::string command = "(" + env + run + "demo-office.yaml --out " + base + "/clean > " + base +
                              "-clean.log 2>&1 & " + env + run + "demo-office-tilt.yaml --out " + base +
                              "/tilt > " + base + "-tilt.log 2>&1; wait)";
  std::filesystem::create_directories(base);
  ASSERT_EQ(std::system(command.c_str()), 0);
  for (const std::string robot : {"r1", "r3"}) {
    const auto estimate = io::ReadTum(base + "/tilt/" + robot + ".tum");
    const auto truth = io::ReadTum(base + "/tilt/" + robot + ".gt.tum");
    const io::AteResult ate = io::AbsoluteTrajectoryError(estimate, truth, false, 0.001);
    EXPECT_GT(ate.matched, 1000) << robot;
    EXPECT_LE(ate.rmse_m, 0.05) << robot;
  }
  const int clean = slam::CountOccupied(io::ReadMapServer(base + "/clean/map.yaml"));
  const int tilt = slam::CountOccupied(io::ReadMapServer(base + "/tilt/map.yaml"));
  ASSERT_GT(clean, 1000);
  EXPECT_LE(std::abs(tilt - clean), 0.02 * clean) << "occupied cells: " << tilt << " vs " << clean;

  // The guard caught r2 (about 200 of its 400 scans in the fault see the floor) and nobody else.
  const std::string tilt_log = ReadText(base + "/tilt/server.log");
  const std::string clean_log = ReadText(base + "/clean/server.log");
  EXPECT_GE(RegistrationFailures(tilt_log, "r2"), 100) << tilt_log;
  EXPECT_LE(RegistrationFailures(tilt_log, "r2"), 300) << tilt_log;
  for (const std::string robot : {"r1", "r3"}) EXPECT_EQ(RegistrationFailures(tilt_log, robot), 0) << tilt_log;
  for (const std::string robot : {"r1", "r2", "r3"}) EXPECT_EQ(RegistrationFailures(clean_log, robot), 0) << clean_log;
  // r2 re-localized after the fault: its poses from 37 s on are accurate again.
  io::Trajectory after;
  for (const auto& p : io::ReadTum(base + "/tilt/r2.tum")) {
    if (p.stamp_s >= 37.0) after.push_back(p);
  }
  const io::AteResult ate = io::AbsoluteTrajectoryError(after, io::ReadTum(base + "/tilt/r2.gt.tum"), false, 0.001);
  EXPECT_GT(ate.matched, 400);
  EXPECT_LE(ate.rmse_m, 0.05);
}

// Runs tests/reliability/robot_runs.sh in MODE on LOG; returns its output directory.
std::string RunRobotRuns(const std::string& name, const std::string& log, const std::string& mode) {
  const std::string out = ::testing::TempDir() + "/tsdslam-" + name + "-" + std::to_string(getpid());
  std::filesystem::remove_all(out);
  const std::string command = std::string(TSDSLAM_SOURCE_DIR) + "/tests/reliability/robot_runs.sh " + TSDSLAM_BIN_DIR +
                              " " + TSDSLAM_SOURCE_DIR + " " + out + " " + log + " " + mode + " > " + out + ".log 2>&1";
  const int status = std::system(command.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadText(out + ".log");
  return out;
}

// "N scans sent, M poses received" from a tsdslam-robot log; {-1, -1} when absent.
std::pair<int, int> SentAndReceived(const std::string& robot_log) {
  const size_t at = robot_log.find(" scans sent, ");
  if (at == std::string::npos) return {-1, -1};
  const size_t begin = robot_log.rfind(' ', at - 1) + 1;
  const int sent = std::stoi(robot_log.substr(begin, at - begin));
  const int received = std::stoi(robot_log.substr(at + 13));
  return {sent, received};
}

// A trajectory of intel, scored against its relations, as intel replayed in one piece through
// one robot scores (0.0415 m mean relation error: robot_runs.sh ... plain).
void ExpectScoresAsInOnePiece(const char* label, const io::Trajectory& trajectory) {
  const io::RelationErrors errors = io::EvaluateRelations(trajectory, io::ReadRelations(DatasetsDir() + "/intel.rel"));
  std::printf("%s: %d of %d relations, %.4f m, %.3f deg mean error\n", label, errors.relations_matched,
              errors.relations_total, errors.translation_mean_m, errors.rotation_mean_deg);
  EXPECT_GT(errors.relations_matched, 0.9 * errors.relations_total) << label;
  EXPECT_LE(errors.translation_mean_m, 0.06) << label;
}

// A robot process restarted mid-run (same name: a new DDS writer, its sequence from 0 again)
// starts a new run, re-joins the map from its last pose and gets its poses.
TEST(Reliability, ARestartedRobotProcessGetsPosesForItsSecondRun) {
  TSDSLAM_NEEDS_DATASETS("intel.clf", "intel.rel");
  const std::string log = DatasetsDir() + "/intel.clf";
  const std::string out = RunRobotRuns("restart", log, "restart");
  EXPECT_EQ(ReadText(out + "/status"), "");
  const auto [sent1, received1] = SentAndReceived(ReadText(out + "/run1.log"));
  EXPECT_EQ(sent1, 150);
  EXPECT_EQ(received1, 150);
  const auto [sent2, received2] = SentAndReceived(ReadText(out + "/run2.log"));
  EXPECT_EQ(sent2, 760) << ReadText(out + "/run2.log");
  EXPECT_GE(received2, 0.95 * sent2) << ReadText(out + "/server.log");
  const std::string server_log = ReadText(out + "/server.log");
  EXPECT_NE(server_log.find("run 2 of its scans begins (new writer"), std::string::npos) << server_log;
  EXPECT_EQ(server_log.find("replayed-sequence"), std::string::npos) << server_log;
  // The server's trajectory runs on across the restart, and scores as the log in one piece does.
  const io::Trajectory server = io::ReadTum(out + "/server/r1.tum");
  EXPECT_GE(server.size(), 150u + 0.95 * 760);
  ExpectScoresAsInOnePiece("restart", server);
}

// Pauses of 60 - 180 s in a log's stamps (deploy/insert-gaps.sh) start new runs: the robot gets
// a pose for every scan, and re-joins the map after each pause.
TEST(Reliability, PausesOfMinutesInTheStampsNeverLockTheRobotOut) {
  TSDSLAM_NEEDS_DATASETS("intel.clf", "intel.rel");
  const std::string log = DatasetsDir() + "/intel.clf";
  const std::string out = RunRobotRuns("gaps", log, "gaps");
  EXPECT_EQ(ReadText(out + "/status"), "");
  const auto [sent, received] = SentAndReceived(ReadText(out + "/run1.log"));
  EXPECT_EQ(sent, 910);
  EXPECT_EQ(received, sent) << ReadText(out + "/server.log");
  const std::string server_log = ReadText(out + "/server.log");
  EXPECT_NE(server_log.find("run 5 of its scans begins (stamp gap"), std::string::npos) << server_log;
  EXPECT_EQ(server_log.find("rejected"), std::string::npos) << server_log;
  // Scored in the log's own stamps (the pauses taken out again), as the log in one piece scores.
  const std::string undo = std::string(TSDSLAM_SOURCE_DIR) + "/deploy/insert-gaps.sh --undo " + out + "/gapped.clf.gaps " +
                           out + "/server/r1.tum " + out + "/r1.restored.tum";
  ASSERT_EQ(std::system(undo.c_str()), 0);
  const io::Trajectory server = io::ReadTum(out + "/r1.restored.tum");
  EXPECT_EQ(server.size(), 910u);
  ExpectScoresAsInOnePiece("gaps", server);
}

// A simulated robot's process restarted mid-run (same name, the scenario's clock going on): the
// new process re-joins the map from the robot's last pose, gets poses for its scans and the
// robot's trajectory stays accurate across the restart.
void ExpectAccurateAcrossTheRestart(const std::string& mode) {
  const std::string out = RunRobotRuns(mode, std::string(TSDSLAM_SOURCE_DIR) + "/deploy/worlds/demo-office.yaml", mode);
  EXPECT_EQ(ReadText(out + "/status"), "");
  const auto [sent2, received2] = SentAndReceived(ReadText(out + "/run2.log"));
  EXPECT_GT(sent2, 300) << ReadText(out + "/run2.log");  // 30 s - 12 s at 20 Hz, less the restart
  EXPECT_GE(received2, 0.95 * sent2) << ReadText(out + "/server.log");
  EXPECT_NE(ReadText(out + "/server.log").find("run 2 of its scans begins (new writer"), std::string::npos);
  const io::Trajectory truth = io::ReadTum(out + "/r1.gt.tum");
  const io::AteResult server = io::AbsoluteTrajectoryError(io::ReadTum(out + "/server/r1.tum"), truth, false, 0.01);
  const io::AteResult received = io::AbsoluteTrajectoryError(io::ReadTum(out + "/run2.tum"), truth, false, 0.01);
  std::printf("%s: ATE %.4f m over %d poses (server), %.4f m over %d poses (second run, received)\n", mode.c_str(),
              server.rmse_m, server.matched, received.rmse_m, received.matched);
  EXPECT_GT(server.matched, 500);
  EXPECT_LE(server.rmse_m, 0.05);
  EXPECT_GE(received.matched, received2 - 2);
  EXPECT_LE(received.rmse_m, 0.05);
}

TEST(Reliability, ARestartedSimulatedRobotStaysAccurateAcrossTheRestart) { ExpectAccurateAcrossTheRestart("sim-restart"); }

// The same with another LIDAR on the robot after the restart (180 beams over 180 deg instead of
// 1081 over 270 deg): its new announce brings the new geometry, and its scans are accepted.
TEST(Reliability, ARobotWhoseLidarChangedBetweenTwoRunsIsAcceptedWithTheNewOne) {
  ExpectAccurateAcrossTheRestart("lidar-change");
}

// The first stamp after `after_s` whose pose came back TRACKING, from tsdslam-robot's printed
// poses ("NAME seq N t STAMP pose X Y THETA state S latency ..."); NaN when none.
double FirstTrackingAfter(const std::string& robot_log, double after_s) {
  std::istringstream lines(robot_log);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream words(line);
    std::string name, seq_word, t_word, pose_word, state_word;
    unsigned seq = 0, state = 0;
    double t = 0.0, x = 0.0, y = 0.0, theta = 0.0;
    if (!(words >> name >> seq_word >> seq >> t_word >> t >> pose_word >> x >> y >> theta >> state_word >> state)) continue;
    if (seq_word != "seq" || state_word != "state") continue;
    if (t > after_s && state == 1) return t;
  }
  return std::nan("");
}

// The server killed and restarted with --resume while three simulated robots keep driving: each
// robot's announce (reliable, transient local) reaches the new server by itself, and every robot
// is tracking again within 10 s, none of them restarted.
TEST(Reliability, AResumedServerPicksUpARunningFleetWithin10Seconds) {
  const std::string out = ::testing::TempDir() + "/tsdslam-fleet-" + std::to_string(getpid());
  std::filesystem::remove_all(out);
  const std::string command = std::string(TSDSLAM_SOURCE_DIR) + "/tests/reliability/crash_resume.sh " + TSDSLAM_BIN_DIR +
                              " " + TSDSLAM_SOURCE_DIR + " " + out + " r1 r2 r3 > " + out + ".log 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadText(out + ".log");
  EXPECT_NE(ReadText(out + "/server2.log").find("restored a snapshot"), std::string::npos);
  const double restart_s = std::stod(ReadText(out + "/restart_s"));
  for (const std::string robot : {"r1", "r2", "r3"}) {
    const double tracking_s = FirstTrackingAfter(ReadText(out + "/" + robot + ".log"), restart_s);
    ASSERT_FALSE(std::isnan(tracking_s)) << robot << " never tracking after the restart";
    EXPECT_LE(tracking_s - restart_s, 10.0) << robot;
    const io::AteResult ate =
        io::AbsoluteTrajectoryError(io::ReadTum(out + "/" + robot + ".tum"), io::ReadTum(out + "/" + robot + ".gt.tum"), false, 0.01);
    std::printf("%s: tracking %.2f s after the restart; ATE %.4f m over %d poses\n", robot.c_str(), tracking_s - restart_s,
                ate.rmse_m, ate.matched);
    EXPECT_GT(ate.matched, 500) << robot;
    EXPECT_LE(ate.rmse_m, 0.05) << robot;
  }
}

// The server killed and restarted WITHOUT --resume (its map and robot table gone) while three
// simulated robots keep driving: each robot's announce, refreshed with its latest tracked pose and
// the odometry at it, places it where it is, so the new map is built in the old map's frame and the
// poses each robot receives stay on its ground truth across the restart (unaligned ATE).
TEST(Reliability, AFreshServerPlacesARunningFleetWhereItIs) {
  const std::string out = ::testing::TempDir() + "/tsdslam-fresh-" + std::to_string(getpid());
  std::filesystem::remove_all(out);
  const std::string command = std::string(TSDSLAM_SOURCE_DIR) + "/tests/reliability/crash_resume.sh " + TSDSLAM_BIN_DIR +
                              " " + TSDSLAM_SOURCE_DIR + " " + out + " --no-resume r1 r2 r3 > " + out + ".log 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << ReadText(out + ".log");
  const std::string log2 = ReadText(out + "/server2.log");
  EXPECT_EQ(log2.find("restored a snapshot"), std::string::npos);
  const double restart_s = std::stod(ReadText(out + "/restart_s"));
  for (const std::string robot : {"r1", "r2", "r3"}) {
    EXPECT_NE(log2.find("robot '" + robot + "' added (announced), start pose"), std::string::npos) << log2;
    const double tracking_s = FirstTrackingAfter(ReadText(out + "/" + robot + ".log"), restart_s);
    ASSERT_FALSE(std::isnan(tracking_s)) << robot << " never tracking after the restart";
    EXPECT_LE(tracking_s - restart_s, 10.0) << robot;
    const io::Trajectory received = io::ReadTum(out + "/" + robot + ".client.tum");
    int after = 0;
    for (const auto& p : received) after += p.stamp_s > restart_s ? 1 : 0;
    const io::AteResult ate = io::AbsoluteTrajectoryError(received, io::ReadTum(out + "/" + robot + ".gt.tum"), false, 0.01);
    std::printf("%s: tracking %.2f s after the fresh restart; received-pose ATE %.4f m over %d poses (%d after)\n",
                robot.c_str(), tracking_s - restart_s, ate.rmse_m, ate.matched, after);
    EXPECT_GT(after, 200) << robot;
    EXPECT_GT(ate.matched, 500) << robot;
    EXPECT_LE(ate.rmse_m, 0.05) << robot;
  }
}

// Three LIDAR models (1081 beams / 270 deg / 30 m / 20 Hz, 180 / 180 deg / 80 m / 10 Hz, 360 /
// 360 deg / 12 m / 15 Hz) map one office together, on three clocks minutes apart (scenario time
// + 600, 900, 180 s; the server never compares a robot's stamps with its own clock or another
// robot's).
TEST(Reliability, AMixedFleetOnClocksMinutesApartMapsOneBuildingTogether) {
  const std::string out = ::testing::TempDir() + "/tsdslam-mixed-" + std::to_string(getpid());
  std::filesystem::remove_all(out);
  const std::string command = std::string("TSDSLAM_BIN_DIR=") + TSDSLAM_BIN_DIR + " " + TSDSLAM_SOURCE_DIR +
                              "/deploy/run-sim.sh --scenario " + TSDSLAM_SOURCE_DIR + "/deploy/worlds/mixed-fleet.yaml --out " +
                              out + " > " + out + ".log 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << ReadText(out + ".log");
  const std::pair<std::string, int> robots[] = {{"r1", 800}, {"r2", 400}, {"r3", 600}};
  for (const auto& [robot, scans] : robots) {
    const io::AteResult ate =
        io::AbsoluteTrajectoryError(io::ReadTum(out + "/" + robot + ".tum"), io::ReadTum(out + "/" + robot + ".gt.tum"), false, 0.001);
    std::printf("%s: ATE %.4f m over %d poses\n", robot.c_str(), ate.rmse_m, ate.matched);
    EXPECT_GE(ate.matched, 0.95 * scans) << robot;
    EXPECT_LE(ate.rmse_m, 0.05) << robot;
  }
  EXPECT_EQ(ReadText(out + "/server.log").find("rejected"), std::string::npos) << ReadText(out + "/server.log");
}

}  // namespace
}  // namespace tsdslam
