wmfc_test(test_eval
  SOURCES decision_test.cpp plots_test.cpp report_test.cpp tables_test.cpp
  DEPS wmfc_eval)
wmfc_test(test_eval_live
  SOURCES inspection_engine_test.cpp
  DEPS wmfc_eval)
