wmfc_test(test_training
  SOURCES pair_dataset_test.cpp trainer_test.cpp world_model_task_test.cpp
          distributed_trainer_test.cpp
  DEPS wmfc_training)
