# `wmfc serve` end to end (the binary, over loopback) and LiveServer in process (answer_raw,
# option checks), on the tiny detector of tests/pipeline/live_fixture.h.
wmfc_test(test_serve
  SOURCES serve_test.cpp
  DEPS wmfc_serve
  USES_BINARY
  TIMEOUT 120)
# A 20-second soak of `wmfc serve` (scripts/serve_soak.py; the 10-minute run: docs/reliability.md).
add_test(NAME serve_soak_20s
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/serve_soak.py
    --wmfc $<TARGET_FILE:wmfc> --duration 20)
set_tests_properties(serve_soak_20s PROPERTIES LABELS integration TIMEOUT 300)
