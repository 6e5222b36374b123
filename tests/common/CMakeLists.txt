tsdslam_add_test(test_common
  SOURCES test_carmen_log.cpp test_trajectory_io.cpp test_evaluation.cpp test_map_io.cpp
  LIBS tsdslam::common)
