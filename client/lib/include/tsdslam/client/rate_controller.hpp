#pragma once
// The robot's adaptive scan rate (RobotClient::offerScan): judges the link by the poses that come
// back and sends fewer scans when they come back late or not at all. Pure: scan stamps and answer
// latencies in, a send / skip decision out.

#include <cstdint>
#include <vector>

namespace tsdslam::client {

struct RateControlConfig {
  /// The floor of the scan rate, and the ceiling (0: every scan offered).
  double min_rate_hz = 2.0;
  double max_rate_hz = 0.0;
  /// Congested when the median latency of the window's answers is above this, or when more than
  /// congested_loss_ratio of the window's scans went unanswered.
  double congested_latency_s = 0.25;
  double congested_loss_ratio = 0.5;
  /// A window is judged once it spans window_min_s of scan time and holds window_min_scans sent
  /// scans (or spans window_max_s, whatever it holds), so that the lowest rates are still judged.
  double window_min_s = 1.0;
  int window_min_scans = 3;
  double window_max_s = 3.0;
  /// On congestion the rate is multiplied by decrease_factor, when clear by increase_factor.
  double decrease_factor = 0.5;
  double increase_factor = 1.25;
};

/// What the last window showed (for logs and tests).
struct RateWindow {
  int sent = 0;
  int answered = 0;
  double median_latency_s = 0.0;  // +inf without answers
  bool congested = false;
};

class RateController {
 public:
  explicit RateController(RateControlConfig config = {});

  /// A scan stamped stamp_s is ready: true when it should be sent (then it counts as sent).
  bool offer(double stamp_s);
  /// A pose came back for a sent scan (latency_s: send to arrival; NaN when unknown).
  void onAnswer(double latency_s);
  /// The current rate (Hz); +inf while unthrottled.
  double rateHz() const;
  const RateWindow& lastWindow() const { return last_window_; }
  const RateControlConfig& config() const { return config_; }

 private:
  void judge(double stamp_s);

  RateControlConfig config_;
  double rate_hz_ = 0.0;  // 0: unthrottled
  double last_sent_stamp_s_ = -1e300;
  double window_start_stamp_s_ = -1e300;
  int window_sent_ = 0;
  int window_answered_ = 0;
  std::vector<double> window_latencies_s_;
  bool hold_ = false;  // the window after a decrease: the queue it drains is not judged
  RateWindow last_window_;
};

}  // namespace tsdslam::client
