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
