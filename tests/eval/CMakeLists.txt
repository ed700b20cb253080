wmfc_test(test_eval
  SOURCES decision_test.cpp plots_test.cpp report_html_test.cpp report_test.cpp tables_test.cpp
  DEPS wmfc_eval)
wmfc_test(test_eval_live
  SOURCES inspection_engine_test.cpp
  DEPS wmfc_eval)
# report.html in Debian's headless Chromium (a few seconds per page load).
wmfc_test(test_report_browser
  SOURCES report_browser_test.cpp
  DEPS wmfc_eval
  LABEL integration)

# scripts/print_verdict.py (Python, standard library): one ctest test per case.
foreach(case test_prints_the_detector_the_baseline_and_the_ceiling
        test_refuses_a_missing_file_and_another_kind_of_file)
  add_test(NAME PrintVerdict.${case}
    COMMAND /usr/bin/python3 -m unittest -v test_print_verdict.PrintVerdict.${case}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(PrintVerdict.${case} PROPERTIES LABELS unit TIMEOUT 60
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endforeach()
