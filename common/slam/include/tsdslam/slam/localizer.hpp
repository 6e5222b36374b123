#pragma once
// Per-robot localization (the paper's ThreadLocalize step, Algorithm 1 lines 2-4): predict the
// pose from odometry, raycast a virtual scan from the map there, register the real scan against
// it, and decide whether the scan should be integrated. Reads the map only.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "tsdslam/slam/correlative.hpp"
#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/slam/raycaster.hpp"
#include "tsdslam/slam/registration.hpp"
#include "tsdslam/slam/scan.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::slam {

struct LocalizerConfig {
  RaycastConfig raycast;
  RegistrationConfig registration;
  /// Pre-alignment before ICP; its window when the scan brings odometry.
  CorrelativeConfig correlative;
  bool use_correlative = true;
  /// With an odometry prediction: ICP from the prediction first, and the correlative search
  /// only when that registration is judged failed or matches less than
  /// icp_first_min_inlier_ratio of the scan's points. Faster, but less accurate on keyframe logs
  /// (docs/benchmarks.md), so off by default.
  bool icp_first = false;
  double icp_first_min_inlier_ratio = 0.7;
  /// ... and on by itself for a stream whose scans come at most this far apart (a running mean
  /// of the intervals: 10 Hz or faster; 0: never): between such scans the robot moves a few
  /// centimetres, well inside ICP's basin, and the search mostly confirms the prediction at the
  /// cost of about half of a localization. Keyframe logs (scans seconds apart) are unaffected.
  double icp_first_max_interval_s = 0.1;
  /// Check of the search against the prediction (with odometry): when the searched pose lies
  /// more than prediction_check_min_sigma prior sigmas from the prediction (0: always), ICP
  /// also runs from the prediction and the result with the larger inliers - weight * (squared
  /// sigmas from the prediction) wins (weight 0 disables). The search can snap to a poorer fit
  /// 0.3 m away from a right prediction, which then wrecks the run; gated at 1 or 2 sigma the
  /// check scored worse on intel and aces, so by default it runs after every search.
  double prediction_check_weight = 1.0;
  double prediction_check_min_sigma = 0.0;
  /// With an odometry prediction, a registration whose translational information along its
  /// weakest direction is below this fraction of its strongest direction's (a corridor) keeps
  /// its correction along that direction only in proportion (HoldWeakDirection; 0: off): the
  /// odometry decides what the scene leaves open. Off by default: it removes tracking's
  /// shrinking of the motion along a corridor, but with loop closure it scored no better over
  /// the moved frames of infinite-corridor and worse on intel and aces.
  double weak_direction_ratio = 0.0;
  /// Its window without odometry (the motion since the last scan is then unknown).
  double no_odometry_window_translation_m = 0.8;
  double no_odometry_window_rotation_rad = 0.45;
  /// Lost: after lost_after_failed_scans failed registrations in a row (0: never) the search
  /// window widens to this, and both stages' priors to its half-widths: a robot whose heading
  /// slipped past the usual window is off by an angle no motion model accounts for, and searching
  /// from the odometry again and again finds nothing (`ctest -R HeadingSlip`: at 6, slips of 25
  /// and 45 deg are found again; at 0 the robot stays lost). What the wide search finds still
  /// passes the guard and, being far from the prediction, re-joins before it is written
  /// (TrackerConfig::rejoin_min_correction_*). Off by default: outdoors (freiburg-campus) it
  /// snaps to wrong places, 8 - 25 m mean relation error against 0.40 m without it.
  int lost_after_failed_scans = 0;
  double lost_window_translation_m = 1.0;
  double lost_window_rotation_rad = 0.8;
  /// ... and its match is taken only when ICP matched at least this fraction of the scan: a
  /// search that wide finds some fit almost anywhere, outdoors above all.
  double lost_min_inlier_ratio = 0.7;
  /// Uncertainty of the prediction without odometry (both stages' priors).
  double no_odometry_sigma_translation_m = 0.5;
  double no_odometry_sigma_rotation_rad = 0.3;
  /// Range denoising of the scan before matching (SmoothRanges; 0 disables).
  int smoothing_half_window_beams = 3;
  double smoothing_max_residual_m = 0.02;
  /// Scan end points beyond this are not matched (as in ohm_tsd_slam, docs/design.md).
  double match_max_range_m = 30.0;
  /// The virtual scan covers the sensor's field of view widened by this on each side (capped at
  /// a full circle), so that a turn between scans still finds model points.
  double model_fov_margin_rad = 0.35;
  /// The virtual scan's beams are at most this far apart.
  double model_max_increment_rad = 0.00873;  // 0.5 deg
  /// ... and at least this far apart: a denser sensor (a 1081-beam Hokuyo) is matched against a
  /// model of half as many rays, which halves the raycast; every model hit carries its surface
  /// normal, so point-to-line matching needs no model ray per sensor beam. Logs with beams
  /// 0.5 deg or more apart are unaffected.
  double model_min_increment_rad = 0.00873;
  /// At most this many scan points enter ICP (evenly subsampled; 0: all). Logs with up to 361
  /// beams are unaffected; a 1081-beam scan is matched with every third point.
  int match_max_points = 400;
  /// Use the odometry in the scans for the prediction when present.
  bool use_odometry = true;
  /// Integrate only after this much motion since the last integrated scan (as in ohm_tsd_slam:
  /// 0.05 m, sin(dphi) 0.03).
  double integrate_min_translation_m = 0.05;
  double integrate_min_rotation_rad = 0.03;

  /// With an odometry prediction, a scan whose registration failed is still integrated at the
  /// prediction unless more than guard_max_contradiction_ratio of its returns contradict the
  /// map there, so that where registration fails for a stretch the map still grows along the
  /// robot's path (what it changes on aces: docs/benchmarks.md).
  bool integrate_unregistered = true;

  /// A return that ends more than contradiction_margin_m in front of the surface the map
  /// predicts on its bearing, in a cell the map has seen free, contradicts observed free space.
  double contradiction_margin_m = 0.3;
  /// A failed registration is dead-reckoned (integrate_unregistered) only up to this fraction of
  /// contradicting returns; the guard below does not use it. A robot whose heading slipped 25 deg
  /// predicts its first scan after the slip with 44 % of its returns contradicting the map: at
  /// 0.45 that scan was drawn in, a rotated copy of the room (`ctest -R HeadingSlips`). Offline, on
  /// intel, aces and csail-raw, no failed registration is dead-reckoned at 0.45 or at 0.3.
  double guard_max_contradiction_ratio = 0.3;

  /// Registration guard (the paper's Section 6.2: a LIDAR tilted towards the floor), on by
  /// default. It does not act on the contradiction ratio alone: real clutter contradicts as many
  /// returns as a tilted LIDAR does. What sets a tilted scan plane apart is that it meets the
  /// floor on a line that moves with the robot. The guard counts phantoms: contradicting returns
  /// whose beam has kept its range (within phantom_range_tolerance_m) since a reference scan,
  /// although the reference end point, seen from here, lies more than phantom_min_offset_m +
  /// phantom_odometry_error * (travel since the reference) off the surface the scan now shows
  /// around the return. A fixed surface would still pass through it: a wall parallel to the
  /// motion keeps its ranges, but also its place. Motion comes from the scans' odometry when
  /// they carry it, so that registration errors do not look like motion; a beam's reference
  /// restarts when its range changes and after 2 to 3.2 m of travel. Only phantoms on surfaces
  /// at least phantom_min_width_m wide count (another robot or a person keeping pace in front
  /// of the sensor moves with it too). Evidence accumulates per scan: evidence = max(0,
  /// evidence + min(phantom_ratio, guard_phantom_cap) - guard_phantom_bias), so that at least
  /// three scans in a row must show phantoms. Above guard_suspend_evidence the robot is
  /// suspended: nothing is integrated, and a scan that is not clean is reported as a failed
  /// registration (registration.failure "guard: ..."; the server then reports the robot lost)
  /// with the pose at the odometry prediction. Clean: registered, phantoms of any width on at
  /// most guard_phantom_bias of the returns, at most guard_resume_max_contradiction_ratio of
  /// them contradicting. Integration resumes after guard_resume_scans clean scans in a row
  /// (guard_resume_scans 0 disables the guard).
  ///
  /// Why phantoms and not the contradiction ratio: cluttered rooms contradict a larger share of
  /// their returns (furniture, glass, people) than a LIDAR pitched towards the floor does, so no
  /// threshold on the ratio tells the two apart; a phantom moves with the sensor, clutter does
  /// not. The width condition keeps a robot or person keeping pace ahead from counting, and the
  /// bias keeps isolated noisy scans from accumulating. tests/slam/test_localizer.cpp
  /// (Localizer.Guard*) asserts the floor stays out of the map with the guard and gets in
  /// without; ctest -R TiltedLidar runs the fault through the server.
  int guard_resume_scans = 10;
  double guard_phantom_bias = 0.025;
  double guard_phantom_cap = 0.08;
  double guard_suspend_evidence = 0.12;
  double guard_resume_max_contradiction_ratio = 0.2;
  double phantom_range_tolerance_m = 0.05;
  double phantom_min_offset_m = 0.1;
  double phantom_odometry_error = 0.15;
  double phantom_min_width_m = 1.0;

  /// Empty when valid (registration and correlative parts included), else the reason.
  std::string validate() const;
};

/// The scan as matching sees it: ranges denoised along surfaces (SmoothRanges with the
/// config's smoothing settings; the scan itself when smoothing is off).
LaserScan SmoothedForMatching(const LaserScan& scan, const LocalizerConfig& config);
/// The end points that enter matching: returns of `smoothed` up to match_max_range_m, evenly
/// subsampled to at most match_max_points (0: all).
std::vector<Eigen::Vector2d> MatchPoints(const LaserScan& smoothed, const LocalizerConfig& config);

struct LocalizeResult {
  Pose2 T_map_sensor;          // the best estimate, never NaN
  Pose2 T_map_sensor_guess;    // the prediction registration started from
  Registration registration;   // registration.accepted false when judged failed
  CorrelativeResult prealignment;
  bool seeded = false;         // the map was empty: this scan seeds it at the start pose
  bool integrate = false;      // the caller should integrate this scan at T_map_sensor
  /// Registration failed but the scan is integrated at the prediction (integrate_unregistered).
  bool dead_reckoned = false;
  /// Fraction of the returns that contradict observed free space (see the guard above); computed
  /// only when the guard is on or a failed registration may be dead-reckoned, NaN otherwise.
  double contradiction_ratio = std::numeric_limits<double>::quiet_NaN();
  /// Fraction of the returns that are phantoms (contradicting returns that moved with the
  /// sensor, see the guard above); computed only when the guard is on, NaN otherwise.
  double phantom_ratio = std::numeric_limits<double>::quiet_NaN();
  /// The guard holds integration back: the robot is suspended (see the guard above). While
  /// suspended, a scan that is not clean also has registration.accepted false (failure
  /// "guard: ...") and T_map_sensor at the prediction.
  bool guarded = false;
};

class Localizer {
 public:
  /// Throws std::invalid_argument with the reason when the config is not valid.
  Localizer(const LocalizerConfig& config, const Pose2& T_map_sensor_start);

  /// Localizes one scan against the grid (read only). Scans must come in time order.
  LocalizeResult localize(const TsdGrid& grid, const LaserScan& scan);

  /// Overrides the pose (re-localization from a given pose); the next scan predicts from it.
  void setPose(const Pose2& T_map_sensor);
  const Pose2& pose() const { return T_map_sensor_; }
  /// Carries the pose and the last integrated pose into another frame of the map (T_new_old).
  void moveFrame(const Pose2& T_new_old);
  /// Records that the caller integrated the last scan at T_map_sensor (for motion gating).
  void markIntegrated(const Pose2& T_map_sensor) { last_integrated_ = T_map_sensor; }

 private:
  ScanGeometry modelGeometry(const ScanGeometry& sensor) const;
  /// Fraction of the returns (of `returns` counted by the contradiction check) among the
  /// contradicting beams that are phantoms on surfaces at least phantom_min_width_m wide (those
  /// of any width to *any_width_ratio), then restarts the beam references that changed.
  /// T_frame_sensor: the sensor's pose in the odometry frame (in_odometry) or the map.
  double phantomRatio(const LaserScan& scan, const Pose2& T_frame_sensor, bool in_odometry,
                      const std::vector<int>& contradicting, int returns, double* any_width_ratio);
  void resetPhantomTracks();

  LocalizerConfig config_;
  Pose2 T_map_sensor_;
  std::optional<Pose2> last_odom_;
  std::optional<Pose2> last_integrated_;
  std::optional<double> last_stamp_s_;
  double mean_interval_s_ = -1.0;  // running mean of the scan intervals (< 0: none yet)
  int failed_in_row_ = 0;          // registrations failed in a row (lost_after_failed_scans)
  // Guard state.
  bool suspended_ = false;
  double phantom_evidence_ = 0.0;
  int clean_scans_needed_ = 0;  // while suspended: clean scans still needed before integrating
  std::vector<int> contradicting_;  // scratch: the beams of the last scan that contradict the map
  // Per beam, where its present range was first seen: the end point and the sensor position in
  // the frame of tracks_in_odometry_ (odometry or map); range NaN: no reference.
  struct BeamTrack {
    float range_m = std::numeric_limits<float>::quiet_NaN();
    float x = 0.0f, y = 0.0f;                 // end point
    float sensor_x = 0.0f, sensor_y = 0.0f;   // sensor position then
  };
  std::vector<BeamTrack> tracks_;
  bool tracks_in_odometry_ = false;
  double tracked_angle_min_rad_ = 0.0, tracked_angle_increment_rad_ = 0.0;
  std::vector<float> beam_cos_, beam_sin_;  // of the tracked geometry's beams
};

}  // namespace tsdslam::slam
