# The `wmfc bench` measurements as a library: timing helpers, the untrained models and detector
# they run, synthetic inputs and the measurement loops; cli/cmd_bench*.cpp only parse and print.
wmfc_library(wmfc_bench
  SOURCES losses.cpp measure.cpp models.cpp monitor.cpp score.cpp train.cpp
  PUBLIC_DEPS wmfc_core wmfc_models wmfc_losses wmfc_calibration wmfc_eval wmfc_pipeline wmfc_serve
  PRIVATE_DEPS PkgConfig::HTTPLIB)
