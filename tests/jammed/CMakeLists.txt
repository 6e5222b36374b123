# The jammed-link harness: real processes in two network namespaces over an emulated
# radio link (deploy/jammed/run-link.sh). Needs root; skips where namespaces cannot be created.
# Run alone: ctest -L jammed (about 4 minutes: the 256 kbit/s run and its reference, about 2; the
# blackout of 75 s, about 2). TIMEOUT: the blackout's run is about 130 s.
tsdslam_add_test(test_jammed
  SOURCES test_jammed.cpp
  LIBS tsdslam::io
  LABELS jammed
  SERIAL
  TIMEOUT 300)
add_dependencies(test_jammed tsdslam-server tsdslam-robot tsdslam-eval)
