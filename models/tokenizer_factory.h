// Building the configured tokenizer (config section `tokenizer`, docs/models.md):
//
//   tokenizer:
//     backend: native                          # native | cosmos
//     checkpoint: runs/tokenizer/tokenizer.pt  # written by `wmfc tokenizer train`
//     native: {latent_channels: 16, widths: [32, 64, 128], blocks: [1, 1, 2]}
//     cosmos: {weights: cosmos_ci16x16.safetensors}  # backend cosmos: scripts/convert_cosmos.py's
//     output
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
  // backend cosmos: NVIDIA's weights converted by scripts/convert_cosmos.py
  // (tokenizer.cosmos.weights)
  std::filesystem::path cosmos_weights;
};

// Reads the `tokenizer` section (and its `native` and `cosmos` children).
TokenizerOptions tokenizer_options_from(const Section& section);

// Channels of the latents the configured tokenizer produces: native: native.latent_channels;
// cosmos: 16 (Cosmos-0.1-Tokenizer-CI16x16's).
std::int64_t tokenizer_latent_channels(const TokenizerOptions& options);

// Loads the frozen tokenizer the options name. native: the checkpoint must exist and match
// `options.native` (DataError otherwise). cosmos: the weights file (models/cosmos_tokenizer.h;
// ConfigError naming tokenizer.cosmos.weights and the converter when the key is not set,
// DataError naming the file when it is missing or does not fit the architecture).
std::shared_ptr<Tokenizer> load_tokenizer(const TokenizerOptions& options);

}  // namespace wmfc
