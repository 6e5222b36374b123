#include "tsdslam/slam/global_slam.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "tsdslam/slam/correlative.hpp"
#include "scoped_timer.hpp"
#include "tsdslam/slam/checked_config.hpp"
#include "tsdslam/slam/integrator.hpp"
#include "tsdslam/slam/registration.hpp"

namespace tsdslam::slam {

namespace {

// Rays of a submap's virtual scan (over the full circle: 0.5 deg apart).
constexpr int kSubmapRays = 720;

// The rigid motion T_b_a that best carries poses a onto poses b (2D Procrustes on positions;
// with too few or coincident positions, the mean of the heading differences).
Pose2 FitRigid(const std::vector<Pose2>& a, const std::vector<Pose2>& b) {
  Eigen::Vector2d mean_a = Eigen::Vector2d::Zero(), mean_b = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < a.size(); ++k) {
    mean_a += a[k].translation();
    mean_b += b[k].translation();
  }
  mean_a /= static_cast<double>(a.size());
  mean_b /= static_cast<double>(b.size());
  double c = 0.0, s = 0.0, heading_sin = 0.0, heading_cos = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    const Eigen::Vector2d p = a[k].translation() - mean_a, q = b[k].translation() - mean_b;
    c += p.dot(q);
    s += p.x() * q.y() - p.y() * q.x();
    const double dtheta = WrapAngle(b[k].theta - a[k].theta);
    heading_sin += std::sin(dtheta);
    heading_cos += std::cos(dtheta);
  }
  const double theta = (c * c + s * s > 1e-6) ? std::atan2(s, c) : std::atan2(heading_sin, heading_cos);
  const Eigen::Vector2d t = mean_b - Eigen::Rotation2Dd(theta).toRotationMatrix() * mean_a;
  return Pose2{t.x(), t.y(), theta};
}

}  // namespace

GlobalSlam::GlobalSlam(const SlamConfig& config)
    : config_(CheckedConfig(config, "GlobalSlam")), unsmoothed_integration_(WithoutSmoothing(config.integration)) {}

bool GlobalSlam::nearRobot(const Pose2& T_map_node, double radius_m) const {
  if (radius_m <= 0.0) return true;
  for (const Robot& r : robots_) {
    if (r.last_node >= 0 && (T_map_node.translation() - graph_.pose(r.last_node).translation()).norm() <= radius_m) return true;
  }
  return false;
}

int GlobalSlam::addRobot() {
  robots_.emplace_back();
  return static_cast<int>(robots_.size()) - 1;
}

bool NodeStepWanted(const LoopClosureConfig& config, const Pose2& T_grid_node, const Pose2& T_grid_sensor,
                    bool last_covered) {
  const Pose2 step = Between(T_grid_node, T_grid_sensor);
  if (last_covered) {
    return std::hypot(step.x, step.y) >= config.covered_node_min_travel_m ||
           std::abs(step.theta) >= config.covered_node_min_rotation_rad;
  }
  return std::hypot(step.x, step.y) >= config.node_min_travel_m || std::abs(step.theta) >= config.node_min_rotation_rad;
}

bool GlobalSlam::nodeWanted(int robot, const Pose2& T_grid_sensor) const {
  const Robot& self = robots_[static_cast<size_t>(robot)];
  return self.last_node < 0 || NodeStepWanted(config_.loop_closure, self.T_grid_last_node, T_grid_sensor, lastNodeCovered(robot));
}

void GlobalSlam::countFailures(int robot, int scans) { robots_[static_cast<size_t>(robot)].failed_since_closure += scans; }

bool GlobalSlam::probeWanted(int robot, const LocalizeResult& localized) const {
  const Robot& self = robots_[static_cast<size_t>(robot)];
  const LoopClosureConfig& lc = config_.loop_closure;
  if (!lc.probe_when_lost || self.last_node < 0 || localized.seeded || localized.guarded ||
      self.failed_since_closure < lc.lost_min_failed_registrations)
    return false;
  // As far from the last node as integration would ask for, and due for a loop attempt.
  const Pose2 step = Between(self.T_grid_last_node, localized.T_map_sensor);
  const double step_m = std::hypot(step.x, step.y);
  const LocalizerConfig& loc = config_.localizer;
  if (step_m < loc.integrate_min_translation_m && std::abs(step.theta) < loc.integrate_min_rotation_rad) return false;
  return self.travel_m + step_m - self.last_attempt_travel_m >= lc.attempt_every_m;
}

int GlobalSlam::addNode(int robot, const LaserScan& scan, LaserScan integrated, const std::vector<uint8_t>* excluded,
                        const Pose2& T_grid_sensor, const Eigen::Matrix3d* tracking_information, bool probe,
                        const Pose2* T_grid_mapped) {
  Robot& self = robots_[static_cast<size_t>(robot)];
  const IntegrationConfig& ci = config_.integration;
  // A new node, chained to the robot's last one by the motion tracking measured (a probe's:
  // the prediction). Tracking runs in the grid's frame (localize's "map" is the grid), the
  // graph in the map's.
  // After corrections tracking did not take (apply_min_correction_*), the grid's frame no longer
  // carries the graph's: the new node continues from where the graph put the robot's last one.
  const Pose2 T_map_sensor = unapplied_ && self.last_node >= 0
                                 ? graph_.pose(self.last_node) * Between(self.T_grid_last_node, T_grid_sensor)
                                 : T_map_grid_ * T_grid_sensor;
  const int node = graph_.addNode(T_map_sensor);
  mapped_poses_.push_back(T_grid_mapped != nullptr ? *T_grid_mapped : T_grid_sensor);
  in_grid_.push_back(probe ? 0 : 1);
  const LoopClosureConfig& lc = config_.loop_closure;
  links_.emplace_back();
  if (self.last_node >= 0) {
    const Pose2 step = Between(self.T_grid_last_node, T_grid_sensor);
    self.travel_m += std::hypot(step.x, step.y);
    links_[static_cast<size_t>(self.last_node)].emplace_back(node, std::hypot(step.x, step.y));
    links_[static_cast<size_t>(node)].emplace_back(self.last_node, std::hypot(step.x, step.y));
    // Along a direction the registration left weak, the wheel odometry's edge decides; without
    // one, tracking's edge stays isotropic.
    const std::optional<Pose2>& T_odom_last_node = nodes_[static_cast<size_t>(self.last_node)].T_odom_sensor;
    const bool with_wheel = lc.wheel_sigma_translation_per_m > 0.0 && T_odom_last_node && scan.T_odom_sensor &&
                            config_.localizer.use_odometry;
    graph_.addEdge({self.last_node, node, step,
                    tracking_information && with_wheel
                        ? WeakDirectionInformation(T_grid_sensor, *tracking_information, lc.odometry_sigma_translation_m,
                                                   lc.odometry_sigma_rotation_rad, lc.tracking_weak_direction_ratio)
                        : DiagonalInformation(lc.odometry_sigma_translation_m, lc.odometry_sigma_rotation_rad),
                    0.0});
    if (with_wheel) {
      const Pose2 wheel = Between(*T_odom_last_node, *scan.T_odom_sensor);
      const double length_m = std::hypot(wheel.x, wheel.y);
      const double sigma_m = std::max(lc.wheel_min_sigma_translation_m, lc.wheel_sigma_translation_per_m * length_m);
      const double sigma_rad = std::max(lc.wheel_min_sigma_rotation_rad, lc.wheel_sigma_rotation_per_m * length_m +
                                                                              lc.wheel_sigma_rotation_per_rad * std::abs(wheel.theta));
      graph_.addEdge({self.last_node, node, wheel, DiagonalInformation(sigma_m, sigma_rad), 0.0});
    }
  } else {
    graph_.addPrior(node, T_map_sensor, DiagonalInformation(1e-3, 1e-4));
  }
  {
    // Smoothed once: the node's cloud (for submaps) and its points (for closing loops); the
    // integration's smoothing serves when it is the same (the defaults).
    const LocalizerConfig& loc = config_.localizer;
    const bool same_smoothing = loc.smoothing_half_window_beams == ci.smoothing_half_window_beams &&
                                loc.smoothing_max_residual_m == ci.smoothing_max_residual_m;
    const LaserScan own = same_smoothing ? LaserScan{} : SmoothedForMatching(scan, loc);
    const LaserScan& smoothed = same_smoothing ? integrated : own;
    ScanCloud cloud = MakeScanCloud(smoothed, loc.match_max_range_m);
    std::vector<Eigen::Vector2d> points = MatchPoints(smoothed, loc);
    // Kept for the node's lifetime: no spare capacity (it would double what nodes hold).
    cloud.points_sensor.shrink_to_fit();
    cloud.normals_sensor.shrink_to_fit();
    points.shrink_to_fit();
    Node made{robot, self.travel_m, integrated.stamp_s, integrated.T_odom_sensor, nullptr, probe};
    made.data = std::make_shared<const NodeData>(NodeData{std::move(integrated), excluded ? *excluded : std::vector<uint8_t>{},
                                                          std::move(cloud), std::move(points)});
    nodes_.push_back(std::move(made));
  }
  self.last_node = node;
  self.T_grid_last_node = T_grid_sensor;
  if (lc.covered_radius_m > 0.0) {
    Node& made = nodes_.back();
    made.covered = !probe && coveredByOlder(node);
    if (made.covered || probe) self.to_release.push_back(node);
    releasePassed(robot);
  }

  ++stats_.nodes;
  if (probe) ++stats_.probe_nodes;
  return node;
}

GlobalSlam::NodeScan GlobalSlam::nodeScan(int node) const {
  const Node& n = nodes_[static_cast<size_t>(node)];
  if (!n.data) return {nullptr, nullptr, n.probe};
  return {std::shared_ptr<const LaserScan>(n.data, &n.data->scan),
          std::shared_ptr<const std::vector<uint8_t>>(n.data, &n.data->excluded), n.probe};
}

bool GlobalSlam::coveredByOlder(int node) const {
  const LoopClosureConfig& lc = config_.loop_closure;
  const Node& me = nodes_[static_cast<size_t>(node)];
  const Pose2& T_map_node = graph_.pose(node);
  for (int k = 0; k < node; ++k) {
    const Node& other = nodes_[static_cast<size_t>(k)];
    if (!other.inMaps() || other.covered || sameStretch(other, me)) continue;
    const Pose2& T_map_other = graph_.pose(k);
    if ((T_map_other.translation() - T_map_node.translation()).norm() <= lc.covered_radius_m &&
        std::abs(WrapAngle(T_map_other.theta - T_map_node.theta)) <= lc.covered_rotation_rad)
      return true;
  }
  return false;
}

void GlobalSlam::releasePassed(int robot) {
  Robot& self = robots_[static_cast<size_t>(robot)];
  while (!self.to_release.empty()) {
    Node& n = nodes_[static_cast<size_t>(self.to_release.front())];
    if (self.travel_m - n.travel_m < config_.loop_closure.release_after_travel_m) break;
    n.data.reset();
    ++stats_.released_nodes;
    self.to_release.pop_front();
  }
}

bool GlobalSlam::attemptLoop(int robot, int node) {
  const LoopClosureConfig& lc = config_.loop_closure;
  Robot& self = robots_[static_cast<size_t>(robot)];
  bool closed = false;
  if (self.travel_m - self.last_attempt_travel_m >= lc.attempt_every_m) {
    self.last_attempt_travel_m = self.travel_m;
    ScopedTimer timer(&stats_.loop_closure_s);
    // The retry sizes its windows through the graph (the driving since a robot's last closure
    // says nothing about an older node).
    const bool retry = lc.retry_min_correction_m > 0.0 && lc.window_from_graph;
    std::vector<Pose2> before;
    if (retry) {
      before.reserve(static_cast<size_t>(graph_.nodeCount()));
      for (int k = 0; k < graph_.nodeCount(); ++k) before.push_back(graph_.pose(k));
    }
    if (tryCloseLoop(robot, node)) {
      closed = true;
      self.last_closure_travel_m = self.travel_m;
      self.failed_since_closure = 0;
      if (retry) {
        for (int k : movedNodes(before, node)) {
          ++stats_.loop_retries;
          tryCloseLoop(nodes_[static_cast<size_t>(k)].robot, k, true);
        }
      }
    }
  }
  return closed;
}

bool GlobalSlam::sameStretch(const Node& a, const Node& b) const {
  return a.robot == b.robot && std::abs(a.travel_m - b.travel_m) < config_.loop_closure.min_travel_m;
}

std::vector<int> GlobalSlam::movedNodes(const std::vector<Pose2>& before, int closing) const {
  const LoopClosureConfig& lc = config_.loop_closure;
  const Node& closer = nodes_[static_cast<size_t>(closing)];
  std::vector<int> moved;
  std::vector<double> last_taken_m(robots_.size(), -1e18);
  for (size_t k = 0; k < before.size(); ++k) {
    const Node& n = nodes_[k];
    if (sameStretch(n, closer)) continue;  // it has just been matched
    const double d = (graph_.pose(static_cast<int>(k)).translation() - before[k].translation()).norm();
    if (d <= lc.retry_min_correction_m) continue;
    double& last = last_taken_m[static_cast<size_t>(n.robot)];
    if (n.travel_m - last < lc.retry_spacing_m) continue;
    last = n.travel_m;
    moved.push_back(static_cast<int>(k));
  }
  return moved;
}

bool GlobalSlam::tryCloseLoop(int robot, int node, bool retry) {
  const LoopClosureConfig& lc = config_.loop_closure;
  const Robot& self = robots_[static_cast<size_t>(robot)];
  const Node& me = nodes_[static_cast<size_t>(node)];
  if (!me.data) return false;  // released (a retry of an old node)
  const Pose2 T_map_guess = graph_.pose(node);
  // A robot that fails to register where the map is (back on mapped ground, more drift than the
  // cap) searches wider.
  const bool lost = !retry && lc.lost_max_window_translation_m > 0.0 &&
                    self.failed_since_closure >= lc.lost_min_failed_registrations;
  const double cap_m = lost ? std::max(lc.max_window_translation_m, lc.lost_max_window_translation_m) : lc.max_window_translation_m;
  // The drift between this node and an older one grows with the driving between them: since
  // the robot's last closure, or through the graph (a closed loop a shortcut).
  const std::vector<double> through_graph_m = lc.window_from_graph ? drivingThroughGraph(node) : std::vector<double>{};
  const double since_closure_m = self.travel_m - self.last_closure_travel_m;
  struct Window {
    double translation_m, rotation_rad;
  };
  auto window_to = [&](int k) {
    const double driven_m = lc.window_from_graph ? through_graph_m[static_cast<size_t>(k)] : since_closure_m;
    return Window{std::min(cap_m, lc.window_translation_m + lc.drift_translation_per_m * driven_m),
                  std::min(lc.max_window_rotation_rad, lc.window_rotation_rad + lc.drift_rotation_rad_per_m * driven_m)};
  };

  // The eligible older nodes near the guess, nearest first: the nearest is the candidate; a wide
  // window also takes the next nearest that lie apart from those taken.
  std::vector<std::pair<double, int>> eligible;
  // Older nodes; a retry also takes the newer ones.
  const int end = retry ? graph_.nodeCount() : node;
  for (int k = 0; k < end; ++k) {
    const Node& other = nodes_[static_cast<size_t>(k)];
    if (k == node || !other.inMaps() || sameStretch(other, me)) continue;
    const double d = (graph_.pose(k).translation() - T_map_guess.translation()).norm();
    if (d < lc.search_radius_m + window_to(k).translation_m) eligible.emplace_back(d, k);
  }
  if (eligible.empty()) return false;
  std::sort(eligible.begin(), eligible.end());
  const double coarse_step_m = config_.localizer.correlative.coarse_step_m;
  auto is_wide = [&](double window_m) { return lc.wide_steps > 0 && window_m > lc.wide_steps * coarse_step_m; };
  const size_t wanted = is_wide(window_to(eligible.front().second).translation_m) ? static_cast<size_t>(lc.wide_candidates) : 1;
  std::vector<int> candidates;
  for (const auto& entry : eligible) {
    if (candidates.size() >= wanted) break;
    const Eigen::Vector2d at = graph_.pose(entry.second).translation();
    const bool apart = std::all_of(candidates.begin(), candidates.end(), [&](int c) {
      return (graph_.pose(c).translation() - at).norm() >= lc.wide_candidate_spacing_m;
    });
    if (apart) candidates.push_back(entry.second);
  }
  ++stats_.loop_attempts;

  std::optional<LoopMatch> best;
  for (int candidate : candidates) {
    const Window window = window_to(candidate);
    const std::optional<LoopMatch> match =
        matchSubmap(node, candidate, window.translation_m, window.rotation_rad, is_wide(window.translation_m));
    if (match && (!best || match->score > best->score)) best = match;
  }
  if (!best) return false;
  const Pose2 T_candidate_node = Between(graph_.pose(best->candidate), best->T_map_sensor);
  graph_.addEdge({best->candidate, node, T_candidate_node, LoopEdgeInformation(best->T_map_sensor, best->information, lc), lc.loop_robust_scale});
  loop_closures_.push_back({best->candidate, node, nodes_[static_cast<size_t>(best->candidate)].stamp_s, me.stamp_s,
                            T_candidate_node, retry});
  if (nodes_[static_cast<size_t>(best->candidate)].robot != me.robot) ++stats_.loops_between_robots;
  graph_.optimize(PoseGraphOptimizeConfig{});
  links_[static_cast<size_t>(best->candidate)].emplace_back(node, 0.0);
  links_[static_cast<size_t>(node)].emplace_back(best->candidate, 0.0);
  ++stats_.loops_closed;
  return true;
}

std::vector<double> GlobalSlam::drivingThroughGraph(int from) const {
  // Dijkstra over the tracking chains (their driving) and the closed loops (no driving).
  std::vector<double> driven(links_.size(), std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  driven[static_cast<size_t>(from)] = 0.0;
  open.emplace(0.0, from);
  while (!open.empty()) {
    const auto [d, k] = open.top();
    open.pop();
    if (d > driven[static_cast<size_t>(k)]) continue;
    for (const auto& [next, length_m] : links_[static_cast<size_t>(k)]) {
      if (d + length_m < driven[static_cast<size_t>(next)]) {
        driven[static_cast<size_t>(next)] = d + length_m;
        open.emplace(d + length_m, next);
      }
    }
  }
  return driven;
}

std::optional<GlobalSlam::LoopMatch> GlobalSlam::matchSubmap(int node, int candidate, double window_m,
                                                                     double window_rad, bool wide) const {
  const LoopClosureConfig& lc = config_.loop_closure;
  const Node& me = nodes_[static_cast<size_t>(node)];
  const Pose2 T_map_guess = graph_.pose(node);
  // Submap from the candidate's neighbours along its robot's path.
  const Node& cand = nodes_[static_cast<size_t>(candidate)];
  std::vector<std::pair<const ScanCloud*, Pose2>> clouds;
  std::vector<int> submap_nodes;
  auto take = [&](int k) {
    clouds.emplace_back(&nodes_[static_cast<size_t>(k)].data->cloud, graph_.pose(k));
    submap_nodes.push_back(k);
  };
  // (Never the node's own stretch of driving: a retry's candidate may be newer than the node.)
  for (int k = candidate; k >= 0 && static_cast<int>(clouds.size()) < lc.submap_max_nodes; --k) {
    const Node& n = nodes_[static_cast<size_t>(k)];
    if (n.robot != cand.robot) continue;
    if (k == node || cand.travel_m - n.travel_m > lc.submap_half_travel_m || sameStretch(n, me)) break;
    if (n.inMaps()) take(k);
  }
  for (int k = candidate + 1; k < graph_.nodeCount() && static_cast<int>(clouds.size()) < lc.submap_max_nodes; ++k) {
    const Node& n = nodes_[static_cast<size_t>(k)];
    if (n.robot != cand.robot) continue;
    if (k == node || n.travel_m - cand.travel_m > lc.submap_half_travel_m || sameStretch(n, me)) break;
    if (n.inMaps()) take(k);
  }

  // Wide search, then ICP with a loose prior.
  const LocalizerConfig& loc = config_.localizer;
  const std::vector<Eigen::Vector2d>& points = me.data->points;
  if (points.size() < 20) return std::nullopt;
  VirtualScan model = RenderClouds(clouds, T_map_guess, kSubmapRays, loc.raycast.max_range_m);
  if (model.hitCount() < 20) return std::nullopt;

  CorrelativeConfig cc = loc.correlative;
  cc.window_translation_m = window_m;
  cc.window_rotation_rad = window_rad;
  cc.prior_sigma_translation_m = lc.prior_window_fraction * window_m;
  cc.prior_sigma_rotation_rad = lc.prior_window_fraction * window_rad;
  Pose2 T_map_start = T_map_guess;
  if (wide) {
    // A window wider than wide_steps coarse steps: first searched with steps of a
    // wide_steps-th of it, then at the usual steps around the best pose found, the submap
    // rendered again from there.
    CorrelativeConfig coarse = cc;
    coarse.coarse_step_m = window_m / lc.wide_steps;
    coarse.fine_step_m = std::max(cc.fine_step_m, 0.25 * coarse.coarse_step_m);
    coarse.coarse_step_rad = std::max(cc.coarse_step_rad, window_rad / lc.wide_steps);
    coarse.fine_step_rad = std::max(cc.fine_step_rad, 0.25 * coarse.coarse_step_rad);
    T_map_start = MatchCorrelative(points, model, T_map_guess, coarse).T_map_sensor;
    model = RenderClouds(clouds, T_map_start, kSubmapRays, loc.raycast.max_range_m);
    if (model.hitCount() < 20) return std::nullopt;
    cc.window_translation_m = coarse.coarse_step_m;
    cc.window_rotation_rad = coarse.coarse_step_rad;
    cc.prior_sigma_translation_m = lc.prior_window_fraction * cc.window_translation_m;
    cc.prior_sigma_rotation_rad = lc.prior_window_fraction * cc.window_rotation_rad;
  }
  const CorrelativeResult searched = MatchCorrelative(points, model, T_map_start, cc);
  if (searched.score < lc.min_score) return std::nullopt;
  RegistrationConfig rc = loc.registration;
  rc.prior_sigma_translation_m = 1.0;
  rc.prior_sigma_rotation_rad = 0.5;
  const Registration reg = RegisterPointToLine(points, model, searched.T_map_sensor, rc);
  if (!reg.accepted || reg.inlier_ratio < lc.min_inlier_ratio || reg.rms_m > lc.max_rms_m) return std::nullopt;
  // A match the scene leaves loose along some direction (a corridor) slides along it: refused.
  const double weakest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(reg.information.topLeftCorner<2, 2>()).eigenvalues()(0);
  if (!(weakest * lc.max_match_sigma_m * lc.max_match_sigma_m >= 1.0)) return std::nullopt;
  // A match that puts either side's returns inside space the other saw free: refused.
  if (lc.max_free_space_conflict_ratio > 0.0) {
    FreeSpaceConflicts mine, theirs;
    for (int k : submap_nodes) {
      const Node& n = nodes_[static_cast<size_t>(k)];
      CountFreeSpaceConflicts(points, reg.T_map_sensor, n.data->scan, graph_.pose(k), lc.free_space_margin_m, &mine);
      CountFreeSpaceConflicts(n.data->points, graph_.pose(k), me.data->scan, reg.T_map_sensor, lc.free_space_margin_m, &theirs);
    }
    if (std::max(mine.ratio(), theirs.ratio()) > lc.max_free_space_conflict_ratio) return std::nullopt;
  }
  return LoopMatch{candidate, reg.T_map_sensor, searched.score, reg.information};
}

MapCorrection GlobalSlam::planCorrection() const {
  const LoopClosureConfig& lc = config_.loop_closure;
  MapCorrection plan;
  if (lc.apply_min_correction_m > 0.0 || lc.apply_min_correction_rad > 0.0) {
    // Tracking is left alone while every robot's map around it stays consistent with the graph
    // and in place: the poses it receives then keep consistent with those it received before.
    // Otherwise the map is rebuilt around the robots, in the graph's frame.
    for (const Robot& r : robots_) {
      if (r.last_node < 0) continue;
      const Eigen::Vector2d at = graph_.pose(r.last_node).translation();
      std::vector<int> near;
      std::vector<Pose2> grid_poses, map_poses;
      for (int k = 0; k < graph_.nodeCount(); ++k) {
        if (!in_grid_[static_cast<size_t>(k)] || (graph_.pose(k).translation() - at).norm() > lc.rebuild_radius_m) continue;
        near.push_back(k);
        grid_poses.push_back(mapped_poses_[static_cast<size_t>(k)]);
        map_poses.push_back(graph_.pose(k));
      }
      if (near.empty()) continue;
      const Pose2 T_map_grid = FitRigid(grid_poses, map_poses);
      double residual_m = 0.0, residual_rad = 0.0, moved_m = 0.0;
      for (size_t q = 0; q < near.size(); ++q) {
        const Pose2 d = Between(T_map_grid * grid_poses[q], map_poses[q]);
        residual_m = std::max(residual_m, std::hypot(d.x, d.y));
        residual_rad = std::max(residual_rad, std::abs(d.theta));
        moved_m = std::max(moved_m, ((T_map_grid * grid_poses[q]).translation() - (T_map_grid_ * grid_poses[q]).translation()).norm());
      }
      const double moved_rad = std::abs(Between(T_map_grid_, T_map_grid).theta);
      plan.rebuild |= residual_m > lc.rebuild_min_correction_m || residual_rad > lc.rebuild_min_correction_rad ||
                      moved_m > lc.apply_min_correction_m || moved_rad > lc.apply_min_correction_rad;
    }
    if (plan.rebuild) {
      for (const Robot& r : robots_) plan.rebuild &= r.last_node < 0 || r.travel_m - r.last_rebuild_travel_m >= lc.rebuild_every_m;
    }
    if (!plan.rebuild) {
      plan.none = true;
      plan.T_map_grid = T_map_grid_;
      return plan;
    }
  } else {
    // Only the map around the robots matters to tracking: the nodes near them, where they were
    // integrated (grid frame) and where the graph now puts them. A rigid move of them all moves
    // the grid's frame; anything else rebuilds the map around the robots.
    std::vector<int> near_nodes;
    std::vector<Pose2> grid_poses, map_poses;
    for (int k = 0; k < graph_.nodeCount(); ++k) {
      if (!in_grid_[static_cast<size_t>(k)] || !nearRobot(graph_.pose(k), lc.rebuild_radius_m)) continue;
      near_nodes.push_back(k);
      grid_poses.push_back(mapped_poses_[static_cast<size_t>(k)]);
      map_poses.push_back(graph_.pose(k));
    }
    const Pose2 T_map_grid = near_nodes.empty() ? T_map_grid_ : FitRigid(grid_poses, map_poses);
    double max_m = 0.0, max_rad = 0.0;
    for (int k : near_nodes) {
      const Pose2 d = Between(T_map_grid * mapped_poses_[static_cast<size_t>(k)], graph_.pose(k));
      max_m = std::max(max_m, std::hypot(d.x, d.y));
      max_rad = std::max(max_rad, std::abs(d.theta));
    }
    if (max_m > lc.rebuild_min_correction_m || max_rad > lc.rebuild_min_correction_rad) {
      for (const Robot& r : robots_) plan.rebuild |= r.last_node >= 0 && r.travel_m - r.last_rebuild_travel_m >= lc.rebuild_every_m;
    }
    plan.T_map_grid = T_map_grid;
  }
  if (plan.rebuild) plan.T_map_grid = Pose2::Identity();
  // Tracking continues where the graph put each robot's last node, in the grid's frame.
  const Pose2 T_grid_map = plan.T_map_grid.inverse();
  for (size_t i = 0; i < robots_.size(); ++i) {
    const Robot& r = robots_[i];
    if (r.last_node < 0) continue;
    plan.robots.push_back({static_cast<int>(i), r.last_node, r.T_grid_last_node, T_grid_map * graph_.pose(r.last_node)});
  }
  return plan;
}

IntegrationConfig GlobalSlam::rebuildIntegration(bool full) const {
  const LoopClosureConfig& lc = config_.loop_closure;
  IntegrationConfig integration = unsmoothed_integration_;  // the nodes keep their scans smoothed
  if (!full) integration.free_band_m = lc.rebuild_free_band_m;
  if (!full && lc.rebuild_max_range_m > 0.0) {
    integration.max_range_m = std::min(integration.max_range_m, lc.rebuild_max_range_m);
    integration.no_return_clear_m = std::min(integration.no_return_clear_m, integration.max_range_m);
  }
  return integration;
}

TsdGrid GlobalSlam::buildGrid(bool full, std::vector<int>* in_grid) {
  ScopedTimer timer(&stats_.rebuild_s);
  const LoopClosureConfig& lc = config_.loop_closure;
  const IntegrationConfig integration = rebuildIntegration(full);
  TsdGrid grid(config_.grid);
  in_grid->clear();
  for (int k = 0; k < graph_.nodeCount(); ++k) {
    const Pose2 T_map_node = graph_.pose(k);
    const Node& n = nodes_[static_cast<size_t>(k)];
    if (!n.inMaps() || (!full && !nearRobot(T_map_node, lc.rebuild_local_m))) continue;
    Integrate(grid, n.data->scan, T_map_node, integration, n.data->excluded.empty() ? nullptr : &n.data->excluded);
    in_grid->push_back(k);
  }
  return grid;
}

void GlobalSlam::integrateNode(TsdGrid* grid, int node) {
  ScopedTimer timer(&stats_.rebuild_s);
  const Node& n = nodes_[static_cast<size_t>(node)];
  if (!n.inMaps()) return;
  Integrate(*grid, n.data->scan, graph_.pose(node), rebuildIntegration(false),
            n.data->excluded.empty() ? nullptr : &n.data->excluded);
}

void GlobalSlam::applyCorrection(const MapCorrection& plan, const std::vector<int>& in_grid) {
  unapplied_ = plan.none;
  if (plan.none) return;
  if (plan.rebuild) {
    std::fill(in_grid_.begin(), in_grid_.end(), 0);
    for (int k : in_grid) {
      mapped_poses_[static_cast<size_t>(k)] = graph_.pose(k);
      in_grid_[static_cast<size_t>(k)] = 1;
    }
    for (Robot& q : robots_) q.last_rebuild_travel_m = q.travel_m;
    ++stats_.map_rebuilds;
  }
  T_map_grid_ = plan.T_map_grid;
  for (const MapCorrection::RobotMove& move : plan.robots) {
    Robot& r = robots_[static_cast<size_t>(move.robot)];
    if (r.last_node == move.node) r.T_grid_last_node = move.T_grid_node_new;
  }
  ++stats_.corrections;
}

RefinementResult GlobalSlam::refine() {
  RefinementResult result;
  const RefinementConfig& rc = config_.refinement;
  const int n = graph_.nodeCount();
  if (!config_.loop_closure.enabled || !rc.enabled || n < 2 || refined_nodes_ >= n) return result;
  const int first = std::max(1, refined_nodes_);
  refined_nodes_ = n;
  // Each robot's nodes in order, for the partners' submaps.
  std::vector<std::vector<int>> by_robot(robots_.size());
  std::vector<int> position(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    auto& list = by_robot[static_cast<size_t>(nodes_[static_cast<size_t>(k)].robot)];
    position[static_cast<size_t>(k)] = static_cast<int>(list.size());
    list.push_back(k);
  }
  // Matches first, all at the poses the run ended with; then one optimization.
  std::vector<PoseGraphEdge> edges;
  std::vector<std::pair<double, int>> partners;
  std::vector<std::pair<const ScanCloud*, Pose2>> clouds;
  std::vector<Eigen::Vector2d> points;
  const Eigen::Matrix3d information = DiagonalInformation(rc.sigma_translation_m, rc.sigma_rotation_rad);
  for (int k = first; k < n; ++k) {
    const Node& me = nodes_[static_cast<size_t>(k)];
    if (!me.data) continue;  // released: its place is served by the node that covers it
    const Pose2 T_map_node = graph_.pose(k);
    // At most max_points of the scan's points, evenly spread.
    points.clear();
    const std::vector<Eigen::Vector2d>& mine = me.data->points;
    const size_t count = mine.size(), used = std::min(count, static_cast<size_t>(rc.max_points));
    for (size_t q = 0; q < used; ++q) points.push_back(mine[q * count / used]);
    partners.clear();
    for (int j = 0; j < k; ++j) {
      if (!nodes_[static_cast<size_t>(j)].inMaps()) continue;
      const double d = (graph_.pose(j).translation() - T_map_node.translation()).norm();
      if (d <= rc.radius_m) partners.emplace_back(d, j);
    }
    // Nearest first; with partner_spacing_nodes, skipping a partner whose submap would nearly
    // repeat a taken one's.
    std::sort(partners.begin(), partners.end());
    size_t kept = 0;
    for (size_t q = 0; q < partners.size() && kept < static_cast<size_t>(rc.max_pairs_per_node); ++q) {
      const int j = partners[q].second;
      bool repeats = false;
      for (size_t t = 0; t < kept && !repeats && rc.partner_spacing_nodes > 0; ++t) {
        const int o = partners[t].second;
        repeats = nodes_[static_cast<size_t>(o)].robot == nodes_[static_cast<size_t>(j)].robot &&
                  std::abs(position[static_cast<size_t>(o)] - position[static_cast<size_t>(j)]) < rc.partner_spacing_nodes;
      }
      if (!repeats) partners[kept++] = partners[q];
    }
    partners.resize(kept);
    for (const auto& partner : partners) {
      const int j = partner.second;
      const std::vector<int>& path = by_robot[static_cast<size_t>(nodes_[static_cast<size_t>(j)].robot)];
      const int at = position[static_cast<size_t>(j)];
      clouds.clear();
      for (int q = std::max(0, at - rc.submap_half_nodes);
           q <= std::min(static_cast<int>(path.size()) - 1, at + rc.submap_half_nodes); ++q) {
        const int node = path[static_cast<size_t>(q)];
        const Node& q_node = nodes_[static_cast<size_t>(node)];
        if (node != k && q_node.inMaps()) clouds.emplace_back(&q_node.data->cloud, graph_.pose(node));
      }
      ++result.pairs_tried;
      const VirtualScan model = RenderClouds(clouds, T_map_node, kSubmapRays, config_.localizer.raycast.max_range_m);
      if (model.hitCount() < 20) continue;
      const Registration reg = RegisterPointToLine(points, model, T_map_node, config_.localizer.registration);
      if (!reg.accepted || reg.inlier_ratio < rc.min_inlier_ratio || reg.rms_m > rc.max_rms_m) continue;
      edges.push_back({j, k, Between(graph_.pose(j), reg.T_map_sensor), information, rc.robust_scale});
    }
  }
  for (const PoseGraphEdge& edge : edges) graph_.addEdge(edge);
  result.pairs_matched = static_cast<int>(edges.size());
  if (!edges.empty()) result.solved = graph_.optimize(PoseGraphOptimizeConfig{}).solved;
  return result;
}

bool GlobalSlam::gridDiffersFromGraph() const {
  for (int k = 0; k < graph_.nodeCount(); ++k) {
    if (!nodes_[static_cast<size_t>(k)].inMaps()) continue;
    const Pose2 d = Between(mapped_poses_[static_cast<size_t>(k)], graph_.pose(k));
    if (std::hypot(d.x, d.y) > 1e-6 || std::abs(d.theta) > 1e-7) return true;
  }
  return false;
}

}  // namespace tsdslam::slam

namespace tsdslam::slam {

namespace {

bool Finite(const Pose2& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta); }

}  // namespace

void GlobalSlam::State::gridFromGraph() {
  for (Node& n : nodes) {
    n.T_grid_mapped = n.T_map_node;
    n.in_grid = !n.probe && n.has_scan;
  }
  for (Robot& r : robots) {
    if (r.last_node >= 0 && static_cast<size_t>(r.last_node) < nodes.size()) {
      r.T_grid_last_node = nodes[static_cast<size_t>(r.last_node)].T_map_node;
    }
  }
  T_map_grid = Pose2::Identity();
  unapplied = false;
}

GlobalSlam::State GlobalSlam::exportState() const {
  State state;
  state.robots.reserve(robots_.size());
  for (const Robot& r : robots_) {
    state.robots.push_back({r.last_node, r.T_grid_last_node, r.travel_m, r.last_attempt_travel_m, r.last_closure_travel_m,
                            r.failed_since_closure, r.last_rebuild_travel_m,
                            std::vector<int>(r.to_release.begin(), r.to_release.end())});
  }
  // A node's first link is to its robot's previous node (addNode), when it has one.
  std::vector<uint8_t> robot_seen(robots_.size(), 0);
  state.nodes.reserve(nodes_.size());
  for (size_t k = 0; k < nodes_.size(); ++k) {
    const Node& n = nodes_[k];
    uint8_t& seen = robot_seen[static_cast<size_t>(n.robot)];
    const double step_m = seen && !links_[k].empty() ? links_[k].front().second : 0.0;
    seen = 1;
    State::Node& s = state.nodes.emplace_back();
    s.robot = n.robot;
    s.travel_m = n.travel_m;
    s.step_m = step_m;
    s.stamp_s = n.stamp_s;
    s.T_odom_sensor = n.T_odom_sensor;
    s.has_scan = n.data != nullptr;
    if (n.data) {
      s.scan = n.data->scan;
      s.excluded = n.data->excluded;
    }
    s.probe = n.probe;
    s.covered = n.covered;
    s.T_map_node = graph_.pose(static_cast<int>(k));
    s.T_grid_mapped = mapped_poses_[k];
    s.in_grid = in_grid_[k] != 0;
  }
  state.edges = graph_.edges();
  state.priors = graph_.priors();
  state.loop_closures = loop_closures_;
  state.stats = stats_;
  state.T_map_grid = T_map_grid_;
  state.unapplied = unapplied_;
  state.refined_nodes = refined_nodes_;
  return state;
}

std::string GlobalSlam::invalidState(const State& state) {
  const size_t n = state.nodes.size();
  auto node_ok = [&](int k) { return k >= 0 && static_cast<size_t>(k) < n; };
  std::vector<int> last_of_robot(state.robots.size(), -1);
  int released = 0;
  for (size_t k = 0; k < n; ++k) {
    const State::Node& node = state.nodes[k];
    const std::string which = "node " + std::to_string(k) + ": ";
    if (node.robot < 0 || static_cast<size_t>(node.robot) >= state.robots.size()) return which + "robot out of range";
    last_of_robot[static_cast<size_t>(node.robot)] = static_cast<int>(k);
    if (!Finite(node.T_map_node) || !Finite(node.T_grid_mapped) || !std::isfinite(node.travel_m) ||
        !std::isfinite(node.step_m) || !std::isfinite(node.stamp_s) || (node.T_odom_sensor && !Finite(*node.T_odom_sensor))) {
      return which + "value not finite";
    }
    if (node.probe && node.covered) return which + "a probe is never covered";
    if (!node.has_scan) {
      // Only what addNode lets go: a covered node or a probe, passed by its robot.
      if (!node.covered && !node.probe) return which + "released but neither covered nor a probe";
      ++released;
      continue;
    }
    const ScanGeometry& g = node.scan.geometry;
    if (g.beam_count < 1 || static_cast<size_t>(g.beam_count) != node.scan.ranges_m.size()) {
      return which + "ranges do not fit the scan geometry";
    }
    if (!std::isfinite(g.angle_min_rad) || !std::isfinite(g.angle_increment_rad) || !std::isfinite(g.range_min_m) ||
        !std::isfinite(g.range_max_m) || !(g.range_min_m < g.range_max_m)) {
      return which + "bad scan geometry";
    }
    if (!node.excluded.empty() && node.excluded.size() != node.scan.ranges_m.size()) return which + "excluded beams do not fit the scan";
  }
  if (released != state.stats.released_nodes) return "released nodes counted otherwise than the nodes without scans";
  for (size_t i = 0; i < state.robots.size(); ++i) {
    const State::Robot& r = state.robots[i];
    if (r.last_node != last_of_robot[i]) return "robot " + std::to_string(i) + ": last node is not its last";
    if (!Finite(r.T_grid_last_node) || !std::isfinite(r.travel_m) || !std::isfinite(r.last_attempt_travel_m) ||
        !std::isfinite(r.last_closure_travel_m) || !std::isfinite(r.last_rebuild_travel_m)) {
      return "robot " + std::to_string(i) + ": value not finite";
    }
    // Its covered nodes and probes that still hold their scans, in the order it made them.
    int previous = -1;
    for (int k : r.to_release) {
      const std::string which = "robot " + std::to_string(i) + ": node to release " + std::to_string(k);
      if (!node_ok(k) || k <= previous) return which + " out of range or order";
      const State::Node& node = state.nodes[static_cast<size_t>(k)];
      if (static_cast<size_t>(node.robot) != i) return which + " is another robot's";
      if (!node.has_scan || !(node.covered || node.probe)) return which + " has no scan or is neither covered nor a probe";
      previous = k;
    }
  }
  for (const PoseGraphEdge& e : state.edges) {
    if (!node_ok(e.from) || !node_ok(e.to)) return "edge between nodes out of range";
    if (!Finite(e.T_from_to) || !e.information.allFinite() || !std::isfinite(e.robust_scale) || e.robust_scale < 0.0) {
      return "edge value not finite";
    }
  }
  for (const PoseGraph::Prior& p : state.priors) {
    if (!node_ok(p.node)) return "prior on a node out of range";
    if (!Finite(p.T_map_node) || !p.information.allFinite()) return "prior value not finite";
  }
  for (const LoopClosure& l : state.loop_closures) {
    if (!node_ok(l.candidate) || !node_ok(l.node)) return "loop closure between nodes out of range";
  }
  if (state.refined_nodes < 0 || static_cast<size_t>(state.refined_nodes) > n) return "refined nodes out of range";
  if (!Finite(state.T_map_grid)) return "grid frame not finite";
  return {};
}

void GlobalSlam::importState(State state) {
  if (!robots_.empty() || !nodes_.empty()) throw std::logic_error("GlobalSlam::importState: only on a new GlobalSlam");
  if (const std::string why = invalidState(state); !why.empty()) throw std::invalid_argument("pose graph: " + why);
  for (const State::Robot& r : state.robots) {
    Robot robot;
    robot.last_node = r.last_node;
    robot.T_grid_last_node = r.T_grid_last_node;
    robot.travel_m = r.travel_m;
    robot.last_attempt_travel_m = r.last_attempt_travel_m;
    robot.last_closure_travel_m = r.last_closure_travel_m;
    robot.failed_since_closure = r.failed_since_closure;
    robot.last_rebuild_travel_m = r.last_rebuild_travel_m;
    robot.to_release.assign(r.to_release.begin(), r.to_release.end());
    robots_.push_back(std::move(robot));
  }
  // Clouds and match points as addNode makes them from the integrated scan (a localizer that
  // smooths otherwise than integration matches restored nodes by the integration's smoothing).
  const LocalizerConfig& loc = config_.localizer;
  std::vector<int> previous(robots_.size(), -1);
  for (size_t k = 0; k < state.nodes.size(); ++k) {
    State::Node& n = state.nodes[k];
    graph_.addNode(n.T_map_node);
    mapped_poses_.push_back(n.T_grid_mapped);
    in_grid_.push_back(n.in_grid ? 1 : 0);
    links_.emplace_back();
    int& prev = previous[static_cast<size_t>(n.robot)];
    if (prev >= 0) {
      links_[static_cast<size_t>(prev)].emplace_back(static_cast<int>(k), n.step_m);
      links_[k].emplace_back(prev, n.step_m);
    }
    prev = static_cast<int>(k);
    Node made{n.robot, n.travel_m, n.stamp_s, n.T_odom_sensor, nullptr, n.probe};
    made.covered = n.covered;
    if (n.has_scan) {
      n.scan.stamp_s = n.stamp_s;
      n.scan.T_odom_sensor = n.T_odom_sensor;
      ScanCloud cloud = MakeScanCloud(n.scan, loc.match_max_range_m);
      std::vector<Eigen::Vector2d> points = MatchPoints(n.scan, loc);
      cloud.points_sensor.shrink_to_fit();
      cloud.normals_sensor.shrink_to_fit();
      points.shrink_to_fit();
      made.data = std::make_shared<const NodeData>(
          NodeData{std::move(n.scan), std::move(n.excluded), std::move(cloud), std::move(points)});
    }
    nodes_.push_back(std::move(made));
  }
  for (const PoseGraphEdge& e : state.edges) graph_.addEdge(e);
  for (const PoseGraph::Prior& p : state.priors) graph_.addPrior(p.node, p.T_map_node, p.information);
  for (const LoopClosure& l : state.loop_closures) {
    links_[static_cast<size_t>(l.candidate)].emplace_back(l.node, 0.0);
    links_[static_cast<size_t>(l.node)].emplace_back(l.candidate, 0.0);
  }
  loop_closures_ = std::move(state.loop_closures);
  stats_ = state.stats;
  T_map_grid_ = state.T_map_grid;
  unapplied_ = state.unapplied;
  refined_nodes_ = state.refined_nodes;
}

}  // namespace tsdslam::slam
