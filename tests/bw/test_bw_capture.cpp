// tsdslam-bw's scan payload figure agrees with a packet capture of the same run within 5 %, and
// a 40 Hz, 1081-beam scan stays within 1200 bytes serialized.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

namespace {

TEST(BandwidthTool, ScanPayloadAgreesWithAPacketCapture) {
  const std::string out = ::testing::TempDir() + "/tsdslam-cap-" + std::to_string(getpid());
  const std::string command = std::string(TSDSLAM_SOURCE_DIR) + "/tests/bw/capture_check.sh " +
                              TSDSLAM_BIN_DIR + " " + TSDSLAM_SOURCE_DIR + " " + out + " > " + out +
                              ".log 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream in(out + ".log");
  std::stringstream text;
  text << in.rdbuf();
  const std::string log = text.str();
  if (WIFEXITED(status) && WEXITSTATUS(status) == 77) GTEST_SKIP() << log;
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex(R"(bw_payload_bytes_per_sample=([0-9.]+) capture_payload_bytes_per_sample=([0-9.]+) capture_samples=(\d+))"))) << log;
  const double bw = std::stod(m[1]), capture = std::stod(m[2]);
  EXPECT_GT(std::stoi(m[3]), 200) << log;
  EXPECT_LE(bw, 1200.0);
  EXPECT_NEAR(bw, capture, 0.05 * capture) << log;
}

}  // namespace
