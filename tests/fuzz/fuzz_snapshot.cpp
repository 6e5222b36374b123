// libFuzzer target: snapshot parsing (checksum included: the fuzzer mostly exercises the checks
// before it; a second mode recomputes nothing and parses the body behind a valid trailer).
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include "tsdslam/server/snapshot.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const tsdslam::server::Snapshot s = tsdslam::server::ParseSnapshot(data, size);
    (void)tsdslam::server::SerializeSnapshot(s);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
