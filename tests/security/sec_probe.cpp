// tsdslam-sec-probe: one DDS participant that tries ONE thing on the tsdslam topics and reports
// what DDS Security let it do. Used by test_security to play intruders, a robot reading another
// robot's poses, and the server side of the per-robot scan partition design.
//
//   tsdslam-sec-probe --config FILE.xml MODE [--partition P] [--robot NAME] [--seconds S]
//   MODE write-scan  announce + 20 Hz scans of robot NAME from a publisher in partition P
//                    (empty: the default partition), written whether or not a reader matched
//        read-pose   reads tsdslam/pose from a subscriber in partition P
//        read-scan   reads tsdslam/scan from a subscriber in partition P (e.g. "robot/*") and checks
//                    each sample as the server would with per-robot scan partitions: the writer's
//                    partition (from the matched publication's QoS) must be "robot/<sample.robot>"
//
// Output (stdout, one fact per line): "participant ok" | "participant refused: WHY",
// "writer ok" | "writer refused: WHY", "reader ok" | "reader refused: WHY",
// read-scan: "sample robot=NAME partition=P verdict=accept|reject" per sample,
// last line: "written N matched M" or "received N accepted A rejected R matched M" (M: most
// endpoints matched at once). Exit 0 when it ran, 3 when an entity was refused, 2 on bad usage.
// Plain Cyclone C API + the generated wire types only (no tsdslam library code).

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <dds/dds.h>

#include "tsdslam.h"

namespace {

using Clock = std::chrono::steady_clock;

int Usage(const char* why) {
  std::fprintf(stderr,
               "tsdslam-sec-probe: %s\nusage: tsdslam-sec-probe --config FILE.xml "
               "write-scan|read-pose|read-scan [--partition P] [--robot NAME] [--seconds S] "
               "[--domain N]\n",
               why);
  return 2;
}

dds_qos_t* MakeQos(bool reliable, bool transient_local, int depth) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(100));
  dds_qset_durability(qos, transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  return qos;
}

dds_entity_t Group(dds_entity_t participant, const std::string& partition, bool publisher) {
  dds_qos_t* qos = dds_create_qos();
  if (!partition.empty()) dds_qset_partition1(qos, partition.c_str());
  const dds_entity_t e = publisher ? dds_create_publisher(participant, qos, nullptr)
                                   : dds_create_subscriber(participant, qos, nullptr);
  dds_delete_qos(qos);
  return e;
}

void CopyName(char (&dst)[32], const std::string& name) {
  std::memset(dst, 0, sizeof dst);
  std::strncpy(dst, name.c_str(), sizeof dst - 1);
}

int Matched(dds_entity_t entity, bool writer) {
  if (writer) {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(entity, &s) < 0 ? 0 : static_cast<int>(s.current_count);
  }
  dds_subscription_matched_status_t s{};
  return dds_get_subscription_matched_status(entity, &s) < 0 ? 0 : static_cast<int>(s.current_count);
}

// The per-robot scan partition check: exactly one writer partition, "robot/<name>".
std::string WriterPartition(dds_entity_t reader, dds_instance_handle_t publication) {
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, publication);
  if (ep == nullptr) return "<unknown writer>";
  std::string result;
  uint32_t n = 0;
  char** names = nullptr;
  if (ep->qos != nullptr && dds_qget_partition(ep->qos, &n, &names)) {
    for (uint32_t i = 0; i < n; ++i) {
      if (i > 0) result += ",";
      result += names[i];
      dds_free(names[i]);
    }
    dds_free(names);
  }
  dds_builtintopic_free_endpoint(ep);
  return result;  // "" = the default partition; "a,b" = several (never accepted)
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, mode, partition, robot = "r1";
  double seconds = 5.0;
  uint32_t domain = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "tsdslam-sec-probe: %s needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--config") config_path = value("--config");
    else if (a == "--partition") partition = value("--partition");
    else if (a == "--robot") robot = value("--robot");
    else if (a == "--seconds") seconds = std::atof(value("--seconds"));
    else if (a == "--domain") domain = static_cast<uint32_t>(std::atoi(value("--domain")));
    else if (a == "-h" || a == "--help") return Usage("help"), 0;
    else if (a.rfind("--", 0) != 0 && mode.empty()) mode = a;
    else return Usage(("unknown argument " + a).c_str());
  }
  if (config_path.empty()) return Usage("--config is required");
  if (mode != "write-scan" && mode != "read-pose" && mode != "read-scan") return Usage("bad mode");
  std::ifstream in(config_path);
  if (!in) return Usage(("cannot read " + config_path).c_str());
  std::stringstream text;
  text << in.rdbuf();

  const dds_entity_t dom = dds_create_domain(domain, text.str().c_str());
  if (dom < 0) {
    std::printf("participant refused: create domain: %s\n", dds_strretcode(dom));
    return 3;
  }
  const dds_entity_t participant = dds_create_participant(domain, nullptr, nullptr);
  if (participant < 0) {
    std::printf("participant refused: %s\n", dds_strretcode(participant));
    dds_delete(dom);
    return 3;
  }
  std::printf("participant ok\n");
  std::fflush(stdout);
  int rc = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);

  if (mode == "write-scan") {
    const dds_entity_t scan_topic =
        dds_create_topic(participant, &tsdslam_wire_LaserScan_desc, "tsdslam/scan", nullptr, nullptr);
    const dds_entity_t announce_topic =
        dds_create_topic(participant, &tsdslam_wire_Announce_desc, "tsdslam/announce", nullptr, nullptr);
    const dds_entity_t pub = Group(participant, partition, true);
    dds_qos_t* scan_qos = MakeQos(false, false, 1);
    dds_qos_t* announce_qos = MakeQos(true, true, 1);
    const dds_entity_t scan_writer =
        scan_topic < 0 || pub < 0 ? scan_topic : dds_create_writer(pub, scan_topic, scan_qos, nullptr);
    const dds_entity_t announce_writer =
        announce_topic < 0 || pub < 0 ? announce_topic
                                      : dds_create_writer(pub, announce_topic, announce_qos, nullptr);
    dds_delete_qos(scan_qos);
    dds_delete_qos(announce_qos);
    if (scan_writer < 0 || announce_writer < 0) {
      std::printf("writer refused: %s\n", dds_strretcode(scan_writer < 0 ? scan_writer : announce_writer));
      rc = 3;
    } else {
      std::printf("writer ok\n");
      std::fflush(stdout);
      const int beams = 360;
      tsdslam_wire_ScanGeometry g{};
      g.angle_min_rad = -M_PI;
      g.angle_increment_rad = 2.0 * M_PI / beams;
      g.beam_count = beams;
      g.range_min_m = 0.1;
      g.range_max_m = 30.0;
      tsdslam_wire_Announce a{};
      CopyName(a.robot, robot);
      a.geometry = g;
      a.footprint_half_size_m = 0.25f;
      a.slam_enabled = true;
      dds_write(announce_writer, &a);
      std::vector<uint8_t> ranges(2 * beams);
      for (int i = 0; i < beams; ++i) {  // a 3 m circle: 3000 mm little-endian
        ranges[2 * i] = 3000 & 0xff;
        ranges[2 * i + 1] = 3000 >> 8;
      }
      tsdslam_wire_LaserScan s{};
      CopyName(s.robot, robot);
      s.geometry = g;
      s.encoding = tsdslam_wire_RANGES_UINT16_MM;
      s.ranges._buffer = ranges.data();
      s.ranges._length = s.ranges._maximum = static_cast<uint32_t>(ranges.size());
      s.ranges._release = false;
      int written = 0, matched = 0;
      const auto t0 = Clock::now();
      while (Clock::now() < end) {
        s.seq = static_cast<uint32_t>(written);
        s.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count() + 1000000000LL;
        if (dds_write(scan_writer, &s) >= 0) ++written;
        matched = std::max(matched, Matched(scan_writer, true));
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      std::printf("written %d matched %d\n", written, matched);
    }
  } else {
    const bool pose = mode == "read-pose";
    const dds_entity_t topic =
        pose ? dds_create_topic(participant, &tsdslam_wire_RobotPoses_desc, "tsdslam/pose", nullptr, nullptr)
             : dds_create_topic(participant, &tsdslam_wire_LaserScan_desc, "tsdslam/scan", nullptr, nullptr);
    const dds_entity_t sub = Group(participant, partition, false);
    dds_qos_t* qos = MakeQos(false, false, 16);  // best effort: matches reliable writers too
    const dds_entity_t reader = topic < 0 || sub < 0 ? topic : dds_create_reader(sub, topic, qos, nullptr);
    dds_delete_qos(qos);
    if (reader < 0) {
      std::printf("reader refused: %s\n", dds_strretcode(reader));
      rc = 3;
    } else {
      std::printf("reader ok\n");
      std::fflush(stdout);
      int received = 0, accepted = 0, rejected = 0, matched = 0;
      while (Clock::now() < end) {
        void* samples[16] = {nullptr};
        dds_sample_info_t infos[16];
        const dds_return_t n = dds_take(reader, samples, infos, 16, 16);
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          ++received;
          if (!pose) {
            const auto* s = static_cast<const tsdslam_wire_LaserScan*>(samples[i]);
            const std::string name(s->robot, strnlen(s->robot, sizeof s->robot));
            const std::string from = WriterPartition(reader, infos[i].publication_handle);
            const bool ok = from == "robot/" + name;
            (ok ? accepted : rejected)++;
            std::printf("sample robot=%s partition=%s verdict=%s\n", name.c_str(), from.c_str(),
                        ok ? "accept" : "reject");
          }
        }
        if (n > 0) dds_return_loan(reader, samples, n);
        matched = std::max(matched, Matched(reader, false));
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      if (pose) {
        std::printf("received %d matched %d\n", received, matched);
      } else {
        std::printf("received %d accepted %d rejected %d matched %d\n", received, accepted, rejected,
                    matched);
      }
    }
  }
  std::fflush(stdout);
  dds_delete(participant);
  dds_delete(dom);
  return rc;
}
