# tsdslam-eval: scores a TUM trajectory against a relations file (and optionally a reference).
add_executable(tsdslam-eval main.cpp)
target_link_libraries(tsdslam-eval PRIVATE tsdslam::io tsdslam::sim CLI11::CLI11)
tsdslam_target_defaults(tsdslam-eval)
