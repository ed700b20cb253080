#include "models/tokenizer_factory.h"

#include <spdlog/spdlog.h>

#include "core/config.h"
#include "core/errors.h"
#include "models/cosmos_tokenizer.h"

namespace wmfc {

TokenizerOptions tokenizer_options_from(const Section& s) {
  TokenizerOptions o;
  o.backend = s.choice("backend", o.backend, {"native", "cosmos"});
  o.checkpoint = s.path("checkpoint", o.checkpoint.string());
  o.native = native_autoencoder_options_from(s.child("native"));
  o.cosmos_weights = s.child("cosmos").path("weights", "");
  return o;
}

std::int64_t tokenizer_latent_channels(const TokenizerOptions& options) {
  return options.backend == "cosmos" ? CosmosOptions().latent_channels()
                                     : options.native.latent_channels();
}

std::shared_ptr<Tokenizer> load_tokenizer(const TokenizerOptions& options) {
  if (options.backend == "cosmos") {
    if (options.cosmos_weights.empty()) {
      throw ConfigError(
          "tokenizer.cosmos.weights: missing: tokenizer.backend: cosmos needs the weights of "
          "Cosmos-0.1-Tokenizer-CI16x16 in wmfc's format; make the file from NVIDIA's "
          "encoder.jit and decoder.jit with `python3 scripts/convert_cosmos.py encoder.jit "
          "decoder.jit cosmos_ci16x16.safetensors` and set tokenizer.cosmos.weights to it "
          "(docs/models.md)");
    }
    auto tokenizer = std::make_shared<CosmosTokenizer>(load_cosmos_weights(options.cosmos_weights));
    spdlog::info("tokenizer: {} from {}", tokenizer->description(),
                 options.cosmos_weights.string());
    return tokenizer;
  }
  if (options.backend != "native") {
    throw ConfigError("tokenizer.backend: must be one of [native, cosmos], got '" +
                      options.backend + "'");
  }
  auto tokenizer = std::make_shared<NativeTokenizer>(
      load_native_autoencoder(options.checkpoint, options.native));
  spdlog::info("tokenizer: {} from {}", tokenizer->description(), options.checkpoint.string());
  return tokenizer;
}

}  // namespace wmfc
