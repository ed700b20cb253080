wmfc_test(test_simulator
  SOURCES synth_options_test.cpp synth_photos_test.cpp synth_render_test.cpp synth_dataset_test.cpp
    synth_readability_test.cpp synth_site_test.cpp
  DEPS wmfc_simulator
  LABEL unit
  TIMEOUT 120)
