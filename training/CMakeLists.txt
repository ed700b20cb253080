wmfc_library(wmfc_training
  SOURCES callbacks.cpp interrupt.cpp loader.cpp trainer.cpp
  PUBLIC_DEPS wmfc_core)
