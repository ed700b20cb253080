# The studies (studies/README.md) are Python; their tests are Python unittest cases run by
# Debian's python3 (numpy, scipy, scikit-learn, yaml; no torch), with no C++ test binary. One ctest
# test per test case; test_studies.Registered checks that every case is named here.
# WMFC_BINARY: the pooled manifests are also checked by `wmfc manifest check`, the variants'
# configurations and the driver's configuration values come from `wmfc config show` (the
# tests that need it are skipped without it).
set(studies_cases
  test_wmfc_outputs.LatentFiles
  test_wmfc_outputs.CsvFiles
  test_wmfc_outputs.Manifests
  test_wmfc_outputs.JsonResults
  test_studies.PoolTrainingVideos
  test_studies.CoverageCeiling
  test_studies.AnalyzeScores
  test_studies.AblationTable
  test_studies.MotionCompensationStudy
  test_studies.Ceiling
  test_studies.AblationVariants
  test_studies.AblationDriver
  test_studies.SelectDetector
  test_studies.Registered)
foreach(case ${studies_cases})
  add_test(NAME studies.${case} COMMAND /usr/bin/python3 -m unittest -v ${case}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(studies.${case} PROPERTIES LABELS unit TIMEOUT 120
    ENVIRONMENT "WMFC_BINARY=$<TARGET_FILE:wmfc>;PYTHONDONTWRITEBYTECODE=1")
endforeach()
