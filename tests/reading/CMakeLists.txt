# wmfc_core only brings the shared precompiled header's include paths; the reader itself needs OpenCV.
wmfc_test(test_reading
  SOURCES reader_test.cpp
  DEPS wmfc_reading wmfc_core
  LABEL unit
  TIMEOUT 120)
