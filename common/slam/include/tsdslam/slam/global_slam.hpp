#pragma once
// The global part of multi-robot SLAM over one shared map (loop_closure.hpp tells the method):
// every scan integrated into the grid, of any robot, becomes a node of one pose graph; new nodes
// search for loops against older nodes of their own robot and of the others; a closure
// optimizes the graph, and the correction reaches the map either as a new frame of the grid
// (T_map_grid, when the map around the robots moved rigidly) or as a grid rebuilt from the
// nodes at their corrected poses. Tracking (RobotTracker) runs in the grid's frame; the graph
// is in the map's.
//
// Not thread safe: one owner at a time (SequentialSlam, or the server's global SLAM thread). It
// never touches the live grid: buildGrid makes a new one, and the owner swaps it in. Pure: no
// threads, no logging.

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "tsdslam/slam/localizer.hpp"
#include "tsdslam/slam/loop_closure.hpp"
#include "tsdslam/slam/pose_graph.hpp"
#include "tsdslam/slam/slam_config.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::slam {

struct RefinementResult {
  int pairs_tried = 0;
  int pairs_matched = 0;  // edges added
  bool solved = false;    // the optimization ran (false: nothing to refine, or singular)
};

struct GlobalSlamStats {
  int nodes = 0;
  int probe_nodes = 0;  // of them: failed scans of lost robots (LoopClosureConfig::probe_when_lost)
  int loop_attempts = 0;
  int loops_closed = 0;
  int loops_between_robots = 0;  // of them: a node of one robot matched against another's
  int loop_retries = 0;  // nodes that searched again after a closure moved them far
  int map_rebuilds = 0;
  int released_nodes = 0;  // nodes that let their scans go (LoopClosureConfig::covered_radius_m)
  int corrections = 0;   // closures whose correction reached the map (a new grid frame or a rebuild)
  // Where the time went (steady clock, seconds): searching for and closing loops (with the graph
  // optimizations), rebuilding the map.
  double loop_closure_s = 0.0;
  double rebuild_s = 0.0;
};

/// How the grid and the robots follow the graph after a closure (GlobalSlam::planCorrection).
struct MapCorrection {
  /// Nothing to apply to tracking (see LoopClosureConfig::apply_min_correction_m).
  bool none = false;
  bool rebuild = false;  // the grid must be rebuilt from the nodes (buildGrid)
  Pose2 T_map_grid;      // the grid's frame in the map's afterwards (identity after a rebuild)
  /// Each robot with a node: its last node in the grid's frame before and after; its tracking
  /// pose keeps its offset from that node (RobotTracker::correct).
  struct RobotMove {
    int robot;
    int node;
    Pose2 T_grid_node_old, T_grid_node_new;
  };
  std::vector<RobotMove> robots;
};

/// A scan integrated at T_grid_sensor is far enough from its robot's last node, at T_grid_node,
/// to become a node itself (LoopClosureConfig::node_min_*; covered_node_min_* when that node is
/// covered).
bool NodeStepWanted(const LoopClosureConfig& config, const Pose2& T_grid_node, const Pose2& T_grid_sensor,
                    bool last_covered = false);

class GlobalSlam {
 public:
  /// Throws std::invalid_argument when the config is invalid.
  explicit GlobalSlam(const SlamConfig& config);

  /// Adds a robot; returns its index.
  int addRobot();
  int robotCount() const { return static_cast<int>(robots_.size()); }

  /// Scans of the robot that counted as evidence of being lost (TrackResult::failed).
  void countFailures(int robot, int scans);
  /// A lost robot's failed scan (tracked at localized.T_map_sensor in the grid's frame) should
  /// become a probe node (LoopClosureConfig::probe_when_lost).
  bool probeWanted(int robot, const LocalizeResult& localized) const;

  /// The robot's next node at T_grid_sensor (the grid's frame), chained to its last one.
  /// integrated: the scan smoothed as integration saw it; excluded: beams left out (footprint
  /// filter; null: none); tracking_information: the registration's (null: none; the tracking
  /// edge is isotropic without it or without wheel odometry); T_grid_mapped: where the scan lies
  /// in the grid when not at T_grid_sensor (a scan integrated before a correction moved the
  /// robot's frame). Returns the node's index.
  int addNode(int robot, const LaserScan& scan, LaserScan integrated, const std::vector<uint8_t>* excluded,
              const Pose2& T_grid_sensor, const Eigen::Matrix3d* tracking_information, bool probe,
              const Pose2* T_grid_mapped = nullptr);
  /// The robot's scan integrated at T_grid_sensor should become a node (LoopClosureConfig::node_min_*).
  bool nodeWanted(int robot, const Pose2& T_grid_sensor) const;
  /// A loop search from the robot's new node when one is due (with the retries of the nodes the
  /// closure moved far, and the optimization); true when a loop closed.
  bool attemptLoop(int robot, int node);

  /// After a closure: whether the map around the robots moved rigidly (a new grid frame) or must
  /// be rebuilt, and where each robot's last node now lies in the grid's frame. Changes nothing.
  MapCorrection planCorrection() const;
  /// A new grid from the nodes at their graph poses (in the map's frame): those near the robots
  /// with a band in front of each return (LoopClosureConfig::rebuild_*), or, full, every scan at
  /// its whole range. The nodes it took are in_grid_out (for commitGrid).
  TsdGrid buildGrid(bool full, std::vector<int>* in_grid_out);
  /// Integrates a node made after buildGrid into the grid being rebuilt, at its graph pose, as
  /// buildGrid would have (a node made in the rebuilt grid's frame, after applyCorrection).
  void integrateNode(TsdGrid* grid, int node);
  /// The owner adopted the plan: a rebuilt grid holding `in_grid` (plan.rebuild), or the new
  /// grid frame. Afterwards each robot's last node lies at plan's T_grid_node_new.
  void applyCorrection(const MapCorrection& plan, const std::vector<int>& in_grid);

  /// Refinement (RefinementConfig): dense matches of every node made since the last call against
  /// its neighbours, then one optimization. Run after the last scan, or while the robots rest;
  /// does nothing without loop closure or new nodes.
  RefinementResult refine();
  /// True when some node's graph pose differs from where it is in the grid (finish: rebuild).
  bool gridDiffersFromGraph() const;

  const Pose2& T_map_grid() const { return T_map_grid_; }
  const PoseGraph& graph() const { return graph_; }
  int nodeCount() const { return graph_.nodeCount(); }
  /// The robot's last node (-1: none) and its pose in the grid's frame.
  int lastNode(int robot) const { return robots_[static_cast<size_t>(robot)].last_node; }
  /// The robot's last node is covered (LoopClosureConfig::covered_radius_m).
  bool lastNodeCovered(int robot) const {
    const int last = lastNode(robot);
    return last >= 0 && nodes_[static_cast<size_t>(last)].covered;
  }
  const Pose2& lastNodeGridPose(int robot) const { return robots_[static_cast<size_t>(robot)].T_grid_last_node; }
  int nodeRobot(int node) const { return nodes_[static_cast<size_t>(node)].robot; }
  double nodeStamp(int node) const { return nodes_[static_cast<size_t>(node)].stamp_s; }
  const GlobalSlamStats& stats() const { return stats_; }

  /// A node's scan as integration saw it (ranges smoothed) and the beams left out of it; null
  /// once the node let its scan go (LoopClosureConfig::covered_radius_m). What they point at
  /// stays unchanged, and alive while a copy is held: a reader may use them without the owner's
  /// lock once it got them under it.
  struct NodeScan {
    std::shared_ptr<const LaserScan> scan;
    std::shared_ptr<const std::vector<uint8_t>> excluded;  // empty: none
    bool probe;
  };
  NodeScan nodeScan(int node) const;
  /// Nodes that let their scans go (covered by an older node's).
  int releasedNodes() const { return stats_.released_nodes; }

  /// A loop closed: the match of the node's scan against the submap around the candidate, as
  /// the relative pose of the node in the candidate's frame (what the loop edge measures).
  struct LoopClosure {
    int candidate, node;
    double candidate_stamp_s, node_stamp_s;
    Pose2 T_candidate_node;
    bool retry;  // found by a node a closure moved far (loop_closure.retry_min_correction_m)
  };
  const std::vector<LoopClosure>& loopClosures() const { return loop_closures_; }

  /// Everything the GlobalSlam holds but what it derives from it (the nodes' clouds and match
  /// points, the driving between nodes through the graph): what a snapshot keeps so that a
  /// restarted owner continues the same graph (exportState, importState). Frames as in the
  /// GlobalSlam: T_map_* the graph's, T_grid_* the tracking grid's.
  struct State {
    struct Robot {
      int last_node = -1;
      Pose2 T_grid_last_node;
      double travel_m = 0.0;
      double last_attempt_travel_m = -1e9;
      double last_closure_travel_m = 0.0;
      int failed_since_closure = 0;
      double last_rebuild_travel_m = 0.0;
      std::vector<int> to_release;  // covered nodes and probes still holding their scans, oldest first
    };
    struct Node {
      int robot = 0;
      double travel_m = 0.0;    // the robot's driving up to the node
      double step_m = 0.0;      // of it: from the robot's previous node (0: its first)
      double stamp_s = 0.0;     // the scan's
      std::optional<Pose2> T_odom_sensor;  // the scan's
      /// The node still holds its scan (false: released, LoopClosureConfig::covered_radius_m;
      /// scan and excluded are then empty and ignored).
      bool has_scan = true;
      LaserScan scan;           // as integration saw it (ranges smoothed); its stamp and odometry are the node's
      std::vector<uint8_t> excluded;  // footprint filter's beams (empty: none)
      bool probe = false;
      bool covered = false;
      Pose2 T_map_node;         // the graph's pose
      Pose2 T_grid_mapped;      // where it lies in the grid
      bool in_grid = true;
    };
    std::vector<Robot> robots;
    std::vector<Node> nodes;
    std::vector<PoseGraphEdge> edges;
    std::vector<PoseGraph::Prior> priors;
    std::vector<LoopClosure> loop_closures;
    GlobalSlamStats stats;
    Pose2 T_map_grid = Pose2::Identity();
    bool unapplied = false;
    int refined_nodes = 0;

    /// The owner's grid holds every node that keeps its scan, but the probes, at its graph pose
    /// (a grid rebuilt from the graph, as buildGrid(true) makes it): the grid's frame becomes the
    /// graph's.
    void gridFromGraph();
  };
  /// A copy of the state (the scans the nodes still hold included).
  State exportState() const;
  /// Why the state cannot be imported (an index out of range, a scan whose ranges do not fit
  /// its geometry, a pose not finite, a node to release that is neither covered nor a probe,
  /// ...); empty when it can.
  static std::string invalidState(const State& state);
  /// Takes a state over (robots, nodes, graph, loops, counters), recomputing what it derives from
  /// the scans kept (clouds, match points) with this GlobalSlam's config; robots added afterwards
  /// get the next indices. Only on a GlobalSlam without robots. Throws std::invalid_argument with
  /// invalidState's reason.
  void importState(State state);

 private:
  struct Robot {
    int last_node = -1;
    Pose2 T_grid_last_node;         // the last node's pose in the grid's frame (tracking's)
    double travel_m = 0.0;          // driven so far (over nodes)
    double last_attempt_travel_m = -1e9;
    double last_closure_travel_m = 0.0;
    int failed_since_closure = 0;   // registrations judged failed since the last closure
    double last_rebuild_travel_m = 0.0;
    std::deque<int> to_release;     // covered nodes and probes, oldest first
  };
  // What a node needs to be matched against and mapped from; a covered node lets it go.
  struct NodeData {
    LaserScan scan;                 // ranges smoothed as integration smooths them
    std::vector<uint8_t> excluded;  // footprint filter's beams (empty: none)
    ScanCloud cloud;                // for submaps (loop closure)
    std::vector<Eigen::Vector2d> points;  // MatchPoints of the scan, for closing loops
  };
  struct Node {
    int robot;
    double travel_m;
    double stamp_s;
    std::optional<Pose2> T_odom_sensor;  // the scan's, for the wheel odometry's edge
    std::shared_ptr<const NodeData> data;  // null once released
    /// A lost robot's scan that failed to register, kept only to search for loops from and
    /// for the graph (LoopClosureConfig::probe_when_lost): never in the map or a submap.
    bool probe = false;
    /// Made near an older node that keeps its scan (covered_radius_m): lets its own go once its
    /// robot has driven release_after_travel_m past it.
    bool covered = false;
    // In submaps, map rebuilds and the export.
    bool inMaps() const { return !probe && data != nullptr; }
  };
  // An accepted match of a node against the submap around an older one.
  struct LoopMatch {
    int candidate;
    Pose2 T_map_sensor;  // where the match puts the node
    double score;        // correlative score, 0..1
    Eigen::Matrix3d information;  // the match's own (ICP), about the sensor in map axes
  };

  // An older node that keeps its scan lies within covered_radius_m and covered_rotation_rad of
  // the node (not on its own stretch of driving).
  bool coveredByOlder(int node) const;
  // The robot's covered nodes (and probes) it has driven release_after_travel_m past let their
  // scans go.
  void releasePassed(int robot);
  // Nodes a and b lie on one robot's path less than min_travel_m apart (no loop between them).
  bool sameStretch(const Node& a, const Node& b) const;
  // retry: an older node searching again after a correction moved it (never "lost").
  bool tryCloseLoop(int robot, int node, bool retry = false);
  // The nodes a closure (by node `closing`) moved more than retry_min_correction_m, one per
  // retry_spacing_m of each robot's driving, not the closing node's own stretch.
  std::vector<int> movedNodes(const std::vector<Pose2>& before, int closing) const;
  // Driving from node `from` to every node through the graph (a closed loop counts as none).
  std::vector<double> drivingThroughGraph(int from) const;
  std::optional<LoopMatch> matchSubmap(int node, int candidate, double window_m, double window_rad, bool wide) const;
  // The node pose lies within radius_m of some robot's last node (radius 0: always).
  bool nearRobot(const Pose2& T_map_node, double radius_m) const;
  IntegrationConfig rebuildIntegration(bool full) const;

  SlamConfig config_;
  IntegrationConfig unsmoothed_integration_;  // config_.integration for scans smoothed already
  std::vector<Robot> robots_;
  std::deque<Node> nodes_;  // a deque: nodes never move (see nodeScan)
  // Per node: its neighbours in the graph with the driving between them (0 for a closed loop).
  std::vector<std::vector<std::pair<int, double>>> links_;
  PoseGraph graph_;
  std::vector<Pose2> mapped_poses_;  // node poses in the grid's frame, where they were integrated (a probe: where it was made)
  std::vector<uint8_t> in_grid_;     // the node is in the grid (a local rebuild leaves some out)
  // The grid's frame in the graph's: a correction that moves the map around the robots rigidly
  // moves this instead of rebuilding the map.
  Pose2 T_map_grid_ = Pose2::Identity();
  bool unapplied_ = false;  // the last correction was not applied to tracking (MapCorrection::none)
  GlobalSlamStats stats_;
  std::vector<LoopClosure> loop_closures_;
  int refined_nodes_ = 0;  // nodes refine() has matched
};

}  // namespace tsdslam::slam
