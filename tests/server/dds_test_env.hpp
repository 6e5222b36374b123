#pragma once
// Every DDS test runs on loopback with a discovery tag of its own process, so parallel test
// processes never see each other and nothing relies on Cyclone's defaults.

#include <unistd.h>

#include <cstdlib>
#include <string>

namespace tsdslam::testing {

inline void UseLoopbackDds() {
  const std::string uri = std::string("file://") + TSDSLAM_SOURCE_DIR + "/deploy/loopback.xml";
  setenv("CYCLONEDDS_URI", uri.c_str(), 1);
  const std::string tag = "test-" + std::to_string(getpid());
  setenv("TSDSLAM_DDS_TAG", tag.c_str(), 1);
}

}  // namespace tsdslam::testing
