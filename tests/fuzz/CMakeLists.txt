# libFuzzer targets (clang only: cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang
# -DTSDSLAM_BUILD_FUZZERS=ON). deploy/fuzz.sh builds and runs each for a short smoke time.
foreach(target fuzz_range_codec fuzz_cells_rle fuzz_snapshot fuzz_wire_scan)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -g)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(fuzz_range_codec PRIVATE tsdslam::io)
target_link_libraries(fuzz_cells_rle PRIVATE tsdslam::io)
target_link_libraries(fuzz_snapshot PRIVATE tsdslam::server ZLIB::ZLIB)
target_link_libraries(fuzz_wire_scan PRIVATE tsdslam::dds)
add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE tsdslam::io tsdslam::server)
