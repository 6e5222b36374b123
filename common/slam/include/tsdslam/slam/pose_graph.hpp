#pragma once
// A 2D pose graph and its least-squares optimizer (Gauss-Newton on SE(2), sparse Cholesky):
// nodes are robot poses in the map frame, edges measured relative poses T_i_j with an
// information matrix. Loop-closure edges carry a Cauchy kernel, so that a wrong closure pulls
// with bounded force instead of bending the whole trajectory. Pure: Eigen and the standard
// library only.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "tsdslam/slam/pose2.hpp"

namespace tsdslam::slam {

/// Information of independent errors with these sigmas over (x, y, theta).
inline Eigen::Matrix3d DiagonalInformation(double sigma_m, double sigma_rad) {
  return Eigen::Vector3d(1.0 / (sigma_m * sigma_m), 1.0 / (sigma_m * sigma_m), 1.0 / (sigma_rad * sigma_rad))
      .asDiagonal();
}

struct PoseGraphEdge {
  int from = 0;  // node i
  int to = 0;    // node j
  Pose2 T_from_to;  // measured pose of node j in the frame of node i
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();  // over (x, y, theta)
  /// Cauchy kernel scale in sigmas (chi = sqrt of the edge's chi2); 0: plain least squares.
  double robust_scale = 0.0;
};

struct PoseGraphOptimizeConfig {
  int max_iterations = 15;
  /// Stop when no node moves more than this in an iteration.
  double converged_translation_m = 1e-4;
  double converged_rotation_rad = 1e-5;
};

struct PoseGraphOptimizeResult {
  int iterations = 0;
  double initial_chi2 = 0.0;
  double final_chi2 = 0.0;
  bool solved = false;  // false when the system was singular (nodes left unchanged)
};

class PoseGraph {
 public:
  int addNode(const Pose2& T_map_node);
  void addEdge(const PoseGraphEdge& edge);
  /// A prior holding node i at T_map_node (anchors the gauge; one per robot's first node).
  void addPrior(int node, const Pose2& T_map_node, const Eigen::Matrix3d& information);

  PoseGraphOptimizeResult optimize(const PoseGraphOptimizeConfig& config);

  const Pose2& pose(int node) const { return poses_[static_cast<size_t>(node)]; }
  void setPose(int node, const Pose2& T_map_node) { poses_[static_cast<size_t>(node)] = T_map_node; }
  int nodeCount() const { return static_cast<int>(poses_.size()); }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  /// Chi2 of one edge at the current poses.
  double edgeChi2(const PoseGraphEdge& edge) const;

  /// A prior (addPrior), as given.
  struct Prior {
    int node = 0;
    Pose2 T_map_node;
    Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
  };
  const std::vector<Prior>& priors() const { return priors_; }

 private:
  std::vector<Pose2> poses_;
  std::vector<PoseGraphEdge> edges_;
  std::vector<Prior> priors_;
};

}  // namespace tsdslam::slam
