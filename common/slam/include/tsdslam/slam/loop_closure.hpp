#pragma once
// Loop closure over the one shared TSD map (beyond the paper, whose single map only ever grows
// from the poses tracking gave it, so drift around a loop leaves doubled walls). Every
// integrated scan becomes a node of a pose graph, chained by the relative motion tracking
// measured and, when the scans carry it, by the wheel odometry's (a lost robot's failed scans
// become probe nodes too, see probe_when_lost); a new node is matched against a small submap
// built from the scans around an older node that lies near it (same robot after a long drive, or another robot), with a wide
// correlative search and ICP, and an accepted match becomes a robust loop edge. The submap is
// the neighbours' scan points with normals, rendered as a virtual scan from the guess (a
// z-buffer per ray), so a candidate costs microseconds to build. The search window grows with
// the driving between the two nodes through the graph (a closed loop a shortcut); a wide window
// tries the submaps of several candidates; a match must not put either side's returns inside
// space the other saw free. After the graph is optimized the shared map is rebuilt from the
// corrected poses.
//
// On by default in tsdslam-offline (--no-loop-closure: tracking alone) and in the server (its
// global SLAM thread). A correction that moves the map around the robots rigidly (the best 2D rigid fit of
// the nearby nodes, from where they were integrated to where the graph now puts them, leaves
// them within rebuild_min_correction_*) moves the grid's frame instead: tracking goes on in the
// grid, the graph's poses are the grid's carried by that transform (the "loop closure:" line of
// tsdslam-offline counts the rebuilds). Otherwise the map is rebuilt, locally during the run
// (the scans taken within rebuild_local_m of a robot, returns up to rebuild_max_range_m, only a
// band in front of each return): tracking needs a consistent map around the robot; the whole
// map is rebuilt at the end when a map is wanted (finish()). After the last scan,
// RefinementConfig adds dense short matches between all nearby poses and optimizes once more.
// A long first loop (aces: 150 m) comes back metres off, hence the wide two-level search.
// Accuracy and cost with and without loop closure: docs/benchmarks.md.

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "tsdslam/slam/raycaster.hpp"
#include "tsdslam/slam/scan.hpp"

#include "tsdslam/slam/correlative.hpp"
#include "tsdslam/slam/pose_graph.hpp"
#include "tsdslam/slam/registration.hpp"

namespace tsdslam::slam {

struct LoopClosureConfig {
  bool enabled = true;
  /// Candidates: older nodes whose estimated position lies within this of the new node, plus
  /// the search window (drift since the last closure widens both).
  double search_radius_m = 2.0;
  /// A node of the same robot is a candidate only after this much driving since it.
  double min_travel_m = 10.0;
  /// Attempt a closure for a robot after at most every this much driving.
  double attempt_every_m = 0.5;
  /// An integrated scan becomes a node only this far (or this much turned) from its robot's last
  /// node: a fast stream integrates every few centimetres, and a node every scan would only
  /// repeat its neighbours in the graph, the rebuilds and the published map.
  double node_min_travel_m = 0.2;
  double node_min_rotation_rad = 0.1;
  /// Revisits: a node made within covered_radius_m and covered_rotation_rad of an older node of
  /// any robot that keeps its scan (graph poses; not the node's own stretch of driving) is
  /// covered. It keeps its place in the graph (pose, edges, loops, the trajectory through it)
  /// but lets its scan, cloud and points go once its robot has driven release_after_travel_m
  /// past it (its own loop search and the retries are done by then): the older node serves
  /// that place in submaps, map rebuilds and refinement. The scans kept then follow the area
  /// mapped rather than the time driven: a node keeps about 0.6 KB instead of its scan's 20 -
  /// 60 KB, and the rebuilds do not grow with the hours the robots patrol. A changed place
  /// keeps the older view on a rebuild. Probes let their scans go too, after the same driving.
  /// 0: every node keeps its scan.
  double covered_radius_m = 0.0;
  double covered_rotation_rad = 0.35;
  double release_after_travel_m = 6.0;
  /// While a robot's last node is covered, its next node comes only this far (or this much
  /// turned) from it: on mapped ground a node mostly carries the trajectory and a loop attempt.
  double covered_node_min_travel_m = 1.0;
  double covered_node_min_rotation_rad = 0.5;
  /// Submap: the candidate's neighbours within this much driving on each side.
  double submap_half_travel_m = 3.0;
  int submap_max_nodes = 21;
  /// Search window half-widths: base plus drift_per_m times the driving since the robot's last
  /// closure (or through the graph, window_from_graph), capped.
  double window_translation_m = 0.4;
  double window_rotation_rad = 0.15;
  double drift_translation_per_m = 0.04;
  double drift_rotation_rad_per_m = 0.004;
  /// ... the driving counted from the candidate through the pose graph instead (along the
  /// robots' paths, a closed loop a shortcut): the middle of a loop just closed is as uncertain
  /// as before, although the robot closed a loop a moment ago.
  bool window_from_graph = true;
  double max_window_translation_m = 3.0;
  double max_window_rotation_rad = 0.35;
  /// ... unless tracking failed to register at least lost_min_failed_registrations scans since
  /// the robot's last closure: a robot coming back to mapped ground with more drift than the cap
  /// (aces with every second scan, `ctest -R AcesEverySecondScan`) contradicts the map there and
  /// fails to register; its window may then grow to lost_max_window_translation_m (0: never).
  int lost_min_failed_registrations = 2;
  double lost_max_window_translation_m = 4.5;
  /// A registration also counts as failed here when ICP matched less than
  /// lost_max_inlier_ratio of the scan while more than lost_min_contradiction_ratio of its
  /// returns contradict the map's free space (the localizer's contradiction check, which runs
  /// with its registration guard): back on mapped ground with drift, ICP can settle on a poor fit
  /// instead of failing (0: failed registrations only). Only the window's cap changes, so runs
  /// whose windows never reach the cap are unchanged.
  double lost_min_contradiction_ratio = 0.5;
  double lost_max_inlier_ratio = 0.35;
  /// A lost robot (as above) searches for loops from its scans that fail to register too: each
  /// becomes a probe node at the prediction, chained to the last node by the motion, matched
  /// against the submaps around older nodes but never integrated nor part of a submap, so that a
  /// closure can bring the robot back before tracking recovers by itself (on aces a run of
  /// scans back at the start of the first loop fails to register, and without probes stays
  /// off until a later scan closes the loop; `ctest -R Accuracy.Aces$`).
  bool probe_when_lost = true;
  /// A window wider than this many coarse steps of the correlative search is searched first at
  /// steps of this fraction of it, then at the usual steps around the best pose (0: one level).
  int wide_steps = 12;
  /// Acceptance of a match.
  double min_inlier_ratio = 0.35;
  double max_rms_m = 0.035;
  double min_score = 0.15;  // correlative score in [0, 1] (a submap of a few scans scores low)
  /// ... and the match's translational sigma along its weakest direction (from the ICP
  /// information) at most this: a corridor match slides along the corridor.
  double max_match_sigma_m = 0.004;
  /// ... and the two sides must not see through each other: a match is refused when more than
  /// this fraction of the new scan's points (or of a submap scan's) that the other scan can
  /// judge lie more than free_space_margin_m in front of the other scan's return on their
  /// bearing, inside space it saw free (CountFreeSpaceConflicts, against each submap scan and
  /// back). A corridor alias lines the walls up but puts the corridor's ends and side openings
  /// where the other scan saw through (0 turns the check off).
  double max_free_space_conflict_ratio = 0.3;
  double free_space_margin_m = 0.3;
  /// A wide window (see wide_steps) searches the submaps of up to this many candidates, the
  /// nearest eligible node first and then the next nearest at least wide_candidate_spacing_m
  /// from those taken: after a long drive the nearest node to the guess is often not the one
  /// near the true place. The best accepted match wins.
  int wide_candidates = 4;
  double wide_candidate_spacing_m = 3.0;
  /// A closure that moves older nodes more than this (0: off) has them search for loops again,
  /// one every retry_spacing_m of their driving: the middle of a long loop, pulled near its true
  /// place, can then meet the map it crossed before (its own attempts there were out of reach).
  double retry_min_correction_m = 1.0;
  double retry_spacing_m = 2.0;  // > 0; the retry needs window_from_graph
  /// Prior of the search towards the guess: this fraction of the window as sigma.
  double prior_window_fraction = 0.5;
  /// Uncertainty of the edges: tracking's relative motion per node step, and a loop match.
  double odometry_sigma_translation_m = 0.05;
  double odometry_sigma_rotation_rad = 0.01;
  double loop_sigma_translation_m = 0.05;
  double loop_sigma_rotation_rad = 0.01;
  /// Wheel odometry as a second edge between consecutive nodes, when the scans carry it (ICP's
  /// prior towards the prediction barely counts against hundreds of matched points). Its sigma
  /// grows with the step: translation wheel_sigma_translation_per_m * step length (at least
  /// wheel_min_sigma_translation_m), rotation wheel_sigma_rotation_per_m * step length +
  /// wheel_sigma_rotation_per_rad * |turn| (at least wheel_min_sigma_rotation_rad).
  /// wheel_sigma_translation_per_m 0 turns the edges off. Tracking's own motion between
  /// keyframes is not much better than the odometry's, so the graph should not trust it alone;
  /// 0.12 per metre scored best of 0.08, 0.12 and 0.18 over moved frames of intel and aces
  /// (`deploy/shifted-frames.sh NAME --frames 12 --config F`).
  double wheel_sigma_translation_per_m = 0.12;
  double wheel_sigma_rotation_per_m = 0.02;
  double wheel_sigma_rotation_per_rad = 0.005;
  double wheel_min_sigma_translation_m = 0.01;
  double wheel_min_sigma_rotation_rad = 0.005;
  /// A match in a corridor fixes the pose across it, barely along it: when the point information
  /// of its weakest translation direction is below this fraction of its strongest direction's,
  /// the loop edge keeps only that fraction of loop_sigma_translation_m's information along the
  /// weak direction (0: every loop edge isotropic). Tracking's edges then hold the nodes along
  /// the corridor instead of each match pulling its node by its own guess (`ctest -R
  /// ACorridorMatchHoldsItsNode`, `ctest -R CsailRawAgrees`).
  double weak_direction_ratio = 0.05;
  /// The same for tracking's edges, from its registration's information (0: isotropic), when
  /// the wheel odometry's edge is there to decide the motion along a corridor (without one the
  /// edge stays isotropic). Scan-to-map matching along a corridor falls short of the true
  /// motion (aces' relations ten scans apart down its corridors). At 1 every tracking edge is
  /// shaped by its registration, which scored best on aces' moved frames of 0.05, 0.2, 0.4 and 1.
  double tracking_weak_direction_ratio = 1.0;
  /// Cauchy kernel scale of loop edges, in sigmas.
  double loop_robust_scale = 3.0;
  /// Rebuild the map when the optimization moved some node more than this. With the wheel
  /// odometry's edges a closure moves many nodes a little; these thresholds rebuild far less
  /// often than 0.03 m / 0.008 rad would (docs/benchmarks.md).
  double rebuild_min_correction_m = 0.08;
  double rebuild_min_correction_rad = 0.02;
  /// A correction that leaves every node near the robots within this of where the grid holds it
  /// is not applied to tracking at all (the graph, the written trajectories and the published map
  /// take it): the map the robots track against, and so the poses they receive, keep still under
  /// the small corrections that every revisit brings; they follow once the deviation grows.
  double apply_min_correction_m = 0.0;
  double apply_min_correction_rad = 0.0;
  /// ... counting only nodes within this of a robot's current position (0: every node).
  double rebuild_radius_m = 12.0;
  /// A rebuild during the run integrates returns up to this range only (0: the integration's
  /// own), and only the scans taken within rebuild_local_m of a robot (0: all); the map is
  /// rebuilt whole at the end (finish()).
  double rebuild_max_range_m = 6.0;
  double rebuild_local_m = 12.0;
  /// ... but at most once per this much driving of a robot (a rebuild integrates every scan).
  double rebuild_every_m = 0.0;
  /// ... and only the cells within this in front of each return (IntegrationConfig::free_band_m;
  /// 0: whole rays, the free space too).
  double rebuild_free_band_m = 0.2;

  std::string validate() const;
};

/// Final refinement, once every scan is in (offline replay): each node is matched by ICP
/// against a small submap around each of the nodes nearest to it (any robot, any time, any
/// heading), and every accepted match becomes a robust edge of the pose graph, which is then
/// optimized once more. Loop closure during the run keeps tracking on a consistent map with a
/// few wide searches; this adds the dense web of short, well-overlapping matches that a
/// revisit offers (thousands on intel), which the online closures leave out (with and without:
/// `tsdslam-offline --no-refine`, docs/benchmarks.md). Needs loop_closure.enabled (the graph).
struct RefinementConfig {
  bool enabled = true;
  /// A node's partners: the nodes whose pose lies within this of its own ...
  double radius_m = 3.0;
  /// ... at most this many of them, the nearest (16 partners at 90 points cost what 8 at 180
  /// do, and score better on aces' moved frames).
  int max_pairs_per_node = 16;
  /// ... taken nearest first, skipping a partner of the same robot fewer than this many nodes
  /// from one already taken, whose submap would nearly repeat that one's (0: the nearest,
  /// whatever their overlap). At 3 the refinement tries far fewer pairs; intel then scores a
  /// little better and aces a little worse than over their moved frames (docs/benchmarks.md),
  /// so it stays off.
  int partner_spacing_nodes = 0;
  /// A partner's submap: its scan and this many of its robot's nodes on each side.
  int submap_half_nodes = 2;
  /// Scan points per match at most, evenly subsampled: 90 of intel's and aces' 180, half the
  /// work per match, which scores as 180 do.
  int max_points = 90;
  /// Acceptance of a match.
  double min_inlier_ratio = 0.5;
  double max_rms_m = 0.03;
  /// Uncertainty of a match edge, and its Cauchy kernel scale in sigmas.
  double sigma_translation_m = 0.1;
  double sigma_rotation_rad = 0.02;
  double robust_scale = 3.0;

  std::string validate() const;
};

/// A scan's end points and surface normals in the sensor frame (normals face the sensor).
struct ScanCloud {
  std::vector<Eigen::Vector2d> points_sensor;
  std::vector<Eigen::Vector2d> normals_sensor;
};

/// End points of the returns up to max_range_m, each with the normal of a line fitted through
/// its neighbours along the scan (points without a clean fit are dropped).
ScanCloud MakeScanCloud(const LaserScan& scan, double max_range_m);

/// Information of the loop edge of a match that put its node at T_map_node, over the edge's error
/// (x, y in the node's frame, theta): loop_sigma_* isotropic, but along the weakest translation
/// direction of the match's own information (ICP's, about the sensor in map axes) only the
/// fraction weak_direction_ratio says when the match is that lopsided (a corridor).
Eigen::Matrix3d LoopEdgeInformation(const Pose2& T_map_node, const Eigen::Matrix3d& match_information,
                                    const LoopClosureConfig& lc);
/// The same for any edge: sigma_* isotropic, the weak direction kept at its fraction of the
/// information when below weak_direction_ratio (0: always isotropic).
Eigen::Matrix3d WeakDirectionInformation(const Pose2& T_map_node, const Eigen::Matrix3d& match_information,
                                         double sigma_translation_m, double sigma_rotation_rad, double weak_direction_ratio);

/// How far two scans see through each other: of the points of a (its MatchPoints, placed at
/// T_map_a), those b can judge are `informed`: on a bearing where b has a return (the beam and
/// its two neighbours, the nearest counting) and not more than margin_m behind it. Those more
/// than margin_m in front of it, in space b saw free, are `conflicting`.
struct FreeSpaceConflicts {
  int conflicting = 0;
  int informed = 0;
  double ratio() const { return informed == 0 ? 0.0 : static_cast<double>(conflicting) / informed; }
};
void CountFreeSpaceConflicts(const std::vector<Eigen::Vector2d>& points_a, const Pose2& T_map_a,
                             const LaserScan& b, const Pose2& T_map_b, double margin_m,
                             FreeSpaceConflicts* counts);

/// A virtual scan of the clouds (each placed at its T_map_sensor) seen from T_map_view: for each
/// of `rays` rays over the full circle the nearest point facing the view, within max_range_m.
VirtualScan RenderClouds(const std::vector<std::pair<const ScanCloud*, Pose2>>& clouds,
                         const Pose2& T_map_view, int rays, double max_range_m);

}  // namespace tsdslam::slam
