// The jammed-link harness: one simulated robot (1081 beams, 40 Hz, 40 s) against
// tsdslam-server over an emulated radio link of 256 kbit/s with 10 % frame loss per direction
// (deploy/jammed/run-link.sh: two network namespaces, veth, tbf, nftables), compared with the same
// run on loopback without limits. Needs root and network namespaces; skips with the script's
// "skipping: ..." message (its exit code 77) where they are missing. Takes about 2 x 50 s.

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace {

const std::string kRepo = TSDSLAM_SOURCE_DIR;
const std::string kBin = TSDSLAM_BIN_DIR;

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A number from result.json ({"key": 1.5, ...}, flat); nullopt when absent or null.
std::optional<double> JsonNumber(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": *(-?[0-9.eE+-]+)"))) return std::nullopt;
  return std::stod(m[1]);
}

struct LinkRun {
  int exit_code = -1;
  std::string dir;
  std::string stderr_text;  // run-link.sh's messages (the "skipping: ..." reason on 77)
  std::string json;
};

// `extra`: more run-link.sh arguments (and part of the output directory's name).
LinkRun RunLink(const std::string& rate, int loss, bool constrained = false, const std::string& extra = "") {
  LinkRun run;
  run.dir = ::testing::TempDir() + "/tsdslam-jammed-" + std::to_string(getpid()) + "-" +
            (rate == "none" ? std::string("reference") : rate + "-" + std::to_string(loss)) +
            (extra.empty() ? "" : "-extra");
  std::filesystem::remove_all(run.dir);
  std::filesystem::create_directories(run.dir);
  const std::string command = "TSDSLAM_BIN_DIR=" + kBin + " " + kRepo + "/deploy/jammed/run-link.sh --rate " +
                              rate + " --loss " + std::to_string(loss) + " --profile radio" +
                              (constrained ? " --check-tiles --adaptive" : "") + " " + extra + " --out " +
                              run.dir + " > " + run.dir + "/run.stdout 2> " + run.dir + "/run.stderr";
  const int status = std::system(command.c_str());
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.stderr_text = ReadText(run.dir + "/run.stderr");
  run.json = ReadText(run.dir + "/result.json");
  return run;
}

// The script's "skipping: ..." line, for GTEST_SKIP.
std::string SkipReason(const LinkRun& run) {
  std::string why = run.stderr_text;
  const size_t at = why.find("skipping:");
  if (at != std::string::npos) why = why.substr(at);
  while (!why.empty() && why.back() == '\n') why.pop_back();
  return why;
}

// One test, so that ctest (which runs every discovered test in a process of its own) does each run
// once.
TEST(JammedLink, At256kbit10PercentLossPoseRateAndErrorHold) {
  // The constrained run first: when the machine cannot do it, the reference is not needed.
  // The robot adapts its scan rate to the link and assembles the shared map from the tiles.
  const LinkRun jammed = RunLink("256kbit", 10, /*constrained=*/true);
  if (jammed.exit_code == 77) GTEST_SKIP() << SkipReason(jammed);
  ASSERT_EQ(jammed.exit_code, 0) << "run-link.sh 256kbit/10 % failed; files in " << jammed.dir << "\n"
                                 << jammed.stderr_text << jammed.json;
  const LinkRun reference = RunLink("none", 0);
  ASSERT_EQ(reference.exit_code, 0) << "the unconstrained reference run failed; files in " << reference.dir
                                    << "\n" << reference.stderr_text << reference.json;
  std::printf("256kbit/10 %%: %s\nunconstrained: %s\n", jammed.json.c_str(), reference.json.c_str());

  // Pose rate: >= 10 Hz over the whole scenario.
  const auto rate = JsonNumber(jammed.json, "pose_rate_hz");
  ASSERT_TRUE(rate) << jammed.json;
  EXPECT_GE(*rate, 10.0) << "files in " << jammed.dir << "\n" << jammed.json;
  // Poses per second of the run (the scenario is 40 s), whatever the adaptive rate sent.
  const auto received = JsonNumber(jammed.json, "poses_received");
  ASSERT_TRUE(received) << jammed.json;
  EXPECT_GE(*received / 40.0, 10.0) << jammed.json;
  // Every changed tile reached the robot within 10 s of the last change: the map it assembled
  // holds the server's occupied cells.
  const auto tiles = JsonNumber(jammed.json, "tiles_occupied_ratio");
  ASSERT_TRUE(tiles) << jammed.json;
  EXPECT_NEAR(*tiles, 1.0, 0.01) << jammed.json;
  const auto sent = JsonNumber(jammed.json, "scans_sent");
  ASSERT_TRUE(sent);
  EXPECT_GT(*sent, 400) << "the robot did not run its whole scenario";  // adaptive: fewer than 1601

  // Trajectory error of the poses the robot received.
  const auto error = JsonNumber(jammed.json, "ate_rmse_m");
  const auto reference_error = JsonNumber(reference.json, "ate_rmse_m");
  ASSERT_TRUE(error) << jammed.json;
  ASSERT_TRUE(reference_error) << reference.json;
  // The unconstrained run itself must track (the simulated office: a few mm).
  EXPECT_LE(*reference_error, 0.05) << reference.json;
  // Within 1.5x of unconstrained; a floor of 1 cm on the allowance keeps a mm-level reference from
  // turning sub-millimetre noise into a failure.
  const double allowed = std::max(1.5 * *reference_error, *reference_error + 0.01);
  EXPECT_LE(*error, allowed) << "jammed " << *error << " m vs unconstrained " << *reference_error << " m\n"
                             << jammed.json << "\n" << reference.json;
  EXPECT_LE(*error, 0.05) << jammed.json;
}

// A blackout of 75 s (the link cut both ways, 100 % loss: over a minute, and seven times the
// DDS lease, so both sides drop each other) on the same 256 kbit/s, 10 % loss link, 20 s into
// the robot's run; the robot keeps driving its round through it and for 15 s after. About
// 2 minutes. Longer cuts: deploy/jammed/run-link.sh --blackout 20 180 (docs/benchmarks.md).
TEST(JammedLink, AfterABlackoutOfOverAMinuteTrackingResumesWithinFiveSeconds) {
  const LinkRun run = RunLink("256kbit", 10, /*constrained=*/true, "--blackout 20 75 --duration 110");
  if (run.exit_code == 77) GTEST_SKIP() << SkipReason(run);
  ASSERT_EQ(run.exit_code, 0) << "run-link.sh --blackout failed; files in " << run.dir << "\n"
                              << run.stderr_text << run.json;
  std::printf("blackout 75 s: %s\n", run.json.c_str());
  auto figure = [&](const char* key) {
    const auto v = JsonNumber(run.json, key);
    EXPECT_TRUE(v) << key << " missing; files in " << run.dir << "\n" << run.json;
    return v.value_or(std::nan(""));
  };
  // The link was really cut for the 75 s.
  EXPECT_GE(figure("blackout_s"), 75.0) << run.json;
  EXPECT_EQ(figure("blackout_poses_during"), 0) << run.json;
  // Poses, and then tracking, within 5 s of the link's return.
  EXPECT_LE(figure("blackout_first_pose_after_s"), 5.0) << run.json;
  EXPECT_LE(figure("blackout_tracking_after_s"), 5.0) << run.json;
  // The same client carried on: one run, or a second one bridged with odometry; never taken for
  // a restarted client (that would re-localize without odometry, from where the robot was
  // before the cut).
  EXPECT_EQ(run.json.find("client restarted"), std::string::npos) << run.json;
  // Accuracy over the whole run and after the blackout.
  EXPECT_LE(figure("ate_rmse_m"), 0.05) << run.json;
  EXPECT_LE(figure("ate_after_blackout_rmse_m"), 0.05) << run.json;
  EXPECT_LE(figure("server_ate_rmse_m"), 0.05) << run.json;
  // No lost map: of the walls the robot saw before the cut (rays from its true path into the
  // world), the server's final map holds at least 99 % within 0.1 m; and it holds at least the
  // occupied cells it held 1 s before the cut. (map_kept_ratio, which of those cells are still
  // walls within 0.05 m, is printed: later scans move a wall's cells by a cell or two.)
  EXPECT_GE(figure("walls_before_cut_in_map_ratio"), 0.99) << run.json;
  EXPECT_GE(figure("map_occupied_after") / figure("map_occupied_before"), 0.99) << run.json;
}

}  // namespace
