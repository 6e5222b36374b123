tsdslam_add_test(test_accuracy SOURCES test_accuracy.cpp LIBS tsdslam::slam tsdslam::io LABELS accuracy COST 20)
