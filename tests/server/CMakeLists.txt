tsdslam_add_test(test_server
  SOURCES test_server.cpp
  LIBS tsdslam::server tsdslam::client tsdslam::sim tsdslam::dds
  LABELS integration)
tsdslam_add_test(test_server_config SOURCES test_server_config.cpp LIBS tsdslam::server)
tsdslam_add_test(test_scan_admission SOURCES test_scan_admission.cpp LIBS tsdslam::server)
tsdslam_add_test(test_snapshot SOURCES test_snapshot.cpp LIBS tsdslam::server ZLIB::ZLIB)
tsdslam_add_test(test_server_resume
  SOURCES test_server_resume.cpp
  LIBS tsdslam::server tsdslam::client tsdslam::sim tsdslam::dds
  LABELS integration)
