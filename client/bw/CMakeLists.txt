add_executable(tsdslam-bw main.cpp)
target_link_libraries(tsdslam-bw PRIVATE tsdslam::dds tsdslam::common CLI11::CLI11)
tsdslam_target_defaults(tsdslam-bw)
