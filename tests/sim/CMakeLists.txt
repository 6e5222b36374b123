tsdslam_add_test(test_sim
  SOURCES
    test_world_io.cpp
    test_motion.cpp
    test_scenario.cpp
    test_robot_simulator.cpp
    test_trackability.cpp
    test_wall_coverage.cpp
  LIBS tsdslam::sim tsdslam::io tsdslam::slam)
