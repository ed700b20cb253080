wmfc_test(test_models
  SOURCES blocks_test.cpp haar_test.cpp native_tokenizer_test.cpp latent_cache_test.cpp world_model_test.cpp
          data_options_test.cpp cosmos_test.cpp
  DEPS wmfc_models)

# Runs the `wmfc` binary.
wmfc_test(test_models_cli
  SOURCES encode_cli_test.cpp
  DEPS wmfc_models
  LABEL integration
  USES_BINARY)

# scripts/convert_cosmos.py (Python, Debian's python3 with python3-torch): one ctest test per case.
wmfc_python_tests(CosmosConverter test_convert_cosmos.Converter
  CASES test_converts_the_traced_reference test_refuses_a_missing_tensor_and_writes_nothing
        test_refuses_another_architecture test_refuses_a_file_that_is_not_torchscript
        test_ci16x16_names_are_the_references)
