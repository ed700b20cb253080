wmfc_library(wmfc_calibration
  SOURCES
    bands.cpp conformal.cpp frame_stats.cpp options.cpp scorer.cpp scores.cpp statistics.cpp
  PUBLIC_DEPS
    wmfc_core wmfc_models wmfc_losses wmfc_reading)
