# Tests that start real processes (server, robots) on loopback. They need the programs built.
tsdslam_add_test(test_processes
  SOURCES test_processes.cpp
  LIBS tsdslam::io
  LABELS integration
  COST 30)
add_dependencies(test_processes tsdslam-server tsdslam-robot tsdslam-offline tsdslam-eval)
