#pragma once
// Helpers shared by the simulator tests: temporary files, error expectations, geometry.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "tsdslam/sim/world.hpp"

namespace tsdslam::sim::test {

/// deploy/worlds/NAME in the source tree.
inline std::string WorldsPath(const std::string& name) {
  return std::string(TSDSLAM_SOURCE_DIR) + "/deploy/worlds/" + name;
}

/// A fresh folder under the system's temp folder, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = std::filesystem::temp_directory_path() /
            ("tsdslam-sim-" + tag + "-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
             "-" + std::to_string(reinterpret_cast<uintptr_t>(this)));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  /// Writes `contents` to NAME in the folder and returns its path.
  std::string write(const std::string& name, const std::string& contents) const {
    const std::string file = (path_ / name).string();
    std::ofstream(file, std::ios::binary) << contents;
    return file;
  }
  std::string path(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// The message of the std::runtime_error that f throws, "" (and a test failure) when none.
inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error thrown";
  return "";
}

/// Distance from p to the segment a-b.
inline double DistanceToSegment(const Eigen::Vector2d& p, const Segment& s) {
  const Eigen::Vector2d d = s.b_m - s.a_m;
  const double t = std::clamp((p - s.a_m).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (s.a_m + t * d - p).norm();
}

/// Distance from p to the nearest wall of the world.
inline double Clearance(const World& world, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& s : world.walls) best = std::min(best, DistanceToSegment(p, s));
  return best;
}

}  // namespace tsdslam::sim::test
