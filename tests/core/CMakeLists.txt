wmfc_test(test_core
  SOURCES config_test.cpp artifacts_test.cpp video_test.cpp manifest_test.cpp parallel_test.cpp
          tensor_test.cpp zip_archive_test.cpp distributed_test.cpp runtime_test.cpp classes_test.cpp
          image_test.cpp
  DEPS wmfc_core)
