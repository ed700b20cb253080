wmfc_library(wmfc_training
  SOURCES
    callbacks.cpp loader.cpp pair_dataset.cpp predictors.cpp tokenizer_task.cpp
    train_options.cpp trainer.cpp world_model_task.cpp
  PUBLIC_DEPS wmfc_core wmfc_models wmfc_losses)
