// tsdslam-eval: scores a SLAM trajectory with the relation metric of the datasets README and,
// given a reference, the absolute trajectory error. Exit codes: 0 scored, 1 no relation matched
// (wrong trajectory for these relations?), 2 bad arguments or unreadable input.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cstdio>
#include <exception>
#include <iostream>
#include <optional>
#include <string>

#include "tsdslam/io/atomic_file.hpp"
#include "tsdslam/io/carmen_log.hpp"
#include "tsdslam/io/evaluation.hpp"
#include "tsdslam/io/map_io.hpp"
#include "tsdslam/io/trajectory_io.hpp"
#include "tsdslam/sim/wall_coverage.hpp"
#include "tsdslam/sim/world_io.hpp"

namespace {

constexpr int kExitNoMatch = 1;
constexpr int kExitBadInput = 2;

struct EvalConfig {
  std::string trajectory_path;
  std::string relations_path;
  std::string against_path;    // instead of relations: another trajectory's own (OwnRelations)
  std::string reference_path;  // empty: no ATE
  std::string json_path;       // empty: no JSON
  std::string scans_path;      // empty: no scan consistency
  std::string walls_world_path;  // with map_path: the walls seen from the trajectory, found in the map
  std::string map_path;
  bool align_se2 = false;
  bool by_kind = false;
  double max_stamp_gap_s = 0.05;
};

struct EvalReport {
  tsdslam::io::RelationErrors relations;
  // With --by-kind: consecutive, ten apart, revisits.
  std::optional<std::array<tsdslam::io::RelationErrors, 3>> kinds;
  std::optional<tsdslam::io::AteResult> ate;
  std::optional<tsdslam::io::ScanConsistency> consistency;
  bool ate_aligned = false;
  bool has_relations = true;
};

/// printf into a std::string (the figures are short; 256 characters are plenty).
template <typename... Args>
std::string Format(const char* format, Args... args) {
  char buffer[256];
  const int length = std::snprintf(buffer, sizeof(buffer), format, args...);
  return std::string(buffer,
                     length < 0 ? 0 : std::min(static_cast<size_t>(length), sizeof(buffer) - 1));
}

/// The human-readable summary block, one figure group per line.
std::string SummaryText(const EvalReport& report) {
  const tsdslam::io::RelationErrors& r = report.relations;
  std::string text;
  if (report.has_relations) {
    text += Format("relations matched: %d / %d\n", r.relations_matched, r.relations_total);
    text += Format("translation error: %.4f +- %.4f m (max %.4f)\n", r.translation_mean_m,
                   r.translation_std_m, r.translation_max_m);
    text += Format("rotation error:    %.3f +- %.3f deg (max %.3f)\n", r.rotation_mean_deg,
                   r.rotation_std_deg, r.rotation_max_deg);
  }
  if (report.kinds) {
    const char* names[3] = {"consecutive", "ten apart", "revisits"};
    for (int k = 0; k < 3; ++k) {
      const tsdslam::io::RelationErrors& e = (*report.kinds)[static_cast<size_t>(k)];
      text += Format("  %-11s %5d relations: %.4f m, %.3f deg\n", names[k], e.relations_matched,
                     e.translation_mean_m, e.rotation_mean_deg);
    }
  }
  if (report.ate) {
    text += Format("ate (%s): rmse %.4f m, mean %.4f m, max %.4f m over %d poses\n",
                   report.ate_aligned ? "aligned" : "unaligned", report.ate->rmse_m,
                   report.ate->mean_m, report.ate->max_m, report.ate->matched);
  }
  if (report.consistency) {
    const tsdslam::io::ScanConsistency& c = *report.consistency;
    text += Format("scan consistency: %d of %d consecutive pairs registered, move %.4f m mean (median %.4f), %.3f deg\n",
                   c.registered, c.pairs, c.mean_m, c.median_m, c.mean_deg);
  }
  return text;
}

/// The same figures as a JSON object; %.9g keeps them exact enough and always finite here.
std::string SummaryJson(const EvalReport& report, double max_stamp_gap_s) {
  const tsdslam::io::RelationErrors& r = report.relations;
  std::string json = "{\n";
  json += Format("  \"max_stamp_gap_s\": %.9g,\n", max_stamp_gap_s);
  json += Format("  \"relations_total\": %d,\n", r.relations_total);
  json += Format("  \"relations_matched\": %d,\n", r.relations_matched);
  json += Format("  \"translation_mean_m\": %.9g,\n", r.translation_mean_m);
  json += Format("  \"translation_std_m\": %.9g,\n", r.translation_std_m);
  json += Format("  \"translation_max_m\": %.9g,\n", r.translation_max_m);
  json += Format("  \"rotation_mean_deg\": %.9g,\n", r.rotation_mean_deg);
  json += Format("  \"rotation_std_deg\": %.9g,\n", r.rotation_std_deg);
  json += Format("  \"rotation_max_deg\": %.9g", r.rotation_max_deg);
  if (report.ate) {
    json += ",\n  \"ate\": {\n";
    json += Format("    \"aligned\": %s,\n", report.ate_aligned ? "true" : "false");
    json += Format("    \"matched\": %d,\n", report.ate->matched);
    json += Format("    \"rmse_m\": %.9g,\n", report.ate->rmse_m);
    json += Format("    \"mean_m\": %.9g,\n", report.ate->mean_m);
    json += Format("    \"max_m\": %.9g\n", report.ate->max_m);
    json += "  }";
  }
  if (report.consistency) {
    const tsdslam::io::ScanConsistency& c = *report.consistency;
    json += ",\n  \"scan_consistency\": {\n";
    json += Format("    \"pairs\": %d,\n", c.pairs);
    json += Format("    \"registered\": %d,\n", c.registered);
    json += Format("    \"mean_m\": %.9g,\n", c.mean_m);
    json += Format("    \"median_m\": %.9g,\n", c.median_m);
    json += Format("    \"mean_deg\": %.9g\n", c.mean_deg);
    json += "  }";
  }
  json += "\n}\n";
  return json;
}

/// Loads the inputs and scores them; throws std::runtime_error on unreadable input.
EvalReport Evaluate(const EvalConfig& config) {
  namespace io = tsdslam::io;
  const io::Trajectory estimate = io::ReadTum(config.trajectory_path);
  EvalReport report;
  report.has_relations = !config.relations_path.empty() || !config.against_path.empty();
  if (report.has_relations) {
    const std::vector<io::Relation> relations = config.against_path.empty()
                                                        ? io::ReadRelations(config.relations_path)
                                                        : io::OwnRelations(io::ReadTum(config.against_path));
    report.relations = io::EvaluateRelations(estimate, relations, config.max_stamp_gap_s);
    if (config.by_kind) {
      const io::RelationsByKind kinds = io::SplitRelationsByKind(estimate, relations, config.max_stamp_gap_s);
      report.kinds = std::array<io::RelationErrors, 3>{
          io::EvaluateRelations(estimate, kinds.consecutive, config.max_stamp_gap_s),
          io::EvaluateRelations(estimate, kinds.ten_apart, config.max_stamp_gap_s),
          io::EvaluateRelations(estimate, kinds.revisits, config.max_stamp_gap_s)};
    }
  }
  if (!config.reference_path.empty()) {
    const io::Trajectory reference = io::ReadTum(config.reference_path);
    report.ate = io::AbsoluteTrajectoryError(estimate, reference, config.align_se2,
                                                 config.max_stamp_gap_s);
    report.ate_aligned = config.align_se2;
  }
  if (!config.scans_path.empty()) {
    const io::CarmenLog log = io::ReadCarmenLog(config.scans_path);
    report.consistency = io::EvaluateScanConsistency(log.scans, estimate, config.max_stamp_gap_s);
  }
  return report;
}

}  // namespace

int main(int argc, char** argv) {
  EvalConfig config;
  CLI::App app{
      "Scores a TUM trajectory against a relations file (Kuemmerle et al. 2009 metric, see "
      "../shared/datasets/README.md) and, with --reference, by absolute trajectory error.\n"
      "Exit codes: 0 scored, 1 no relation matched, 2 bad arguments or unreadable input.",
      "tsdslam-eval"};
  app.add_option("TRAJECTORY", config.trajectory_path, "Estimated trajectory (TUM format)")
      ->required();
  CLI::Option* relations = app.add_option("RELATIONS", config.relations_path,
                 "Relations file: stamp1 stamp2 dx dy dz droll dpitch dyaw (optional with --reference)");
  app.add_option("--against", config.against_path,
                 "Instead of RELATIONS: another run's trajectory (TUM), whose own relations (each pose in the frame "
                 "of the pose 1 and 10 before it) the trajectory is scored against: how far two runs disagree "
                 "where a log has no reference")
      ->check(CLI::ExistingFile)
      ->excludes(relations);
  CLI::Option* reference = app.add_option("--reference", config.reference_path,
                                          "Reference trajectory (TUM) for the absolute error");
  app.add_flag("--align", config.align_se2,
               "Fit the best rigid 2D transform before the absolute error")
      ->needs(reference);
  app.add_option("--json", config.json_path, "Also write the figures to this JSON file");
  app.add_flag("--by-kind", config.by_kind,
               "Also score the three kinds of relations apart: consecutive scans, scans ten apart, "
               "revisits (told apart by the poses between the two stamps: 1, 10, other)");
  app.add_option("--scans", config.scans_path,
                 "CARMEN log of the trajectory's scans: also report how far each scan moves when registered "
                 "(ICP, from its pose) against the scan before it at that one's pose (run on a reference: "
                 "the error the reference itself carries)")
      ->check(CLI::ExistingFile);
  app.add_option("--max-stamp-gap", config.max_stamp_gap_s,
                 "Largest stamp difference (s) at which poses are matched")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  CLI::Option* walls = app.add_option("--walls-of", config.walls_world_path,
                 "A simulator world (YAML, deploy/worlds/): instead of scoring, count the wall points rays from "
                 "the trajectory's poses (the true path, every 0.5 m) reach within 10 m, and how many of them "
                 "have an occupied cell of --map within 0.1 m: the walls the map lost")
      ->check(CLI::ExistingFile);
  app.add_option("--map", config.map_path, "Map (map_server YAML) for --walls-of")->check(CLI::ExistingFile)->needs(walls);
  walls->needs("--map");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }
  if (!config.walls_world_path.empty()) {
    try {
      std::vector<tsdslam::slam::Pose2> poses;
      for (const auto& p : tsdslam::io::ReadTum(config.trajectory_path)) poses.push_back(p.pose);
      const tsdslam::sim::WallCoverage c = tsdslam::sim::CheckWallCoverage(
          tsdslam::sim::LoadWorld(config.walls_world_path), tsdslam::io::ReadMapServer(config.map_path), poses);
      std::printf("walls seen: %d points from %d poses, %d in the map (%.2f %%)\n", c.seen, c.poses, c.mapped,
                  100.0 * c.ratio());
      return c.seen > 0 ? 0 : kExitNoMatch;
    } catch (const std::exception& e) {
      std::cerr << "tsdslam-eval: error: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  if (config.relations_path.empty() && config.against_path.empty() && config.reference_path.empty() &&
      config.scans_path.empty()) {
    std::cerr << "tsdslam-eval: give RELATIONS, --against, --reference or --scans (see --help)\n";
    return kExitBadInput;
  }

  EvalReport report;
  try {
    report = Evaluate(config);
    if (!config.json_path.empty()) {
      tsdslam::io::WriteFileAtomically(config.json_path,
                                           SummaryJson(report, config.max_stamp_gap_s));
    }
  } catch (const std::exception& e) {
    std::cerr << "tsdslam-eval: error: " << e.what() << "\n";
    return kExitBadInput;
  }
  std::cout << SummaryText(report);
  const tsdslam::io::RelationErrors& r = report.relations;
  if (!report.has_relations) return report.ate && report.ate->matched > 0 ? 0 : kExitNoMatch;
  if (r.relations_matched == 0) {
    std::cerr << "tsdslam-eval: no relation matched a pose within " << config.max_stamp_gap_s
              << " s: is this the trajectory for these relations?\n";
    return kExitNoMatch;
  }
  if (r.relations_matched < r.relations_total) {
    // Partial scores are not comparable with full ones, so say so where a script's log shows it.
    std::cerr << "tsdslam-eval: warning: " << r.relations_total - r.relations_matched
              << " relations had no pose within " << config.max_stamp_gap_s << " s\n";
  }
  return 0;
}
