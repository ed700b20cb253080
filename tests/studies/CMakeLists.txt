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
wmfc_python_tests(studies "" CASES ${studies_cases} ENVIRONMENT "WMFC_BINARY=$<TARGET_FILE:wmfc>")
