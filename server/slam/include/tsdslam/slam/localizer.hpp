#pragma once
// Per-robot localization (the paper's ThreadLocalize step, Algorithm 1 lines 2-4): predict the
// pose from odometry, raycast a virtual scan from the map there, register the real scan against
// it, and decide whether the scan should be integrated. Reads the map only.

#include <limits>
#include <optional>
#include <string>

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
  /// icp_first_min_inlier_ratio of the scan's points. About 1.6x faster localization, but on
  /// intel 0.077 m instead of 0.063 m (mean over shifted frames), so off by default.
  bool icp_first = false;
  double icp_first_min_inlier_ratio = 0.7;
  /// Check of the search against the prediction (with odometry): when the searched pose lies
  /// more than prediction_check_min_sigma prior sigmas from the prediction (0: always), ICP
  /// also runs from the prediction and the result with the larger inliers - weight * (squared
  /// sigmas from the prediction) wins (weight 0 disables). The search can snap to a poorer fit
  /// 0.3 m away from a right prediction (intel scan 105 in a frame shifted by 1 cm), which then
  /// wrecks the run. Means over five shifted frames when it came in: intel 0.54 m (one frame
  /// lost) -> 0.074 m, aces 1.34 m -> 1.23 m; gating it at 1 or 2 sigma did worse on both.
  double prediction_check_weight = 1.0;
  double prediction_check_min_sigma = 0.0;
  /// Its window without odometry (the motion since the last scan is then unknown).
  double no_odometry_window_translation_m = 0.8;
  double no_odometry_window_rotation_rad = 0.45;
  /// Uncertainty of the prediction without odometry (both stages' priors).
  double no_odometry_sigma_translation_m = 0.5;
  double no_odometry_sigma_rotation_rad = 0.3;
  /// Range denoising of the scan before matching (SmoothRanges; 0 disables).
  int smoothing_half_window_beams = 3;
  double smoothing_max_residual_m = 0.02;
  /// Scan end points beyond this are not matched (seed code: 30 m).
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
  /// Integrate only after this much motion since the last integrated scan (seed code: 0.05 m,
  /// sin(dphi) 0.03).
  double integrate_min_translation_m = 0.05;
  double integrate_min_rotation_rad = 0.03;

  /// With an odometry prediction, a scan whose registration failed is still integrated at the
  /// prediction unless more than guard_max_contradiction_ratio of its returns contradict the
  /// map there (on aces 2.3 m -> 1.9 m, mean over shifted frames; intel never fails).
  bool integrate_unregistered = true;

  /// Registration guard (the paper's Section 6.2: a LIDAR tilted towards the floor). A return
  /// that ends more than contradiction_margin_m in front of the surface the map predicts on its
  /// bearing contradicts observed free space. When more than guard_max_contradiction_ratio of
  /// the returns do, nothing is integrated until guard_resume_scans clean scans in a row (0, the
  /// default, disables the guard: on the intel log, real clutter contradicts up to ~0.6 of a
  /// scan's returns, so a threshold that catches a tilted LIDAR early also starves the map).
  double contradiction_margin_m = 0.3;
  double guard_max_contradiction_ratio = 0.45;
  int guard_resume_scans = 0;

  std::string validate() const;
};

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
  /// The guard holds integration back (this scan contradicts the map, or too few clean scans
  /// have followed one that did).
  bool guarded = false;
};

class Localizer {
 public:
  Localizer(const LocalizerConfig& config, const Pose2& T_map_sensor_start);

  /// Localizes one scan against the grid (read only). Scans must come in time order.
  LocalizeResult localize(const TsdGrid& grid, const LaserScan& scan);

  /// Overrides the pose (re-localization from a given pose); the next scan predicts from it.
  void setPose(const Pose2& T_map_sensor);
  const Pose2& pose() const { return T_map_sensor_; }
  /// Records that the caller integrated the last scan at T_map_sensor (for motion gating).
  void markIntegrated(const Pose2& T_map_sensor) { last_integrated_ = T_map_sensor; }

 private:
  ScanGeometry modelGeometry(const ScanGeometry& sensor) const;

  LocalizerConfig config_;
  Pose2 T_map_sensor_;
  std::optional<Pose2> last_odom_;
  std::optional<Pose2> last_integrated_;
  int clean_scans_needed_ = 0;  // guard: clean scans still needed before integrating again
};

}  // namespace tsdslam::slam
