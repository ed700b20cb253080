# The detector as a library: the experiment loader, the two world models and their scorers
# assembled from an experiment or a bands file, the live detector and the frame sources it reads.
wmfc_library(wmfc_pipeline
  SOURCES calibrate.cpp detector.cpp evaluate.cpp experiment.cpp frame_source.cpp inspection.cpp live.cpp
          shard.cpp train.cpp
  PUBLIC_DEPS wmfc_core wmfc_reading wmfc_models wmfc_losses wmfc_training wmfc_calibration
              wmfc_eval)
