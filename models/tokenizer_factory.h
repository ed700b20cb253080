// Building the configured tokenizer (config section `tokenizer`, docs/models.md):
//
//   tokenizer:
//     backend: native                          # native | cosmos
//     checkpoint: runs/tokenizer/tokenizer.pt  # written by `wmfc tokenizer train`
//     native: {latent_channels: 16, widths: [32, 64, 128], blocks: [1, 1, 2]}
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "models/native_tokenizer.h"
#include "models/tokenizer.h"

namespace wmfc {

class Section;

struct TokenizerOptions {
  std::string backend = "native";  // "native" | "cosmos"
  std::filesystem::path checkpoint = "runs/tokenizer/tokenizer.pt";
  NativeAutoencoderOptions native;  // architecture of the native backend
};

// Reads the `tokenizer` section (and its `native` child).
TokenizerOptions tokenizer_options_from(const Section& section);

// Loads the frozen tokenizer the options name. native: the checkpoint must exist and match
// `options.native` (DataError otherwise). cosmos: ConfigError — the port needs NVIDIA's
// encoder.jit/decoder.jit weights and is not available in this build.
std::shared_ptr<Tokenizer> load_tokenizer(const TokenizerOptions& options);

}  // namespace wmfc
