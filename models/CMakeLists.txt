wmfc_library(wmfc_models
  SOURCES
    archive.cpp blocks.cpp checkpoint.cpp cosmos_modules.cpp cosmos_tokenizer.cpp data_options.cpp haar.cpp
    latent_cache.cpp native_tokenizer.cpp tensor_file.cpp tokenizer.cpp
    tokenizer_factory.cpp world_model.cpp
  PUBLIC_DEPS
    wmfc_core)
