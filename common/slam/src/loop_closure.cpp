#include "tsdslam/slam/loop_closure.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "tsdslam/slam/fast_math.hpp"

namespace tsdslam::slam {

std::string RefinementConfig::validate() const {
  std::ostringstream why;
  if (!(radius_m > 0.0)) why << "radius_m must be positive";
  else if (max_pairs_per_node < 1) why << "max_pairs_per_node below 1";
  else if (partner_spacing_nodes < 0) why << "partner_spacing_nodes below 0";
  else if (submap_half_nodes < 0) why << "submap_half_nodes below 0";
  else if (max_points < 20) why << "max_points below 20";
  else if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) why << "min_inlier_ratio outside [0, 1]";
  else if (!(max_rms_m > 0.0 && sigma_translation_m > 0.0 && sigma_rotation_rad > 0.0)) why << "max_rms_m and the sigmas must be positive";
  else if (!(robust_scale >= 0.0)) why << "robust_scale must be >= 0";
  return why.str();
}

std::string LoopClosureConfig::validate() const {
  std::ostringstream why;
  if (!(node_min_travel_m >= 0.0 && node_min_rotation_rad >= 0.0))
    why << "node_min_travel_m and node_min_rotation_rad must not be negative";
  else if (!(covered_radius_m >= 0.0 && covered_rotation_rad >= 0.0 && release_after_travel_m >= 0.0 &&
             covered_node_min_travel_m >= 0.0 && covered_node_min_rotation_rad >= 0.0))
    why << "covered_radius_m, covered_rotation_rad, release_after_travel_m and covered_node_min_* must not be negative";
  else if (!(search_radius_m > 0.0 && min_travel_m >= 0.0 && attempt_every_m >= 0.0))
    why << "search_radius_m must be positive, min_travel_m and attempt_every_m >= 0";
  else if (!(submap_half_travel_m > 0.0 && submap_max_nodes >= 1))
    why << "submap_half_travel_m must be positive and submap_max_nodes >= 1";
  else if (!(window_translation_m > 0.0 && window_rotation_rad > 0.0 && max_window_translation_m >= window_translation_m &&
             max_window_rotation_rad >= window_rotation_rad && drift_translation_per_m >= 0.0 && drift_rotation_rad_per_m >= 0.0))
    why << "search windows must be positive, their maxima no smaller, drift rates >= 0";
  else if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0 && max_rms_m > 0.0 && min_score >= 0.0))
    why << "min_inlier_ratio outside [0, 1], or max_rms_m not positive";
  else if (!(odometry_sigma_translation_m > 0.0 && odometry_sigma_rotation_rad > 0.0 && loop_sigma_translation_m > 0.0 &&
             loop_sigma_rotation_rad > 0.0 && loop_robust_scale >= 0.0))
    why << "edge sigmas must be positive and loop_robust_scale >= 0";
  else if (!(wheel_sigma_translation_per_m >= 0.0 && wheel_sigma_rotation_per_m >= 0.0 && wheel_sigma_rotation_per_rad >= 0.0 &&
             wheel_min_sigma_translation_m > 0.0 && wheel_min_sigma_rotation_rad > 0.0))
    why << "wheel odometry sigma rates must be >= 0 and their minima positive";
  else if (!(apply_min_correction_m >= 0.0 && apply_min_correction_rad >= 0.0))
    return "apply_min_correction_m and apply_min_correction_rad must not be negative";
  else if (!(rebuild_min_correction_m >= 0.0 && rebuild_min_correction_rad >= 0.0))
    why << "rebuild thresholds must be >= 0";
  else if (lost_min_failed_registrations < 1 || !(lost_max_window_translation_m >= 0.0))
    why << "lost_min_failed_registrations must be >= 1 and lost_max_window_translation_m >= 0";
  else if (!(lost_min_contradiction_ratio >= 0.0 && lost_min_contradiction_ratio <= 1.0 &&
             lost_max_inlier_ratio >= 0.0 && lost_max_inlier_ratio <= 1.0))
    why << "lost_min_contradiction_ratio and lost_max_inlier_ratio outside [0, 1]";
  else if (!(max_free_space_conflict_ratio >= 0.0 && free_space_margin_m >= 0.0))
    why << "max_free_space_conflict_ratio and free_space_margin_m must be >= 0";
  else if (wide_candidates < 1 || !(wide_candidate_spacing_m >= 0.0))
    why << "wide_candidates must be >= 1 and wide_candidate_spacing_m >= 0";
  else if (!(retry_min_correction_m >= 0.0 && retry_spacing_m > 0.0))
    why << "retry_min_correction_m must be >= 0 and retry_spacing_m positive";
  else if (!(weak_direction_ratio >= 0.0 && weak_direction_ratio <= 1.0 && tracking_weak_direction_ratio >= 0.0 &&
             tracking_weak_direction_ratio <= 1.0))
    why << "weak_direction_ratio or tracking_weak_direction_ratio outside [0, 1]";
  return why.str();
}

Eigen::Matrix3d LoopEdgeInformation(const Pose2& T_map_node, const Eigen::Matrix3d& match_information,
                                    const LoopClosureConfig& lc) {
  return WeakDirectionInformation(T_map_node, match_information, lc.loop_sigma_translation_m, lc.loop_sigma_rotation_rad,
                                  lc.weak_direction_ratio);
}

Eigen::Matrix3d WeakDirectionInformation(const Pose2& T_map_node, const Eigen::Matrix3d& match_information,
                                         double sigma_translation_m, double sigma_rotation_rad, double weak_direction_ratio) {
  Eigen::Matrix3d information = DiagonalInformation(sigma_translation_m, sigma_rotation_rad);
  if (weak_direction_ratio <= 0.0) return information;
  // The edge's translation error lies in the node's frame, the match's information in the map's
  // axes (the eigenvalues are the same in both).
  const Eigen::Matrix2d R = T_map_node.rotation();
  const Eigen::Matrix2d H = R.transpose() * match_information.topLeftCorner<2, 2>() * R;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(H);
  const double strongest = eigen.eigenvalues()(1);
  if (!(strongest > 0.0) || !H.allFinite()) return information;
  const double ratio = std::max(eigen.eigenvalues()(0), 0.0) / strongest;
  if (!(ratio < weak_direction_ratio)) return information;
  const Eigen::Vector2d weak = eigen.eigenvectors().col(0);
  information.topLeftCorner<2, 2>() -= (1.0 - ratio) * information(0, 0) * weak * weak.transpose();
  return information;
}

void CountFreeSpaceConflicts(const std::vector<Eigen::Vector2d>& points_a, const Pose2& T_map_a,
                             const LaserScan& b, const Pose2& T_map_b, double margin_m,
                             FreeSpaceConflicts* counts) {
  const ScanGeometry& g = b.geometry;
  const int n = g.beam_count;
  if (n < 3 || static_cast<int>(b.ranges_m.size()) != n || g.angle_increment_rad <= 0.0) return;
  const bool circle = g.isFullCircle();
  const Pose2 T_b_a = Between(T_map_b, T_map_a);
  for (const Eigen::Vector2d& p_a : points_a) {
    const Eigen::Vector2d q = T_b_a * p_a;
    double u = WrapAngle(std::atan2(q.y(), q.x()) - g.angle_min_rad) / g.angle_increment_rad;
    if (u < -0.5) u += 2.0 * M_PI / g.angle_increment_rad;  // bearings wrapped below the first beam
    const long j = std::lround(u);
    if (!circle && (j < 1 || j > n - 2)) continue;
    double nearest = std::numeric_limits<double>::infinity();
    for (long k = j - 1; k <= j + 1; ++k) {
      const int beam = static_cast<int>(((k % n) + n) % n);
      if (b.isReturn(beam)) nearest = std::min(nearest, static_cast<double>(b.ranges_m[static_cast<size_t>(beam)]));
    }
    // Farther than the return plus the margin: hidden behind what b saw, b cannot judge it.
    const double range = q.norm();
    if (!std::isfinite(nearest) || range >= nearest + margin_m) continue;
    ++counts->informed;
    if (range < nearest - margin_m) ++counts->conflicting;
  }
}

ScanCloud MakeScanCloud(const LaserScan& scan, double max_range_m) {
  ScanCloud cloud;
  const int n = scan.geometry.beam_count;
  std::vector<Eigen::Vector2d> p(static_cast<size_t>(n));
  std::vector<uint8_t> valid(static_cast<size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    if (!scan.isReturn(i)) continue;
    const double r = scan.ranges_m[static_cast<size_t>(i)];
    if (r > max_range_m) continue;
    const double a = scan.geometry.angleOf(i);
    p[static_cast<size_t>(i)] = {r * std::cos(a), r * std::sin(a)};
    valid[static_cast<size_t>(i)] = 1;
  }
  constexpr int kHalf = 2;
  for (int i = 0; i < n; ++i) {
    if (!valid[static_cast<size_t>(i)]) continue;
    const Eigen::Vector2d& c = p[static_cast<size_t>(i)];
    // Neighbours along the scan that lie close to the point (not across a depth jump).
    const double reach = std::max(0.1, 0.05 * c.norm());
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    int count = 0;
    for (int k = std::max(0, i - kHalf); k <= std::min(n - 1, i + kHalf); ++k) {
      if (!valid[static_cast<size_t>(k)] || (p[static_cast<size_t>(k)] - c).norm() > reach) continue;
      mean += p[static_cast<size_t>(k)];
      ++count;
    }
    if (count < 3) continue;
    mean /= count;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int k = std::max(0, i - kHalf); k <= std::min(n - 1, i + kHalf); ++k) {
      if (!valid[static_cast<size_t>(k)] || (p[static_cast<size_t>(k)] - c).norm() > reach) continue;
      const Eigen::Vector2d d = p[static_cast<size_t>(k)] - mean;
      cov += d * d.transpose();
    }
    // Normal: eigenvector of the smaller eigenvalue of the 2x2 covariance (closed form).
    const double a = cov(0, 0), b = cov(0, 1), d = cov(1, 1);
    const double tr = a + d, det = a * d - b * b;
    const double l_small = 0.5 * tr - std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
    const double l_big = tr - l_small;
    if (!(l_big > 0.0) || l_small > 0.1 * l_big) continue;  // not a line
    Eigen::Vector2d normal = std::abs(b) > 1e-12 ? Eigen::Vector2d(b, l_small - a) : (a < d ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1));
    normal.normalize();
    if (normal.dot(c) > 0.0) normal = -normal;  // towards the sensor
    cloud.points_sensor.push_back(c);
    cloud.normals_sensor.push_back(normal);
  }
  return cloud;
}

VirtualScan RenderClouds(const std::vector<std::pair<const ScanCloud*, Pose2>>& clouds,
                         const Pose2& T_map_view, int rays, double max_range_m) {
  VirtualScan model;
  model.T_map_sensor = T_map_view;
  model.geometry.beam_count = rays;
  model.geometry.angle_increment_rad = 2.0 * M_PI / rays;
  model.geometry.angle_min_rad = -M_PI;
  model.geometry.range_max_m = max_range_m;
  model.hits.assign(static_cast<size_t>(rays), RayHit{});
  // The nearest point per ray (z-buffer), as (cloud, point); hits are filled in at the end.
  std::vector<std::pair<int, int>> nearest(static_cast<size_t>(rays), {-1, -1});
  const double inv_increment = 1.0 / model.geometry.angle_increment_rad;
  for (size_t c = 0; c < clouds.size(); ++c) {
    const ScanCloud* cloud = clouds[c].first;
    const Pose2 T_view_sensor = Between(T_map_view, clouds[c].second);
    const Eigen::Matrix2d R = T_view_sensor.rotation();
    const Eigen::Vector2d t = T_view_sensor.translation();
    for (size_t k = 0; k < cloud->points_sensor.size(); ++k) {
      const Eigen::Vector2d q = R * cloud->points_sensor[k] + t;  // in the view frame
      const Eigen::Vector2d nq = R * cloud->normals_sensor[k];
      const double range = q.norm();
      if (range < 1e-3 || range > max_range_m || nq.dot(q) >= 0.0) continue;  // facing away
      // The ray nearest the point's bearing (FastAtan2's 1.2e-5 rad against rays 2 pi / rays
      // apart: only a point within that of the middle between two rays can go to the other).
      int j = static_cast<int>((FastAtan2(static_cast<float>(q.y()), static_cast<float>(q.x())) + M_PI) * inv_increment + 0.5);
      if (j >= rays) j -= rays;
      RayHit& hit = model.hits[static_cast<size_t>(j)];
      if (hit.hit && hit.range_m <= range) continue;
      hit.hit = true;
      hit.range_m = range;
      nearest[static_cast<size_t>(j)] = {static_cast<int>(c), static_cast<int>(k)};
    }
  }
  std::vector<Eigen::Matrix2d> R_map(clouds.size());
  for (size_t c = 0; c < clouds.size(); ++c) R_map[c] = clouds[c].second.rotation();
  for (size_t j = 0; j < model.hits.size(); ++j) {
    const auto [c, k] = nearest[j];
    if (c < 0) continue;
    const ScanCloud& cloud = *clouds[static_cast<size_t>(c)].first;
    const Eigen::Matrix2d& R = R_map[static_cast<size_t>(c)];
    // T_map_sensor * p as Pose2 computes it, from the rotation worked out once per cloud.
    const Pose2& T = clouds[static_cast<size_t>(c)].second;
    const Eigen::Vector2d& p = cloud.points_sensor[static_cast<size_t>(k)];
    model.hits[j].point_map = {T.x + R(0, 0) * p.x() - R(1, 0) * p.y(), T.y + R(1, 0) * p.x() + R(0, 0) * p.y()};
    model.hits[j].normal_map = R * cloud.normals_sensor[static_cast<size_t>(k)];
  }
  return model;
}

}  // namespace tsdslam::slam
