// Time-parameterised motion: within its speed, turn-rate and acceleration limits, continuous,
// deterministic, through every waypoint, periodic when looping.

#include "tsdslam/sim/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace tsdslam::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

MotionLimits Limits() {
  MotionLimits m;
  m.max_speed_m_s = 0.8;
  m.max_accel_m_s2 = 0.6;
  m.max_turn_rate_rad_s = 80.0 * kDeg;
  m.max_turn_accel_rad_s2 = 200.0 * kDeg;
  return m;
}

const std::vector<Eigen::Vector2d> kWaypoints = {
    {4.0, 0.0}, {4.0, 3.0}, {4.3, 3.1}, {0.0, 3.0}, {1.0, 1.0}, {1.0, 1.0}};

TEST(Motion, RespectsSpeedTurnRateAndAccelerationLimits) {
  const MotionLimits limits = Limits();
  const RobotPath path({0.0, 0.0, 0.5}, kWaypoints, PathEnd::kStop, limits);
  ASSERT_GT(path.cycleDurationS(), 10.0);
  constexpr double dt = 1e-3;
  double max_speed = 0.0, max_rate = 0.0, max_accel = 0.0, max_lateral = 0.0;
  double prev_speed = 0.0;
  slam::Pose2 prev = path.poseAt(0.0);
  for (double t = dt; t <= path.cycleDurationS() + 1.0; t += dt) {
    const slam::Pose2 pose = path.poseAt(t);
    const slam::Pose2 step = slam::Between(prev, pose);
    const double speed = std::hypot(step.x, step.y) / dt;
    max_speed = std::max(max_speed, speed);
    max_rate = std::max(max_rate, std::abs(step.theta) / dt);
    max_accel = std::max(max_accel, std::abs(speed - prev_speed) / dt);
    // A differential drive never moves sideways.
    max_lateral = std::max(max_lateral, std::abs(step.y));
    prev_speed = speed;
    prev = pose;
  }
  EXPECT_LE(max_speed, limits.max_speed_m_s * (1.0 + 1e-6));
  EXPECT_GT(max_speed, 0.99 * limits.max_speed_m_s);  // the long legs reach full speed
  EXPECT_LE(max_rate, limits.max_turn_rate_rad_s * (1.0 + 1e-6));
  EXPECT_GT(max_rate, 0.99 * limits.max_turn_rate_rad_s);
  // Finite differences of a piecewise-quadratic profile: the limit plus one step's rounding.
  EXPECT_LE(max_accel, limits.max_accel_m_s2 * 1.01);
  EXPECT_LT(max_lateral, 1e-9);
}

TEST(Motion, PassesThroughEveryWaypointAndStops) {
  const RobotPath path({0.0, 0.0, 0.5}, kWaypoints, PathEnd::kStop, Limits());
  // Sample densely and find each waypoint within 1 mm, in order.
  size_t next = 0;
  for (double t = 0.0; t <= path.cycleDurationS() && next < kWaypoints.size(); t += 1e-3) {
    if ((path.poseAt(t).translation() - kWaypoints[next]).norm() < 1e-3) ++next;
  }
  EXPECT_EQ(next, kWaypoints.size());
  const slam::Pose2 end = path.poseAt(path.cycleDurationS());
  EXPECT_NEAR(end.x, 1.0, 1e-12);
  EXPECT_NEAR(end.y, 1.0, 1e-12);
  const slam::Pose2 later = path.poseAt(path.cycleDurationS() + 100.0);
  EXPECT_EQ(later.x, end.x);
  EXPECT_EQ(later.theta, end.theta);
  // Before the start: the start pose.
  EXPECT_EQ(path.poseAt(-5.0).theta, 0.5);
  // Length: 4 + 3 + hypot(0.3, 0.1) + hypot(4.3, 0.1) + hypot(1, 2).
  EXPECT_NEAR(path.lengthM(),
              7.0 + std::hypot(0.3, 0.1) + std::hypot(4.3, 0.1) + std::hypot(1.0, 2.0), 1e-12);
}

TEST(Motion, DeterministicAndContinuous) {
  const RobotPath a({1.0, -2.0, 3.0}, kWaypoints, PathEnd::kLoop, Limits());
  const RobotPath b({1.0, -2.0, 3.0}, kWaypoints, PathEnd::kLoop, Limits());
  // Bit-identical, whatever the order of the queries.
  for (double t = 50.0; t >= 0.0; t -= 0.0371) {
    const slam::Pose2 pa = a.poseAt(t), pb = b.poseAt(t);
    ASSERT_EQ(pa.x, pb.x);
    ASSERT_EQ(pa.y, pb.y);
    ASSERT_EQ(pa.theta, pb.theta);
  }
  // Continuous: no step of 1 ms moves more than the limits allow, across every primitive's
  // boundary and the loop's wrap-around.
  const MotionLimits limits = Limits();
  slam::Pose2 prev = a.poseAt(0.0);
  for (double t = 1e-3; t < 3.0 * a.cycleDurationS(); t += 1e-3) {
    const slam::Pose2 pose = a.poseAt(t);
    ASSERT_LE((pose.translation() - prev.translation()).norm(),
              limits.max_speed_m_s * 1e-3 * (1.0 + 1e-6) + 1e-12)
        << t;
    ASSERT_LE(std::abs(slam::WrapAngle(pose.theta - prev.theta)),
              limits.max_turn_rate_rad_s * 1e-3 * (1.0 + 1e-6) + 1e-12)
        << t;
    prev = pose;
  }
}

TEST(Motion, LoopIsPeriodicAndReturnsToTheStart) {
  const slam::Pose2 start{1.0, -2.0, 3.0};
  const RobotPath path(start, kWaypoints, PathEnd::kLoop, Limits());
  const double period = path.cycleDurationS();
  const slam::Pose2 back = path.poseAt(period);
  EXPECT_NEAR(back.x, start.x, 1e-12);
  EXPECT_NEAR(back.y, start.y, 1e-12);
  EXPECT_NEAR(back.theta, start.theta, 1e-12);
  for (double t : {0.3, 5.0, 11.7}) {
    const slam::Pose2 p0 = path.poseAt(t), p2 = path.poseAt(t + 2.0 * period);
    EXPECT_NEAR(p0.x, p2.x, 1e-9);
    EXPECT_NEAR(p0.y, p2.y, 1e-9);
    EXPECT_NEAR(std::abs(slam::WrapAngle(p0.theta - p2.theta)), 0.0, 1e-9);
  }
}

TEST(Motion, ShortLegsUseATriangularProfile) {
  // 0.1 m at 0.6 m/s^2: never reaches full speed; duration 2 sqrt(d / a).
  MotionLimits limits = Limits();
  const RobotPath path({0.0, 0.0, 0.0}, {{0.1, 0.0}}, PathEnd::kStop, limits);
  EXPECT_NEAR(path.cycleDurationS(), 2.0 * std::sqrt(0.1 / limits.max_accel_m_s2), 1e-12);
  EXPECT_NEAR(path.poseAt(0.5 * path.cycleDurationS()).x, 0.05, 1e-12);
  // A robot without waypoints stands still.
  const RobotPath still({2.0, 3.0, 1.0}, {}, PathEnd::kLoop, limits);
  EXPECT_EQ(still.cycleDurationS(), 0.0);
  EXPECT_EQ(still.poseAt(42.0).x, 2.0);
}

}  // namespace
}  // namespace tsdslam::sim
