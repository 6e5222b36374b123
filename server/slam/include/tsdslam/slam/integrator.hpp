#pragma once
// Map update of the paper (Algorithm 3, Eq. 1-4): cells in the sensor's field of view are back
// projected to their beam, their signed distance to that beam's measurement (positive in front
// of the surface) is truncated and folded into the cell's weighted running average.

#include <cstdint>
#include <string>
#include <vector>

#include "tsdslam/slam/pose2.hpp"
#include "tsdslam/slam/scan.hpp"
#include "tsdslam/slam/tsd_grid.hpp"

namespace tsdslam::slam {

struct IntegrationConfig {
  /// Returns farther than this are not integrated (seed code: 30 m); their rays still clear
  /// free space up to it.
  double max_range_m = 30.0;
  /// Beams with no return clear free space up to this range (0 disables): an open doorway is
  /// free, but a black or glass wall that gave no echo is not erased beyond it.
  double no_return_clear_m = 3.0;
  /// Range denoising before integration (SmoothRanges): neighbours on each side of a beam in
  /// the line fit (0 disables), and the largest RMS residual of a fit taken as a flat surface.
  int smoothing_half_window_beams = 3;
  double smoothing_max_residual_m = 0.02;

  std::string validate() const;
};

struct IntegrationResult {
  int beams_used = 0;
  int cells_updated = 0;
  int partitions_allocated = 0;
};

/// Integrates one scan taken at T_map_sensor into the grid. Beams with beam_excluded[i] != 0
/// (e.g. those ending on another robot, Algorithm 4) are left out entirely. Needs exclusive
/// access to the grid.
IntegrationResult Integrate(TsdGrid& grid, const LaserScan& scan, const Pose2& T_map_sensor,
                            const IntegrationConfig& config,
                            const std::vector<uint8_t>* beam_excluded = nullptr);

}  // namespace tsdslam::slam
