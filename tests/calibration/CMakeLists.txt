wmfc_test(test_calibration
  SOURCES
    bands_test.cpp conformal_test.cpp frame_stats_test.cpp options_test.cpp scorer_test.cpp
    statistics_test.cpp
  DEPS wmfc_calibration)
