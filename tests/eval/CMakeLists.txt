wmfc_test(test_eval
  SOURCES combination_test.cpp decision_test.cpp plots_test.cpp report_html_test.cpp report_test.cpp tables_test.cpp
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
wmfc_python_tests(PrintVerdict test_print_verdict.PrintVerdict TIMEOUT 60
  CASES test_prints_the_detector_the_baseline_and_the_ceiling
        test_refuses_a_missing_file_and_another_kind_of_file)
# scripts/wmfc_plotting.py's per-pair thresholds (Python, standard library).
wmfc_python_tests(Plotting test_plotting.PairThresholds TIMEOUT 60
  CASES test_the_order_statistic_of_each_pair
        test_none_for_a_band_of_the_whole_trajectory_or_an_unrecorded_level
        test_a_rank_beyond_the_videos_is_infinite
        test_names_the_file_of_a_band_without_trajectories)
