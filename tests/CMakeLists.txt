include(GoogleTest)

# tsdslam_add_test(<name> SOURCES ... LIBS ... [LABELS ...] [SERIAL] [TIMEOUT S] [COST S]): one
# gtest binary, tests discovered. SERIAL: its tests run alone (timing over an emulated link must
# not compete with the CPU-bound accuracy tests of a parallel ctest). TIMEOUT: seconds each of its
# tests may take (default: ctest's --timeout). COST: about how many seconds its tests take, so a
# fresh build's parallel ctest (no timings of its own yet) starts the long ones first instead of
# ending on one of them with the other cores idle.
function(tsdslam_add_test name)
  cmake_parse_arguments(ARG "SERIAL" "TIMEOUT;COST" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} tsdslam::test_support GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TSDSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TSDSLAM_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  tsdslam_target_defaults(${name})
  set(labels unit)
  if(ARG_LABELS)
    set(labels ${ARG_LABELS})
  endif()
  set(timeout)
  if(ARG_TIMEOUT)
    set(timeout TIMEOUT ${ARG_TIMEOUT})
  endif()
  set(cost)
  if(ARG_COST)
    set(cost COST ${ARG_COST})
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" RUN_SERIAL ${ARG_SERIAL} ${timeout} ${cost} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(support)
add_subdirectory(slam)
add_subdirectory(io)
add_subdirectory(dds)
add_subdirectory(accuracy)
add_subdirectory(sim)
add_subdirectory(client)
add_subdirectory(server)
add_subdirectory(ros2)
add_subdirectory(integration)
add_subdirectory(jammed)
add_subdirectory(reliability)
add_subdirectory(security)
add_subdirectory(bw)
add_subdirectory(http)
add_subdirectory(package)
