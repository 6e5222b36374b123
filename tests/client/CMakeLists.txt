tsdslam_add_test(test_client
  SOURCES test_rate_controller.cpp
  LIBS tsdslam::client)
