# The blackout scenario of deploy/jammed/run-link.sh --blackout: r1 of one-robot.yaml (1081-beam
# Hokuyo at 40 Hz), driving its round (corridor, room 1, north room A) again and again, so that it
# keeps moving through a blackout of minutes. run-link.sh --duration bounds the run.
# Format: common/sim/include/tsdslam/sim/scenario.hpp.
world: ../worlds/office.yaml
duration_s: 3600
robots:
  - name: r1
    seed: 11
    start: [1.0, 6.0, 0.0]            # x_m, y_m, heading_deg: west end of the corridor
    lidar: {preset: hokuyo1081, rate_hz: 40, range_noise_sigma_m: 0.01, dropout_probability: 0.005}
    footprint_half_size_m: 0.25
    motion: {max_speed_m_s: 0.6, max_accel_m_s2: 0.5, max_turn_rate_deg_s: 75, max_turn_accel_deg_s2: 150}
    odometry: {translation_noise_m_per_sqrt_m: 0.01, rotation_noise_rad_per_sqrt_m: 0.005,
               rotation_noise_rad_per_sqrt_rad: 0.01, rotation_bias_rad_per_m: 0.002}
    waypoints:
      - [2.5, 6.0]      # in front of room 1's door
      - [2.5, 3.5]      # room 1
      - [1.5, 2.3]
      - [3.2, 1.9]
      - [2.5, 3.5]
      - [2.5, 6.0]      # back in the corridor
      - [3.5, 6.0]
      - [3.5, 8.5]      # north room A
      - [2.0, 9.2]
      - [4.8, 9.6]
      - [3.5, 8.5]
      - [3.5, 6.0]
    at_end: loop                      # back to the start along the corridor, and round again
