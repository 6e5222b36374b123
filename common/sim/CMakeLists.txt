# tsdslam::sim: the multi-robot 2D simulator. Worlds of wall segments (built in code, read from a
# YAML wall list or an occupancy picture), scenarios of robots following waypoints with
# time-parameterised motion, a LIDAR model and drifting odometry. Eigen, yaml-cpp, libpng and the
# pure core's scan types; tsdslam::io for TUM ground truth. No DDS, no logging.
add_library(tsdslam_sim
  src/world.cpp
  src/world_io.cpp
  src/motion.cpp
  src/odometry.cpp
  src/scenario.cpp
  src/robot_simulator.cpp
  src/wall_coverage.cpp
)
add_library(tsdslam::sim ALIAS tsdslam_sim)
target_include_directories(tsdslam_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tsdslam_sim
  PUBLIC tsdslam::slam tsdslam::io Eigen3::Eigen
  PRIVATE yaml-cpp PNG::PNG)
tsdslam_target_defaults(tsdslam_sim)
