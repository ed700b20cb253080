# The pipeline: one function per stage (stages.h) and what the stages are made of — the
# experiment loader, training, the detector opened from a bands file, calibration and evaluation
# loops, the live detector, its frame sources and the API a robot links (inspection.h).
wmfc_library(wmfc_pipeline
  SOURCES calibrate.cpp detector.cpp evaluate.cpp experiment.cpp frame_source.cpp inspection.cpp
          live.cpp shard.cpp stages.cpp train.cpp
  PUBLIC_DEPS wmfc_core wmfc_reading wmfc_models wmfc_losses wmfc_training wmfc_calibration
              wmfc_eval)
