#include "tsdslam/io/config.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "tsdslam/io/yaml_reader.hpp"

namespace tsdslam::io {
namespace {

// The sections of the file, each a table of keys bound to the members of one config instance.
std::vector<yaml::Section> Sections(slam::SlamConfig* c) {
  auto& g = c->grid;
  auto& i = c->integration;
  auto& l = c->localizer;
  auto& r = l.registration;
  auto& k = l.correlative;
  auto& lc = c->loop_closure;
  auto& rf = c->refinement;
  return {
      {"grid",
       {
          yaml::Bind("cell_size_m", &g.cell_size_m, "edge length of a TSD cell"),
          yaml::Bind("partition_cells", &g.partition_cells, "cells per partition side (power of two); partitions are allocated on first touch"),
          yaml::Bind("truncation_m", &g.truncation_m, "truncation radius of the signed distance"),
          yaml::Bind("thin_wall_depth_m", &g.thin_wall_depth_m, "inferred distances deeper behind a surface never erase observed free space (keep below half the thinnest wall)"),
          yaml::Bind("max_weight", &g.max_weight, "cap of a cell's running-average weight (lower adapts faster to change)"),
       }},
      {"integration",
       {
          yaml::Bind("max_range_m", &i.max_range_m, "returns farther than this are not integrated (they still clear free space)"),
          yaml::Bind("no_return_clear_m", &i.no_return_clear_m, "beams without a return clear free space up to this range (0: off)"),
          yaml::Bind("smoothing_half_window_beams", &i.smoothing_half_window_beams, "range denoising before integration: beams on each side in a return's line fit (0: off)"),
          yaml::Bind("smoothing_max_residual_m", &i.smoothing_max_residual_m, "a fit with a larger RMS residual is a corner or clutter and keeps its ranges"),
          yaml::Bind("full_weight_range_m", &i.full_weight_range_m, "observations farther than this weigh (this / distance)^2 (0: all alike)"),
          yaml::Bind("guard_min_weight_ratio", &i.guard_min_weight_ratio, "the thin-wall guard holds only against evidence weighing at least this multiple of the new observation (0: always)"),
          yaml::Bind("carve_max_range_m", &i.carve_max_range_m, "free space is carved up to this range only; farther, a return updates only far_free_band_m in front of it and the band behind (0: whole rays)"),
          yaml::Bind("far_free_band_m", &i.far_free_band_m, "the free band in front of a return beyond carve_max_range_m"),
       }},
      {"localizer",
       {
          yaml::Bind("smoothing_half_window_beams", &l.smoothing_half_window_beams, "range denoising before matching: beams on each side in a return's line fit (0: off)"),
          yaml::Bind("smoothing_max_residual_m", &l.smoothing_max_residual_m, "a fit with a larger RMS residual keeps its ranges"),
          yaml::Bind("integrate_unregistered", &l.integrate_unregistered, "with odometry, a scan that failed registration is integrated at the prediction unless it contradicts the map"),
          yaml::Bind("prediction_check_weight", &l.prediction_check_weight, "a search result far from the odometry prediction is checked by ICP from the prediction: inliers lost per squared sigma of distance (0: off)"),
          yaml::Bind("prediction_check_min_sigma", &l.prediction_check_min_sigma, "... done when the search moved the pose more than this many prior sigmas"),
          yaml::Bind("use_odometry", &l.use_odometry, "predict the pose from the scans' odometry when present"),
          yaml::Bind("match_max_range_m", &l.match_max_range_m, "scan points farther than this are not matched"),
          yaml::Bind("model_fov_margin_rad", &l.model_fov_margin_rad, "the virtual scan widens the sensor's field of view by this on each side"),
          yaml::Bind("model_max_increment_rad", &l.model_max_increment_rad, "largest angle between two rays of the virtual scan"),
          yaml::Bind("model_min_increment_rad", &l.model_min_increment_rad, "smallest angle between two rays of the virtual scan (denser sensors get a sparser model)"),
          yaml::Bind("match_max_points", &l.match_max_points, "scan points entering ICP at most, evenly subsampled (0: all)"),
          yaml::Bind("integrate_min_translation_m", &l.integrate_min_translation_m, "integrate a scan only after this much translation since the last integrated one"),
          yaml::Bind("integrate_min_rotation_rad", &l.integrate_min_rotation_rad, "... or this much rotation (compared as |sin|)"),
          yaml::Bind("use_correlative", &l.use_correlative, "pre-align every scan with the correlative search before ICP"),
          yaml::Bind("contradiction_margin_m", &l.contradiction_margin_m, "a return ending this much in front of the mapped surface on its bearing contradicts observed free space"),
          yaml::Bind("guard_max_contradiction_ratio", &l.guard_max_contradiction_ratio, "a failed registration is integrated at the prediction only up to this fraction of contradicting returns"),
          yaml::Bind("guard_resume_scans", &l.guard_resume_scans, "registration guard (tilted LIDAR): a suspended robot integrates again after this many clean scans in a row (0: guard off)"),
          yaml::Bind("guard_phantom_bias", &l.guard_phantom_bias, "guard evidence per scan: phantom ratio (capped) minus this; also the most phantoms a clean scan has"),
          yaml::Bind("guard_phantom_cap", &l.guard_phantom_cap, "a scan's phantom ratio adds at most this to the evidence"),
          yaml::Bind("guard_suspend_evidence", &l.guard_suspend_evidence, "above this evidence the robot is suspended (nothing integrated, reported lost)"),
          yaml::Bind("guard_resume_max_contradiction_ratio", &l.guard_resume_max_contradiction_ratio, "a clean scan contradicts the map with at most this fraction of its returns"),
          yaml::Bind("phantom_range_tolerance_m", &l.phantom_range_tolerance_m, "a phantom's beam kept its range within this since its reference scan ..."),
          yaml::Bind("phantom_min_offset_m", &l.phantom_min_offset_m, "... while the reference end point lies this far off the surface seen now ..."),
          yaml::Bind("phantom_odometry_error", &l.phantom_odometry_error, "... plus this fraction of the travel since the reference"),
          yaml::Bind("phantom_min_width_m", &l.phantom_min_width_m, "only phantoms on surfaces at least this wide count (a robot keeping pace ahead is narrower)"),
          yaml::Bind("icp_first", &l.icp_first, "with odometry, ICP from the prediction first and the correlative search only when that fails (faster, less accurate on intel)"),
          yaml::Bind("icp_first_max_interval_s", &l.icp_first_max_interval_s, "icp_first by itself for streams whose scans come at most this far apart on average (0: never)"),
          yaml::Bind("icp_first_min_inlier_ratio", &l.icp_first_min_inlier_ratio, "with icp_first, also search when ICP matched less than this fraction of the points"),
          yaml::Bind("no_odometry_window_translation_m", &l.no_odometry_window_translation_m, "correlative window half-width without odometry"),
          yaml::Bind("no_odometry_window_rotation_rad", &l.no_odometry_window_rotation_rad, "correlative window half-angle without odometry"),
          yaml::Bind("lost_after_failed_scans", &l.lost_after_failed_scans, "after this many failed registrations in a row the search widens to the lost window (0: never)"),
          yaml::Bind("lost_window_translation_m", &l.lost_window_translation_m, "lost: correlative window half-width, and both stages' prior sigma"),
          yaml::Bind("lost_window_rotation_rad", &l.lost_window_rotation_rad, "lost: correlative window half-angle, and both stages' prior sigma (a slipped heading)"),
          yaml::Bind("lost_min_inlier_ratio", &l.lost_min_inlier_ratio, "lost: the wide search's match is taken only when ICP matched at least this fraction of the scan"),
          yaml::Bind("no_odometry_sigma_translation_m", &l.no_odometry_sigma_translation_m, "uncertainty of the prediction without odometry"),
          yaml::Bind("no_odometry_sigma_rotation_rad", &l.no_odometry_sigma_rotation_rad, "uncertainty of the predicted heading without odometry"),
          yaml::Bind("raycast_max_range_m", &l.raycast.max_range_m, "virtual-scan rays give up after this distance"),
          yaml::Bind("weak_direction_ratio", &l.weak_direction_ratio, "with odometry, a registration whose weakest direction has less than this fraction of its strongest's information keeps its correction along it only in proportion (corridors; 0: off)"),
       }},
      {"registration",
       {
          yaml::Bind("max_iterations", &r.max_iterations, "ICP iterations at most"),
          yaml::Bind("initial_gate_m", &r.initial_gate_m, "correspondence distance gate of the first ICP iteration"),
          yaml::Bind("final_gate_m", &r.final_gate_m, "the gate shrinks to this"),
          yaml::Bind("gate_shrink_per_iteration", &r.gate_shrink_per_iteration, "factor applied to the gate each iteration"),
          yaml::Bind("cauchy_scale_m", &r.cauchy_scale_m, "scale of the Cauchy weight on point-to-line residuals"),
          yaml::Bind("converged_translation_m", &r.converged_translation_m, "ICP stops when an update moves less than this ..."),
          yaml::Bind("converged_rotation_rad", &r.converged_rotation_rad, "... and turns less than this"),
          yaml::Bind("point_sigma_m", &r.point_sigma_m, "expected noise of a point-to-line residual"),
          yaml::Bind("prior_sigma_translation_m", &r.prior_sigma_translation_m, "uncertainty of the odometry prediction (decides unconstrained directions)"),
          yaml::Bind("prior_sigma_rotation_rad", &r.prior_sigma_rotation_rad, "uncertainty of the odometry heading"),
          yaml::Bind("degenerate_min_points", &r.degenerate_min_points, "a translation direction seen by less point information than this many facing matches keeps the guess (0: off)"),
          yaml::Bind("degenerate_sigma_m", &r.degenerate_sigma_m, "how firmly the guess is kept along such a degenerate direction"),
          yaml::Bind("min_inliers", &r.min_inliers, "a registration with fewer inliers is judged failed (not integrated)"),
          yaml::Bind("min_inlier_ratio", &r.min_inlier_ratio, "... or with a smaller fraction of the scan matched"),
          yaml::Bind("max_rms_m", &r.max_rms_m, "... or with a larger point-to-line RMS"),
       }},
      {"correlative",
       {
          yaml::Bind("window_translation_m", &k.window_translation_m, "search half-width around the odometry prediction"),
          yaml::Bind("window_rotation_rad", &k.window_rotation_rad, "search half-angle around the predicted heading"),
          yaml::Bind("coarse_step_m", &k.coarse_step_m, "coarse search step (and likelihood kernel width)"),
          yaml::Bind("coarse_step_rad", &k.coarse_step_rad, "coarse angular step"),
          yaml::Bind("fine_step_m", &k.fine_step_m, "fine search step"),
          yaml::Bind("fine_step_rad", &k.fine_step_rad, "fine angular step"),
          yaml::Bind("fine_window_fraction", &k.fine_window_fraction, "the fine search spans this fraction of a coarse step on each side of a candidate (0.6: a fifth of the fine work)"),
          yaml::Bind("interpolate_fine", &k.interpolate_fine, "the fine search reads the likelihood field bilinearly (smooth in the pose) instead of at the point's cell"),
          yaml::Bind("candidates", &k.candidates, "coarse candidates refined at the fine level"),
          yaml::Bind("max_points", &k.max_points, "scan points used by the search at most (evenly subsampled)"),
          yaml::Bind("prior_sigma_translation_m", &k.prior_sigma_translation_m, "prior towards the prediction: translation sigma"),
          yaml::Bind("prior_sigma_rotation_rad", &k.prior_sigma_rotation_rad, "prior towards the prediction: heading sigma"),
          yaml::Bind("prior_weight", &k.prior_weight, "score lost per squared sigma away from the prediction"),
       }},
      {"loop_closure",
       {
          yaml::Bind("enabled", &lc.enabled, "match new scans against submaps around older, nearby poses and correct the pose graph and the map"),
          yaml::Bind("search_radius_m", &lc.search_radius_m, "older poses within this (plus the search window) of a new one are candidates"),
          yaml::Bind("min_travel_m", &lc.min_travel_m, "a robot's own pose is a candidate only after this much driving since it"),
          yaml::Bind("attempt_every_m", &lc.attempt_every_m, "attempt a closure after at most every this much driving"),
          yaml::Bind("node_min_travel_m", &lc.node_min_travel_m, "an integrated scan becomes a graph node this far from its robot's last node ..."),
          yaml::Bind("node_min_rotation_rad", &lc.node_min_rotation_rad, "... or turned this much"),
          yaml::Bind("covered_radius_m", &lc.covered_radius_m, "a node this near an older node that keeps its scan (and ...) is covered: it lets its scan go (0: never)"),
          yaml::Bind("covered_rotation_rad", &lc.covered_rotation_rad, "... turned less than this from it"),
          yaml::Bind("release_after_travel_m", &lc.release_after_travel_m, "... once its robot has driven this far past it"),
          yaml::Bind("covered_node_min_travel_m", &lc.covered_node_min_travel_m, "after a covered node the next comes this far from it ..."),
          yaml::Bind("covered_node_min_rotation_rad", &lc.covered_node_min_rotation_rad, "... or turned this much"),
          yaml::Bind("submap_half_travel_m", &lc.submap_half_travel_m, "the submap holds the candidate's neighbours within this much driving on each side"),
          yaml::Bind("submap_max_nodes", &lc.submap_max_nodes, "scans in a submap at most"),
          yaml::Bind("window_translation_m", &lc.window_translation_m, "search half-width right after a closure"),
          yaml::Bind("window_rotation_rad", &lc.window_rotation_rad, "search half-angle right after a closure"),
          yaml::Bind("drift_translation_per_m", &lc.drift_translation_per_m, "the half-width grows by this per metre driven since the last closure"),
          yaml::Bind("drift_rotation_rad_per_m", &lc.drift_rotation_rad_per_m, "the half-angle grows by this per metre driven since the last closure"),
          yaml::Bind("window_from_graph", &lc.window_from_graph, "... the driving counted from the candidate through the pose graph instead (a closed loop a shortcut)"),
          yaml::Bind("max_window_translation_m", &lc.max_window_translation_m, "cap of the search half-width"),
          yaml::Bind("max_window_rotation_rad", &lc.max_window_rotation_rad, "cap of the search half-angle"),
          yaml::Bind("lost_min_failed_registrations", &lc.lost_min_failed_registrations, "a robot that failed to register this many scans since its last closure ..."),
          yaml::Bind("lost_max_window_translation_m", &lc.lost_max_window_translation_m, "... may search up to this half-width (0: never beyond max_window_translation_m)"),
          yaml::Bind("lost_min_contradiction_ratio", &lc.lost_min_contradiction_ratio, "a registration also counts as failed there when more than this fraction of its returns contradict the map (0: failed ones only; needs the localizer's contradiction check, which runs with its guard) ..."),
          yaml::Bind("lost_max_inlier_ratio", &lc.lost_max_inlier_ratio, "... while ICP matched less than this fraction of the scan"),
          yaml::Bind("probe_when_lost", &lc.probe_when_lost, "a lost robot searches for loops from its scans that fail to register too (probe nodes, never in the map)"),
          yaml::Bind("wide_steps", &lc.wide_steps, "a window wider than this many coarse steps is first searched at steps of this fraction of it (0: one level)"),
          yaml::Bind("min_inlier_ratio", &lc.min_inlier_ratio, "a match is accepted with at least this fraction of the scan matched ..."),
          yaml::Bind("max_rms_m", &lc.max_rms_m, "... a point-to-line RMS of at most this ..."),
          yaml::Bind("min_score", &lc.min_score, "... and a correlative score (0..1) of at least this"),
          yaml::Bind("max_match_sigma_m", &lc.max_match_sigma_m, "... and a translational sigma of at most this along its weakest direction (corridors slide)"),
          yaml::Bind("max_free_space_conflict_ratio", &lc.max_free_space_conflict_ratio, "... and at most this fraction of either side's returns inside space the other saw free (0: off)"),
          yaml::Bind("free_space_margin_m", &lc.free_space_margin_m, "... counting returns this far in front of the other's return on their bearing"),
          yaml::Bind("wide_candidates", &lc.wide_candidates, "a wide window searches the submaps of this many candidates at most, nearest first"),
          yaml::Bind("wide_candidate_spacing_m", &lc.wide_candidate_spacing_m, "... each this far at least from those taken"),
          yaml::Bind("retry_min_correction_m", &lc.retry_min_correction_m, "a closure that moves older nodes more than this has them search for loops again (0: off)"),
          yaml::Bind("retry_spacing_m", &lc.retry_spacing_m, "... one every this much of their driving"),
          yaml::Bind("prior_window_fraction", &lc.prior_window_fraction, "the search's prior towards the guess has this fraction of the window as sigma"),
          yaml::Bind("odometry_sigma_translation_m", &lc.odometry_sigma_translation_m, "uncertainty of tracking's motion between two consecutive graph nodes"),
          yaml::Bind("odometry_sigma_rotation_rad", &lc.odometry_sigma_rotation_rad, "... its heading"),
          yaml::Bind("loop_sigma_translation_m", &lc.loop_sigma_translation_m, "uncertainty of a loop match"),
          yaml::Bind("loop_sigma_rotation_rad", &lc.loop_sigma_rotation_rad, "... its heading"),
          yaml::Bind("wheel_sigma_translation_per_m", &lc.wheel_sigma_translation_per_m, "wheel odometry edge between consecutive nodes: translation sigma per metre of the step (0: no such edges)"),
          yaml::Bind("wheel_sigma_rotation_per_m", &lc.wheel_sigma_rotation_per_m, "wheel odometry edge: rotation sigma per metre of the step"),
          yaml::Bind("wheel_sigma_rotation_per_rad", &lc.wheel_sigma_rotation_per_rad, "wheel odometry edge: rotation sigma per radian turned"),
          yaml::Bind("wheel_min_sigma_translation_m", &lc.wheel_min_sigma_translation_m, "wheel odometry edge: smallest translation sigma"),
          yaml::Bind("wheel_min_sigma_rotation_rad", &lc.wheel_min_sigma_rotation_rad, "wheel odometry edge: smallest rotation sigma"),
          yaml::Bind("weak_direction_ratio", &lc.weak_direction_ratio, "a match whose weakest direction has less than this fraction of its strongest's point information keeps only that fraction of the loop edge's information along it (corridors; 0: off)"),
          yaml::Bind("tracking_weak_direction_ratio", &lc.tracking_weak_direction_ratio, "the same for tracking's edges, from its registration (0: isotropic)"),
          yaml::Bind("loop_robust_scale", &lc.loop_robust_scale, "Cauchy kernel scale of loop edges in sigmas (0: plain least squares)"),
          yaml::Bind("rebuild_min_correction_m", &lc.rebuild_min_correction_m, "rebuild the map when a correction moved some pose more than this ..."),
          yaml::Bind("rebuild_min_correction_rad", &lc.rebuild_min_correction_rad, "... or turned it more than this"),
          yaml::Bind("rebuild_radius_m", &lc.rebuild_radius_m, "... counting only poses within this of a robot's current position (0: all)"),
          yaml::Bind("rebuild_max_range_m", &lc.rebuild_max_range_m, "a rebuild during the run integrates returns up to this range only (0: integration.max_range_m)"),
          yaml::Bind("rebuild_local_m", &lc.rebuild_local_m, "... and only scans taken within this of a robot (0: all); the map is rebuilt whole at the end"),
          yaml::Bind("rebuild_every_m", &lc.rebuild_every_m, "... at most once per this much driving of a robot (a rebuild integrates every scan again)"),
          yaml::Bind("rebuild_free_band_m", &lc.rebuild_free_band_m, "... and only the cells within this in front of each return (0: whole rays)"),
          yaml::Bind("apply_min_correction_m", &lc.apply_min_correction_m, "a correction leaving every node near the robots within this of the grid is not applied to tracking (m)"),
          yaml::Bind("apply_min_correction_rad", &lc.apply_min_correction_rad, "... and within this heading (rad)"),
       }},
      {"refinement",
       {
          yaml::Bind("enabled", &rf.enabled, "after the last scan, match every pose against the poses near it and optimize the graph once more (needs loop_closure)"),
          yaml::Bind("radius_m", &rf.radius_m, "a pose's partners lie within this of it ..."),
          yaml::Bind("max_pairs_per_node", &rf.max_pairs_per_node, "... at most this many, the nearest"),
          yaml::Bind("partner_spacing_nodes", &rf.partner_spacing_nodes, "... skipping partners of one robot fewer than this many nodes from one taken (0: off)"),
          yaml::Bind("submap_half_nodes", &rf.submap_half_nodes, "a partner's submap: its scan and this many of its robot's scans on each side"),
          yaml::Bind("max_points", &rf.max_points, "scan points per match at most, evenly subsampled"),
          yaml::Bind("min_inlier_ratio", &rf.min_inlier_ratio, "a match is accepted with at least this fraction of the scan matched ..."),
          yaml::Bind("max_rms_m", &rf.max_rms_m, "... and a point-to-line RMS of at most this"),
          yaml::Bind("sigma_translation_m", &rf.sigma_translation_m, "uncertainty of a match edge"),
          yaml::Bind("sigma_rotation_rad", &rf.sigma_rotation_rad, "... its heading"),
          yaml::Bind("robust_scale", &rf.robust_scale, "Cauchy kernel scale of match edges in sigmas (0: plain least squares)"),
       }},
      {"occupancy",
       {
          yaml::Bind("min_weight", &c->occupancy.min_weight, "cells with less weight stay unknown in the exported grid"),
       }},
      {"footprint",
       {
          yaml::Bind("margin_m", &c->footprint.margin_m, "beams ending this close in front of another robot count as hitting it"),
          yaml::Bind("robot_half_size_m", &c->robot_half_size_m, "half-size of each robot's square footprint"),
       }},
  };
}

}  // namespace

void ReadConfigSections(yaml::MapReader& root, slam::SlamConfig* config) {
  yaml::ReadSections(root, Sections(config));
}

void ApplyConfigYaml(const std::string& yaml_text, slam::SlamConfig* config, const std::string& source) {
  const YAML::Node node = yaml::LoadYamlText(source, yaml_text);
  if (node.IsNull()) return;
  yaml::MapReader root(source, node, "");
  ReadConfigSections(root, config);
  root.finish("unknown section");
  if (const std::string why = config->validate(); !why.empty()) throw std::runtime_error(source + ": " + why);
}

slam::SlamConfig LoadConfigFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open config file " + path);
  std::stringstream text;
  text << in.rdbuf();
  slam::SlamConfig config;
  ApplyConfigYaml(text.str(), &config, path);
  return config;
}

std::string ConfigToYaml(const slam::SlamConfig& config) {
  slam::SlamConfig copy = config;
  std::string out = "# tsdslam SLAM settings. Every key is optional: a missing key keeps its default.\n";
  for (const yaml::Section& section : Sections(&copy)) out += "\n" + section.name + ":\n" + yaml::WriteBindings(section.bindings);
  return out;
}

}  // namespace tsdslam::io
