# tsdslam::server: the server's threads and DDS endpoints around the pure core.
add_library(tsdslam_server
  src/audit.cpp
  src/output_paths.cpp
  src/security_config.cpp
  src/map_outputs.cpp
  src/server.cpp
  src/server_global.cpp
  src/server_input.cpp
  src/server_outputs.cpp
  src/server_runs.cpp
  src/server_snapshot.cpp
  src/scan_admission.cpp
  src/server_config.cpp
  src/snapshot.cpp
)
add_library(tsdslam::server ALIAS tsdslam_server)
target_include_directories(tsdslam_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tsdslam_server PUBLIC tsdslam::slam tsdslam::io tsdslam::dds
  Threads::Threads PRIVATE spdlog::spdlog yaml-cpp ZLIB::ZLIB OpenSSL::Crypto)
tsdslam_target_defaults(tsdslam_server)
