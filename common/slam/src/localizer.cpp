#include "tsdslam/slam/localizer.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "tsdslam/slam/checked_config.hpp"
#include "tsdslam/slam/fast_math.hpp"

namespace tsdslam::slam {

std::string LocalizerConfig::validate() const {
  std::ostringstream why;
  const std::string reg = registration.validate();
  const std::string search = correlative.validate();
  if (!reg.empty()) why << "registration: " << reg;
  else if (!search.empty()) why << "correlative: " << search;
  else if (!(prediction_check_weight >= 0.0 && prediction_check_min_sigma >= 0.0)) why << "prediction_check_weight and prediction_check_min_sigma must be >= 0";
  else if (!(match_max_range_m > 0.0)) why << "match_max_range_m must be positive";
  else if (lost_after_failed_scans < 0 || !(lost_window_translation_m > 0.0) ||
           !(lost_window_rotation_rad > 0.0 && lost_window_rotation_rad <= 3.2) ||
           !(lost_min_inlier_ratio >= 0.0 && lost_min_inlier_ratio <= 1.0))
    why << "lost_after_failed_scans must be >= 0, lost_window_translation_m positive, lost_window_rotation_rad in (0, 3.2] "
           "and lost_min_inlier_ratio in [0, 1]";
  else if (smoothing_half_window_beams < 0 || !(smoothing_max_residual_m > 0.0)) why << "smoothing_half_window_beams must be >= 0 and smoothing_max_residual_m positive";
  else if (!(model_fov_margin_rad >= 0.0)) why << "model_fov_margin_rad must be >= 0";
  else if (!(contradiction_margin_m > 0.0)) why << "contradiction_margin_m must be positive";
  else if (!(guard_max_contradiction_ratio > 0.0 && guard_max_contradiction_ratio <= 1.0))
    why << "guard_max_contradiction_ratio must be in (0, 1]";
  else if (guard_resume_scans < 0) why << "guard_resume_scans must be >= 0";
  else if (!(guard_phantom_bias >= 0.0 && guard_phantom_cap > guard_phantom_bias && guard_suspend_evidence > 0.0))
    why << "guard_phantom_bias must be >= 0, guard_phantom_cap above it and guard_suspend_evidence positive";
  else if (!(guard_resume_max_contradiction_ratio >= 0.0 && guard_resume_max_contradiction_ratio <= 1.0))
    why << "guard_resume_max_contradiction_ratio must be in [0, 1]";
  else if (!(phantom_range_tolerance_m > 0.0 && phantom_min_offset_m > 0.0 && phantom_odometry_error >= 0.0 &&
             phantom_min_width_m >= 0.0))
    why << "phantom_range_tolerance_m and phantom_min_offset_m must be positive, phantom_odometry_error and "
           "phantom_min_width_m >= 0";
  else if (!(model_max_increment_rad > 0.0)) why << "model_max_increment_rad must be positive";
  else if (!(model_min_increment_rad >= 0.0 && model_min_increment_rad <= model_max_increment_rad)) why << "model_min_increment_rad outside [0, model_max_increment_rad]";
  else if (match_max_points < 0) why << "match_max_points must be >= 0";
  else if (!(raycast.max_range_m > 0.0)) why << "raycast.max_range_m must be positive";
  else if (!(icp_first_min_inlier_ratio >= 0.0 && icp_first_min_inlier_ratio <= 1.0)) why << "icp_first_min_inlier_ratio outside [0, 1]";
  else if (!(icp_first_max_interval_s >= 0.0)) why << "icp_first_max_interval_s must be >= 0";
  else if (!(weak_direction_ratio >= 0.0 && weak_direction_ratio <= 1.0)) why << "weak_direction_ratio outside [0, 1]";
  return why.str();
}

LaserScan SmoothedForMatching(const LaserScan& scan, const LocalizerConfig& config) {
  return SmoothedScan(scan, config.smoothing_half_window_beams, config.smoothing_max_residual_m);
}

std::vector<Eigen::Vector2d> MatchPoints(const LaserScan& smoothed, const LocalizerConfig& config) {
  std::vector<Eigen::Vector2d> points = ScanToPoints(smoothed, config.match_max_range_m);
  if (config.match_max_points > 0 && static_cast<int>(points.size()) > config.match_max_points) {
    const size_t stride = (points.size() + config.match_max_points - 1) / config.match_max_points;
    size_t kept = 0;
    for (size_t i = 0; i < points.size(); i += stride) points[kept++] = points[i];
    points.resize(kept);
  }
  return points;
}

Localizer::Localizer(const LocalizerConfig& config, const Pose2& T_map_sensor_start)
    : config_(CheckedConfig(config, "Localizer")), T_map_sensor_(T_map_sensor_start) {}

void Localizer::setPose(const Pose2& T_map_sensor) {
  T_map_sensor_ = T_map_sensor;
  last_integrated_.reset();
  resetPhantomTracks();
}

void Localizer::moveFrame(const Pose2& T_new_old) {
  T_map_sensor_ = T_new_old * T_map_sensor_;
  if (last_integrated_) last_integrated_ = T_new_old * *last_integrated_;
  resetPhantomTracks();
}

void Localizer::resetPhantomTracks() {
  for (BeamTrack& t : tracks_) t.range_m = std::numeric_limits<float>::quiet_NaN();
}

ScanGeometry Localizer::modelGeometry(const ScanGeometry& sensor) const {
  ScanGeometry g = sensor;
  const double increment = std::max(config_.model_min_increment_rad,
                                    std::min(sensor.angle_increment_rad, config_.model_max_increment_rad));
  double fov = sensor.angle_increment_rad * (sensor.beam_count - 1) + 2.0 * config_.model_fov_margin_rad;
  if (fov >= 2.0 * M_PI - increment || sensor.isFullCircle()) {
    g.beam_count = static_cast<int>(std::ceil(2.0 * M_PI / increment));
    g.angle_increment_rad = 2.0 * M_PI / g.beam_count;
    g.angle_min_rad = sensor.angle_min_rad;
  } else {
    g.beam_count = static_cast<int>(std::ceil(fov / increment)) + 1;
    g.angle_increment_rad = increment;
    g.angle_min_rad = sensor.angle_min_rad - config_.model_fov_margin_rad;
  }
  return g;
}

namespace {

// Fraction of the scan's returns (placed at T_map_sensor) that end more than margin_m in front of
// the surface the model (raycast from its own pose) shows on their bearing from that pose.
// Only returns ending in cells the map has seen as clearly free (a clearly positive signed
// distance) count: a return in unknown space is news, not a contradiction. The contradicting
// beams go to *contradicting, the number of returns compared to *returns_out.
double ContradictionRatio(const TsdGrid& grid, const LaserScan& scan, const Pose2& T_map_sensor,
                          const VirtualScan& model, double margin_m, std::vector<int>* contradicting,
                          int* returns_out) {
  contradicting->clear();
  *returns_out = 0;
  // Free cells hold a positive distance of at least a quarter of the truncation radius (the
  // integrator scales distances by the incidence down to 0.25).
  const float free_tsd = static_cast<float>(0.2 * grid.config().truncation_m);
  const ScanGeometry& g = model.geometry;
  if (model.hits.empty() || g.angle_increment_rad == 0.0) return 0.0;
  const Pose2 T_model_sensor = Between(model.T_map_sensor, T_map_sensor);
  const Eigen::Matrix2d R = T_model_sensor.rotation();
  const Eigen::Vector2d t = T_model_sensor.translation();
  int returns = 0;
  for (int i = 0; i < scan.geometry.beam_count; ++i) {
    if (!scan.isReturn(i)) continue;
    const double a = scan.geometry.angleOf(i);
    const double r = scan.ranges_m[static_cast<size_t>(i)];
    const Eigen::Vector2d q = R * Eigen::Vector2d(r * std::cos(a), r * std::sin(a)) + t;
    const long j = std::lround((WrapAngle(FastAtan2(static_cast<float>(q.y()), static_cast<float>(q.x())) - g.angle_min_rad)) / g.angle_increment_rad);
    if (j < 0 || j >= static_cast<long>(model.hits.size())) continue;
    const RayHit& hit = model.hits[static_cast<size_t>(j)];
    if (!hit.hit) continue;
    ++returns;
    if (q.norm() >= hit.range_m - margin_m) continue;
    const Eigen::Vector2d p_map = T_map_sensor.rotation() * Eigen::Vector2d(r * std::cos(a), r * std::sin(a)) +
                                  T_map_sensor.translation();
    const CellIndex c = grid.cellOf(p_map);
    const float d = grid.tsd(c.x, c.y);
    if (std::isfinite(d) && d >= free_tsd) contradicting->push_back(i);
  }
  *returns_out = returns;
  return returns == 0 ? 0.0 : static_cast<double>(contradicting->size()) / returns;
}

// Squared Mahalanobis distance of T_map_sensor from the prediction under the registration prior.
double PredictionDistance2(const Pose2& guess, const Pose2& T_map_sensor, const RegistrationConfig& rc) {
  const Pose2 d = Between(guess, T_map_sensor);
  return (d.x * d.x + d.y * d.y) / (rc.prior_sigma_translation_m * rc.prior_sigma_translation_m) +
         d.theta * d.theta / (rc.prior_sigma_rotation_rad * rc.prior_sigma_rotation_rad);
}

}  // namespace

double Localizer::phantomRatio(const LaserScan& scan, const Pose2& T_frame_sensor, bool in_odometry,
                               const std::vector<int>& contradicting, int returns, double* any_width_ratio) {
  // The surface around a return: the chord between the returns about this far away on either side.
  constexpr float kChordM = 0.1f;
  // ... on which the return lies within this (else it is a corner or clutter: no verdict).
  constexpr float kChordMaxResidualM = 0.025f;
  // A beam's reference restarts after this much travel (bounds the odometry drift it carries),
  // odd beams' after 60 % more, so that the references of a phantom never all restart at once.
  constexpr float kMaxTrackM = 2.0f;
  // Neighbouring phantoms of one surface lie at most this far apart (bridges a stretch of floor
  // that does not contradict the map, near a wall).
  constexpr float kRunGapM = 0.5f;

  const ScanGeometry& g = scan.geometry;
  const size_t n = static_cast<size_t>(g.beam_count);
  if (tracks_.size() != n || in_odometry != tracks_in_odometry_ ||
      g.angle_min_rad != tracked_angle_min_rad_ || g.angle_increment_rad != tracked_angle_increment_rad_) {
    tracks_.assign(n, BeamTrack{});
    beam_cos_.resize(n);
    beam_sin_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const double a = g.angleOf(static_cast<int>(i));
      beam_cos_[i] = static_cast<float>(std::cos(a));
      beam_sin_[i] = static_cast<float>(std::sin(a));
    }
    tracks_in_odometry_ = in_odometry;
    tracked_angle_min_rad_ = g.angle_min_rad;
    tracked_angle_increment_rad_ = g.angle_increment_rad;
  }
  const float tolerance = static_cast<float>(config_.phantom_range_tolerance_m);
  const float min_offset = static_cast<float>(config_.phantom_min_offset_m);
  const float odometry_error = static_cast<float>(config_.phantom_odometry_error);
  const float sx = static_cast<float>(T_frame_sensor.x), sy = static_cast<float>(T_frame_sensor.y);
  const Pose2 T_sensor_frame = T_frame_sensor.inverse();
  const double increment = std::abs(g.angle_increment_rad);
  const auto point = [&](int k) {
    const float rk = scan.ranges_m[static_cast<size_t>(k)];
    return Eigen::Vector2f(rk * beam_cos_[static_cast<size_t>(k)], rk * beam_sin_[static_cast<size_t>(k)]);
  };
  // A contradicting return whose beam has kept its range since the beam's reference is a phantom
  // when the reference end point, seen from here, lies off the surface the scan shows around the
  // return now: a fixed surface would still pass through it. The offset is measured along the
  // surface normal, so that a wall seen at a grazing angle does not magnify odometry errors as a
  // range along the beam would; the chord's length limits the incidence to about 60 degrees.
  int phantoms = 0, candidates = 0, run_length = 0;
  Eigen::Vector2f run_first = Eigen::Vector2f::Zero(), run_last = Eigen::Vector2f::Zero();
  const float min_width = static_cast<float>(config_.phantom_min_width_m);
  for (int i : contradicting) {
    const BeamTrack& track = tracks_[static_cast<size_t>(i)];
    const float r = scan.ranges_m[static_cast<size_t>(i)];
    if (!(std::abs(r - track.range_m) <= tolerance)) continue;  // no reference or a new range
    const int w = std::max(1, static_cast<int>(std::lround(kChordM / (r * increment))));
    if (i - w < 0 || i + w >= g.beam_count || !scan.isReturn(i - w) || !scan.isReturn(i + w)) continue;
    const Eigen::Vector2f a = point(i - w), chord = point(i + w) - a, p = point(i);
    const float length = chord.norm();
    if (!(length > 0.5f * kChordM && length < 4.0f * kChordM)) continue;  // a depth jump or grazing
    const Eigen::Vector2f normal(-chord.y() / length, chord.x() / length);
    if (std::abs(normal.dot(p - a)) > kChordMaxResidualM) continue;
    const Eigen::Vector2f q = (T_sensor_frame * Eigen::Vector2d(track.x, track.y)).cast<float>();
    const float travel = std::hypot(sx - track.sensor_x, sy - track.sensor_y);
    if (std::abs(normal.dot(q - p)) <= min_offset + odometry_error * travel) continue;
    ++candidates;
    // A phantom: it counts once its run (phantoms in beam order, end points at most kRunGapM
    // apart) spans phantom_min_width_m, wider than another robot or a person keeping pace.
    if (run_length > 0 && (p - run_last).norm() > kRunGapM) {
      if ((run_last - run_first).norm() >= min_width) phantoms += run_length;
      run_length = 0;
    }
    if (run_length == 0) run_first = p;
    run_last = p;
    ++run_length;
  }
  if (run_length > 0 && (run_last - run_first).norm() >= min_width) phantoms += run_length;
  *any_width_ratio = returns == 0 ? 0.0 : static_cast<double>(candidates) / returns;
  // Restart the references of beams whose range changed, that have no return, or whose
  // reference lies more than kMaxTrackM of travel back.
  const float c = static_cast<float>(std::cos(T_frame_sensor.theta)), s = static_cast<float>(std::sin(T_frame_sensor.theta));
  for (size_t i = 0; i < n; ++i) {
    BeamTrack& track = tracks_[i];
    if (!scan.isReturn(static_cast<int>(i))) {
      track.range_m = std::numeric_limits<float>::quiet_NaN();
      continue;
    }
    const float r = scan.ranges_m[i];
    const float dx = sx - track.sensor_x, dy = sy - track.sensor_y;
    const float max_track = (i & 1) ? 1.6f * kMaxTrackM : kMaxTrackM;
    if (std::abs(r - track.range_m) <= tolerance && dx * dx + dy * dy <= max_track * max_track) continue;
    const float px = r * beam_cos_[i], py = r * beam_sin_[i];
    track.range_m = r;
    track.x = sx + c * px - s * py;
    track.y = sy + s * px + c * py;
    track.sensor_x = sx;
    track.sensor_y = sy;
  }
  return returns == 0 ? 0.0 : static_cast<double>(phantoms) / returns;
}

LocalizeResult Localizer::localize(const TsdGrid& grid, const LaserScan& scan) {
  LocalizeResult result;
  // Prediction from odometry: T_map_sensor(i) = T_map_sensor(i-1) * T_odom(i-1)^-1 T_odom(i).
  Pose2 guess = T_map_sensor_;
  const bool have_odometry = config_.use_odometry && scan.T_odom_sensor.has_value();
  bool predicted_from_odometry = false;
  if (have_odometry) {
    if (last_odom_) {
      guess = T_map_sensor_ * Between(*last_odom_, *scan.T_odom_sensor);
      predicted_from_odometry = true;
    }
    last_odom_ = scan.T_odom_sensor;
  }
  result.T_map_sensor_guess = guess;
  result.T_map_sensor = guess;
  result.prealignment.T_map_sensor = guess;
  if (last_stamp_s_ && scan.stamp_s > *last_stamp_s_) {
    const double interval = scan.stamp_s - *last_stamp_s_;
    mean_interval_s_ = mean_interval_s_ < 0.0 ? interval : 0.9 * mean_interval_s_ + 0.1 * interval;
  }
  last_stamp_s_ = scan.stamp_s;
  const bool fast_stream = config_.icp_first_max_interval_s > 0.0 && mean_interval_s_ > 0.0 &&
                           mean_interval_s_ <= config_.icp_first_max_interval_s;

  if (grid.empty()) {
    result.seeded = true;
    result.integrate = true;
    T_map_sensor_ = guess;
    return result;
  }

  const std::vector<Eigen::Vector2d> points = MatchPoints(SmoothedForMatching(scan, config_), config_);
  const VirtualScan model = Raycast(grid, guess, modelGeometry(scan.geometry), config_.raycast);
  RegistrationConfig rc = config_.registration;
  const bool predicted = have_odometry && predicted_from_odometry;
  if (!predicted) {
    rc.prior_sigma_translation_m = config_.no_odometry_sigma_translation_m;
    rc.prior_sigma_rotation_rad = config_.no_odometry_sigma_rotation_rad;
  }
  const bool lost = config_.lost_after_failed_scans > 0 && failed_in_row_ >= config_.lost_after_failed_scans;
  if (lost) {
    rc.prior_sigma_translation_m = std::max(rc.prior_sigma_translation_m, config_.lost_window_translation_m);
    rc.prior_sigma_rotation_rad = std::max(rc.prior_sigma_rotation_rad, config_.lost_window_rotation_rad);
  }
  // With odometry the prediction is usually inside ICP's basin: register from it first and
  // search only when that does not hold up.
  bool search = config_.use_correlative;
  bool registered = false;
  // ICP from the prediction, once it has run (the same inputs give the same answer).
  std::optional<Registration> from_guess_run;
  auto same_pose = [](const Pose2& a, const Pose2& b) { return a.x == b.x && a.y == b.y && a.theta == b.theta; };
  if (predicted && search && (config_.icp_first || fast_stream)) {
    result.registration = RegisterPointToLine(points, model, guess, rc);
    from_guess_run = result.registration;
    registered = true;
    search = !result.registration.accepted ||
             result.registration.inlier_ratio < config_.icp_first_min_inlier_ratio;
  }
  if (search) {
    CorrelativeConfig cc = config_.correlative;
    if (!predicted) {
      cc.window_translation_m = config_.no_odometry_window_translation_m;
      cc.window_rotation_rad = config_.no_odometry_window_rotation_rad;
      cc.prior_sigma_translation_m = config_.no_odometry_sigma_translation_m;
      cc.prior_sigma_rotation_rad = config_.no_odometry_sigma_rotation_rad;
    }
    if (lost) {
      cc.window_translation_m = std::max(cc.window_translation_m, config_.lost_window_translation_m);
      cc.window_rotation_rad = std::max(cc.window_rotation_rad, config_.lost_window_rotation_rad);
      cc.prior_sigma_translation_m = std::max(cc.prior_sigma_translation_m, config_.lost_window_translation_m);
      cc.prior_sigma_rotation_rad = std::max(cc.prior_sigma_rotation_rad, config_.lost_window_rotation_rad);
    }
    result.prealignment = MatchCorrelative(points, model, guess, cc);
    const Registration searched = RegisterPointToLine(points, model, result.prealignment.T_map_sensor, rc);
    if (!from_guess_run && same_pose(result.prealignment.T_map_sensor, guess)) from_guess_run = searched;
    // After icp_first, keep the first registration when the searched one is no better.
    if (!registered || !result.registration.accepted ||
        (searched.accepted && searched.inliers > result.registration.inliers)) {
      result.registration = searched;
    }
    // The search can snap to a poorer fit far from a prediction that was right (its scores are
    // coarse); when it moved the pose more than prediction_check_min_sigma prior sigmas away,
    // ICP also runs from the prediction, and the result with more inliers, less
    // prediction_check_weight per squared sigma of distance from the prediction, wins.
    if (predicted && config_.prediction_check_weight > 0.0 &&
        (!result.registration.accepted ||
         PredictionDistance2(guess, result.registration.T_map_sensor, rc) >
             config_.prediction_check_min_sigma * config_.prediction_check_min_sigma)) {
      const Registration from_guess = from_guess_run ? *from_guess_run : RegisterPointToLine(points, model, guess, rc);
      auto merit = [&](const Registration& r) {
        return r.inliers - config_.prediction_check_weight * PredictionDistance2(guess, r.T_map_sensor, rc);
      };
      if (from_guess.accepted &&
          (!result.registration.accepted || merit(from_guess) > merit(result.registration))) {
        result.registration = from_guess;
      }
    }
  } else if (!registered) {
    result.registration = RegisterPointToLine(points, model, guess, rc);
  }
  // A wide search finds something almost anywhere: only a match that explains most of the scan
  // is taken.
  if (lost && result.registration.accepted && result.registration.inlier_ratio < config_.lost_min_inlier_ratio) {
    std::ostringstream why;
    why << "lost: the wide search's match has an inlier ratio of only " << result.registration.inlier_ratio;
    result.registration.accepted = false;
    result.registration.T_map_sensor = guess;
    result.registration.failure = why.str();
  }
  // The contradiction check costs a pass over the scan: only when the guard or the decision to
  // integrate a failed registration needs it.
  const bool may_dead_reckon = !result.registration.accepted && predicted && config_.integrate_unregistered;
  const bool guard = config_.guard_resume_scans > 0;
  const Pose2 T_map_checked = result.registration.accepted ? result.registration.T_map_sensor : guess;
  double any_width_phantom_ratio = 0.0;  // phantoms of any width (result.phantom_ratio: wide ones)
  if (guard || may_dead_reckon) {
    int returns = 0;
    result.contradiction_ratio = ContradictionRatio(grid, scan, T_map_checked, model, config_.contradiction_margin_m,
                                                    &contradicting_, &returns);
    if (guard) {
      // Motion from odometry when the scan has it: registration errors must not look like motion.
      const bool in_odometry = config_.use_odometry && scan.T_odom_sensor.has_value();
      result.phantom_ratio = phantomRatio(scan, in_odometry ? *scan.T_odom_sensor : T_map_checked, in_odometry,
                                          contradicting_, returns, &any_width_phantom_ratio);
    }
  }
  if (guard) {
    // Evidence of phantoms accumulates over scans and decays by guard_phantom_bias per scan.
    phantom_evidence_ = std::max(0.0, phantom_evidence_ + std::min(result.phantom_ratio, config_.guard_phantom_cap) -
                                          config_.guard_phantom_bias);
    if (!suspended_ && phantom_evidence_ > config_.guard_suspend_evidence) {
      suspended_ = true;
      clean_scans_needed_ = config_.guard_resume_scans;
    }
    if (suspended_) {
      const bool clean = result.registration.accepted && !(any_width_phantom_ratio > config_.guard_phantom_bias) &&
                         result.contradiction_ratio <= config_.guard_resume_max_contradiction_ratio;
      if (!clean) {
        clean_scans_needed_ = config_.guard_resume_scans;
        // Not trusted: reported as a failed registration (the server reports the robot lost),
        // and the pose follows the odometry until the robot re-localizes.
        if (result.registration.accepted) {
          result.registration.accepted = false;
          result.registration.T_map_sensor = guess;
          std::ostringstream why;
          why << "guard: " << result.phantom_ratio << " of the returns move with the sensor, "
              << result.contradiction_ratio << " contradict the map";
          result.registration.failure = why.str();
        }
      } else if (--clean_scans_needed_ <= 0) {
        suspended_ = false;
        phantom_evidence_ = 0.0;
      }
    }
    result.guarded = suspended_;
  }
  if (result.registration.accepted) {
    result.T_map_sensor = predicted ? HoldWeakDirection(guess, result.registration.T_map_sensor,
                                                        result.registration.information, config_.weak_direction_ratio)
                                    : result.registration.T_map_sensor;
  }
  T_map_sensor_ = result.T_map_sensor;
  failed_in_row_ = result.registration.accepted ? 0 : failed_in_row_ + 1;

  // A failed registration with an odometry prediction still maps what the scan shows, at the
  // prediction, unless the scan contradicts the map there: otherwise the map stops growing where
  // tracking is weak (a corridor seen end-on, a new room) and the robot drives out of it.
  const bool dead_reckoned =
      may_dead_reckon && result.contradiction_ratio <= config_.guard_max_contradiction_ratio;
  if ((result.registration.accepted || dead_reckoned) && !result.guarded) {
    result.dead_reckoned = dead_reckoned;
    if (!last_integrated_) {
      result.integrate = true;
    } else {
      const Pose2 moved = Between(*last_integrated_, result.T_map_sensor);
      result.integrate = std::hypot(moved.x, moved.y) >= config_.integrate_min_translation_m ||
                         std::abs(std::sin(moved.theta)) >= config_.integrate_min_rotation_rad;
    }
  }
  return result;
}

}  // namespace tsdslam::slam
