wmfc_test(test_training
  SOURCES trainer_test.cpp
  DEPS wmfc_training)
