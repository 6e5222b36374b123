# Project-wide compile settings, applied per target with target_* commands only.

if(TSDSLAM_SANITIZE_THREAD AND TSDSLAM_SANITIZE_ADDRESS)
  message(FATAL_ERROR "TSDSLAM_SANITIZE_THREAD and TSDSLAM_SANITIZE_ADDRESS exclude each other")
endif()

# An optimised build when the user chose none (a default, not forced over a user's choice).
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# tsdslam_target_defaults(<target>): the one place where warnings and sanitizers are chosen.
function(tsdslam_target_defaults target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
      -Woverloaded-virtual>)
  if(TSDSLAM_SANITIZE_THREAD)
    target_compile_options(${target} PRIVATE -fsanitize=thread -g)
    target_link_options(${target} PUBLIC -fsanitize=thread)
  elseif(TSDSLAM_SANITIZE_ADDRESS)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined
      -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endfunction()
