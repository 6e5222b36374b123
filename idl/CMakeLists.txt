# tsdslam::wire: the C types and descriptors idlc generates from tsdslam.idl, compiled once here
# (the idlc target carries the generated .c as interface sources: link it privately, only here).
idlc_generate(TARGET tsdslam_wire_idl FILES tsdslam.idl WARNINGS no-implicit-extensibility)
add_library(tsdslam_wire STATIC)
add_library(tsdslam::wire ALIAS tsdslam_wire)
target_link_libraries(tsdslam_wire PRIVATE tsdslam_wire_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(tsdslam_wire PUBLIC
  $<TARGET_PROPERTY:tsdslam_wire_idl,INTERFACE_INCLUDE_DIRECTORIES>)
set_target_properties(tsdslam_wire PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)
