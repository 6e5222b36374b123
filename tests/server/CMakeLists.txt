tsdslam_add_test(test_server
  SOURCES test_server.cpp
  LIBS tsdslam::server tsdslam::client tsdslam::sim tsdslam::dds
  LABELS integration)
