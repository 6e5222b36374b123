// The adaptive scan rate against a simulated radio link: a FIFO served at a fixed number of
// scans per second that drops what would wait longer than its queue limit (like tbf), with random
// loss, answering each scan that gets through after a fixed delay.

#include <cmath>
#include <deque>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "tsdslam/client/rate_controller.hpp"

namespace tsdslam::client {
namespace {

struct Link {
  double capacity_scans_per_s = 15.0;
  double queue_limit_s = 0.3;
  double base_delay_s = 0.02;
  double loss = 0.0;
  // Blackout [from, to): nothing gets through.
  double blackout_from_s = -1.0, blackout_to_s = -1.0;
};

struct RunResult {
  int offered = 0;
  int sent = 0;
  int answered = 0;
  std::vector<double> rate_at_s;  // rateHz() sampled once per second (inf -> 40)
};

// Scans offered at 40 Hz for duration_s; answers fed back as they arrive.
RunResult Drive(RateController& c, const Link& link, double duration_s, uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RunResult r;
  double link_free_at_s = 0.0;             // when the link finishes what is queued
  std::deque<std::pair<double, double>> answers;  // (arrival time, send time)
  const double dt = 1.0 / 40.0;
  for (int i = 0; i * dt < duration_s; ++i) {
    const double t = i * dt;
    while (!answers.empty() && answers.front().first <= t) {
      c.onAnswer(answers.front().first - answers.front().second);
      r.answered++;
      answers.pop_front();
    }
    if (i % 40 == 0) r.rate_at_s.push_back(std::min(40.0, c.rateHz()));
    r.offered++;
    if (!c.offer(t)) continue;
    r.sent++;
    const bool dark = t >= link.blackout_from_s && t < link.blackout_to_s;
    const double start_s = std::max(t, link_free_at_s);
    if (start_s - t > link.queue_limit_s) continue;  // tail drop
    link_free_at_s = start_s + 1.0 / link.capacity_scans_per_s;
    if (dark || u(rng) < link.loss) continue;
    const double arrival_s = link_free_at_s + link.base_delay_s;
    auto at = answers.end();
    while (at != answers.begin() && std::prev(at)->first > arrival_s) --at;
    answers.insert(at, {arrival_s, t});
  }
  return r;
}

TEST(RateController, AClearLinkSendsEveryScan) {
  RateController c;
  Link link;
  link.capacity_scans_per_s = 100.0;
  const RunResult r = Drive(c, link, 30.0);
  EXPECT_EQ(r.sent, r.offered);
  EXPECT_TRUE(std::isinf(c.rateHz()));
}

TEST(RateController, ACongestedLinkSettlesNearItsCapacity) {
  // 15 scans/s get through, 10 % lost: the rate must stay at a useful fraction of that, neither
  // flooding the link nor collapsing to the floor.
  RateController c;
  Link link;
  link.capacity_scans_per_s = 15.0;
  link.loss = 0.1;
  const RunResult r = Drive(c, link, 40.0);
  const double answered_hz = r.answered / 40.0;
  std::printf("sent %d of %d, answered %.1f Hz\n", r.sent, r.offered, answered_hz);
  EXPECT_GE(answered_hz, 9.0);
  EXPECT_LE(r.sent / 40.0, 20.0);
  // Over the second half, never at the floor.
  for (size_t s = r.rate_at_s.size() / 2; s < r.rate_at_s.size(); ++s) EXPECT_GT(r.rate_at_s[s], 4.0) << "at " << s << " s";
}

TEST(RateController, TheFloorRateIsStillJudgedAndGrowsBack) {
  // At 2 Hz a 1 s window holds 2 scans: it must still be judged (it was not, and the rate stayed
  // at the floor for the rest of the run).
  RateControlConfig config;
  RateController c(config);
  Link link;
  link.capacity_scans_per_s = 100.0;
  link.blackout_from_s = 0.0;
  link.blackout_to_s = 12.0;  // long enough to reach the floor
  const RunResult r = Drive(c, link, 40.0);
  EXPECT_DOUBLE_EQ(r.rate_at_s[11], config.min_rate_hz);
  EXPECT_TRUE(std::isinf(c.rateHz())) << "still throttled at " << c.rateHz() << " Hz after 28 s of clear link";
}

TEST(RateController, ABlackoutIsRecoveredFromWithinSeconds) {
  RateController c;
  Link link;
  link.capacity_scans_per_s = 25.0;
  link.loss = 0.1;
  link.blackout_from_s = 10.0;
  link.blackout_to_s = 12.5;
  const RunResult r = Drive(c, link, 40.0);
  // 15 s after the blackout ended, the rate is back above 10 Hz.
  EXPECT_GE(r.rate_at_s[28], 10.0);
  EXPECT_GE(r.answered / 40.0, 10.0);
}

TEST(RateController, ACeilingCapsTheRate) {
  RateControlConfig config;
  config.max_rate_hz = 10.0;
  RateController c(config);
  Link link;
  link.capacity_scans_per_s = 100.0;
  const RunResult r = Drive(c, link, 20.0);
  EXPECT_NEAR(r.sent / 20.0, 10.0, 0.5);
  EXPECT_DOUBLE_EQ(c.rateHz(), 10.0);
}

}  // namespace
}  // namespace tsdslam::client
