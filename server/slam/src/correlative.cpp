#include "tsdslam/slam/correlative.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace tsdslam::slam {

std::string CorrelativeConfig::validate() const {
  std::ostringstream why;
  if (!(window_translation_m >= 0.0 && window_rotation_rad >= 0.0)) why << "windows must be >= 0";
  else if (!(coarse_step_m > 0 && coarse_step_rad > 0 && fine_step_m > 0 && fine_step_rad > 0)) why << "steps must be positive";
  else if (fine_step_m > coarse_step_m || fine_step_rad > coarse_step_rad) why << "fine steps must not exceed coarse steps";
  else if (candidates < 1) why << "candidates below 1";
  else if (max_points < 3) why << "max_points below 3";
  return why.str();
}

namespace {

// A likelihood field over the model's hit points: each cell holds exp(-d^2 / 2 sigma^2) of the
// distance d to the nearest model point (cut off at 3 sigma).
class LikelihoodField {
 public:
  LikelihoodField(const VirtualScan& model, double resolution_m, double margin_m)
      : inv_res_(1.0 / resolution_m) {
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (const auto& h : model.hits) {
      if (!h.hit) continue;
      lo = lo.cwiseMin(h.point_map);
      hi = hi.cwiseMax(h.point_map);
    }
    lo.array() -= margin_m;
    hi.array() += margin_m;
    origin_ = lo;
    width_ = static_cast<int>(std::ceil((hi.x() - lo.x()) * inv_res_)) + 1;
    height_ = static_cast<int>(std::ceil((hi.y() - lo.y()) * inv_res_)) + 1;
    values_.assign(static_cast<size_t>(width_) * height_, 0.0f);
    // Kernel exp(-d^2 / 2 sigma^2), sigma = one cell, tabulated over whole-cell offsets: the
    // field only has to bring ICP into its basin, so the point is snapped to its cell.
    constexpr int kRadius = 3;
    float kernel[2 * kRadius + 1][2 * kRadius + 1];
    for (int dy = -kRadius; dy <= kRadius; ++dy) {
      for (int dx = -kRadius; dx <= kRadius; ++dx) {
        kernel[dy + kRadius][dx + kRadius] = static_cast<float>(std::exp(-0.5 * (dx * dx + dy * dy)));
      }
    }
    for (const auto& h : model.hits) {
      if (!h.hit) continue;
      const int cx = static_cast<int>((h.point_map.x() - origin_.x()) * inv_res_);
      const int cy = static_cast<int>((h.point_map.y() - origin_.y()) * inv_res_);
      for (int y = std::max(0, cy - kRadius); y <= std::min(height_ - 1, cy + kRadius); ++y) {
        float* row = &values_[static_cast<size_t>(y) * width_];
        const float* k = kernel[y - cy + kRadius];
        for (int x = std::max(0, cx - kRadius); x <= std::min(width_ - 1, cx + kRadius); ++x) {
          row[x] = std::max(row[x], k[x - cx + kRadius]);
        }
      }
    }
  }

  float at(double x_map, double y_map) const {
    const int x = static_cast<int>(std::floor((x_map - origin_.x()) * inv_res_));
    const int y = static_cast<int>(std::floor((y_map - origin_.y()) * inv_res_));
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return 0.0f;
    return values_[static_cast<size_t>(y) * width_ + x];
  }

 private:
  double inv_res_;
  Eigen::Vector2d origin_;
  int width_ = 0, height_ = 0;
  std::vector<float> values_;
};

struct Candidate {
  double score;
  Pose2 pose;
};

// Scores every pose on a (translation, rotation) grid around center; returns the best ones.
std::vector<Candidate> Search(const LikelihoodField& field, const std::vector<Eigen::Vector2d>& pts,
                              const Pose2& center, const Pose2& guess, double half_t, double half_r,
                              double step_t, double step_r, int keep, const CorrelativeConfig& cfg) {
  const int nt = static_cast<int>(std::round(half_t / step_t));
  const int nr = static_cast<int>(std::round(half_r / step_r));
  std::vector<Candidate> best;
  std::vector<Eigen::Vector2d> rotated(pts.size());
  const double inv_n = 1.0 / static_cast<double>(pts.size());
  const double prior_t = cfg.prior_weight / (cfg.prior_sigma_translation_m * cfg.prior_sigma_translation_m);
  const double prior_r = cfg.prior_weight / (cfg.prior_sigma_rotation_rad * cfg.prior_sigma_rotation_rad);
  for (int ir = -nr; ir <= nr; ++ir) {
    const double theta = center.theta + ir * step_r;
    const double c = std::cos(theta), s = std::sin(theta);
    for (size_t i = 0; i < pts.size(); ++i) {
      rotated[i] = {c * pts[i].x() - s * pts[i].y(), s * pts[i].x() + c * pts[i].y()};
    }
    const double dtheta = WrapAngle(theta - guess.theta);
    for (int iy = -nt; iy <= nt; ++iy) {
      const double ty = center.y + iy * step_t;
      for (int ix = -nt; ix <= nt; ++ix) {
        const double tx = center.x + ix * step_t;
        double sum = 0.0;
        for (const auto& p : rotated) sum += field.at(p.x() + tx, p.y() + ty);
        const double ddx = tx - guess.x, ddy = ty - guess.y;
        const double score = sum * inv_n - prior_t * (ddx * ddx + ddy * ddy) - prior_r * dtheta * dtheta;
        if (static_cast<int>(best.size()) < keep || score > best.back().score) {
          Candidate cand{score, {tx, ty, WrapAngle(theta)}};
          best.insert(std::upper_bound(best.begin(), best.end(), cand,
                                       [](const Candidate& a, const Candidate& b) { return a.score > b.score; }),
                      cand);
          if (static_cast<int>(best.size()) > keep) best.pop_back();
        }
      }
    }
  }
  return best;
}

}  // namespace

CorrelativeResult MatchCorrelative(const std::vector<Eigen::Vector2d>& points_sensor,
                                   const VirtualScan& model, const Pose2& T_map_sensor_guess,
                                   const CorrelativeConfig& config) {
  CorrelativeResult result;
  result.T_map_sensor = T_map_sensor_guess;
  if (points_sensor.size() < 3 || model.hitCount() < 3) return result;
  std::vector<Eigen::Vector2d> pts;
  const size_t stride = std::max<size_t>(1, (points_sensor.size() + config.max_points - 1) / config.max_points);
  for (size_t i = 0; i < points_sensor.size(); i += stride) pts.push_back(points_sensor[i]);
  result.points = static_cast<int>(pts.size());

  const LikelihoodField coarse(model, config.coarse_step_m, config.window_translation_m + 3 * config.coarse_step_m);
  const LikelihoodField fine(model, config.fine_step_m, config.window_translation_m + 3 * config.coarse_step_m);
  const std::vector<Candidate> coarse_best =
      Search(coarse, pts, T_map_sensor_guess, T_map_sensor_guess, config.window_translation_m,
             config.window_rotation_rad, config.coarse_step_m, config.coarse_step_rad,
             config.candidates, config);
  Candidate best{-1e300, T_map_sensor_guess};
  for (const Candidate& c : coarse_best) {
    const std::vector<Candidate> refined =
        Search(fine, pts, c.pose, T_map_sensor_guess, config.coarse_step_m, config.coarse_step_rad,
               config.fine_step_m, config.fine_step_rad, 1, config);
    if (!refined.empty() && refined.front().score > best.score) best = refined.front();
  }
  result.T_map_sensor = best.pose;
  result.score = best.score;
  return result;
}

}  // namespace tsdslam::slam
