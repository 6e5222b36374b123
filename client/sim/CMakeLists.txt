# tsdslam::sim: a minimal 2D world of wall segments and a LIDAR model that scans it. Eigen and the
# pure core's scan types only; the multi-robot simulator grows on top of it.
add_library(tsdslam_sim
  src/world.cpp
)
add_library(tsdslam::sim ALIAS tsdslam_sim)
target_include_directories(tsdslam_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tsdslam_sim PUBLIC tsdslam::slam Eigen3::Eigen)
tsdslam_target_defaults(tsdslam_sim)
