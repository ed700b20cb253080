wmfc_library(wmfc_eval
  SOURCES
    bands_table.cpp combination.cpp csv.cpp decision.cpp inspection_engine.cpp options.cpp report.cpp
    report_html.cpp result_files.cpp summary.cpp table_model.cpp tables.cpp text_table.cpp
  PUBLIC_DEPS
    wmfc_core wmfc_models wmfc_calibration)
