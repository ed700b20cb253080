wmfc_library(wmfc_eval
  SOURCES
    csv.cpp decision.cpp live.cpp options.cpp report.cpp tables.cpp
  PUBLIC_DEPS
    wmfc_core wmfc_calibration)
