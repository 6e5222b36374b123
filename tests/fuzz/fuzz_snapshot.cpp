// libFuzzer target: snapshot parsing and the pose graph's import. Each input is parsed as it is
// (the fuzzer mostly exercises the checks before the body: size, magic, checksum) and again
// behind a valid trailer (its size and CRC appended), so that the body's parser, and the
// GlobalSlam import of the graph it holds, see every mutation.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <zlib.h>

#include "tsdslam/server/snapshot.hpp"
#include "tsdslam/slam/global_slam.hpp"

namespace {

void ParseAndImport(const uint8_t* data, size_t size) {
  try {
    const tsdslam::server::Snapshot s = tsdslam::server::ParseSnapshot(data, size);
    (void)tsdslam::server::SerializeSnapshot(s);
    if (s.graph) {
      tsdslam::slam::GlobalSlam global(tsdslam::slam::SlamConfig{});
      global.importState(*s.graph);
    }
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ParseAndImport(data, size);
  std::vector<uint8_t> trailed(data, data + size);
  const uint64_t total = size + sizeof(uint64_t) + sizeof(uint32_t);
  const auto* t = reinterpret_cast<const uint8_t*>(&total);
  trailed.insert(trailed.end(), t, t + sizeof total);
  const uint32_t crc = static_cast<uint32_t>(crc32(crc32(0L, Z_NULL, 0), trailed.data(), static_cast<uInt>(trailed.size())));
  const auto* c = reinterpret_cast<const uint8_t*>(&crc);
  trailed.insert(trailed.end(), c, c + sizeof crc);
  ParseAndImport(trailed.data(), trailed.size());
  return 0;
}
