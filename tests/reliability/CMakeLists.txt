tsdslam_add_test(test_reliability
  SOURCES test_reliability.cpp
  LIBS tsdslam::io
  LABELS reliability
  COST 30)
add_dependencies(test_reliability tsdslam-server tsdslam-robot)
