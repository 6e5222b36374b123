cmake_minimum_required(VERSION 3.22)
project(tsdslam VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(TSDSLAM_BUILD_TESTS "Build the unit and integration tests" ON)
option(TSDSLAM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(TSDSLAM_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(TSDSLAM_SANITIZE_ADDRESS "Build with AddressSanitizer and UBSan" OFF)

# Programs land in build/bin/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(TsdslamTargets)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(PNG REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(CycloneDDS 0.10 REQUIRED)

add_subdirectory(idl)
add_subdirectory(server/slam)
add_subdirectory(common)
add_subdirectory(common/dds)
add_subdirectory(client/sim)
add_subdirectory(server/offline)
add_subdirectory(server/eval)
add_subdirectory(server/node)
add_subdirectory(server/app)
add_subdirectory(client/lib)
add_subdirectory(client/robot)

if(TSDSLAM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(server/bench)
endif()

if(TSDSLAM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
