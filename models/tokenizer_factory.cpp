#include "models/tokenizer_factory.h"

#include <spdlog/spdlog.h>

#include "core/config.h"
#include "core/errors.h"

namespace wmfc {

TokenizerOptions tokenizer_options_from(const Section& s) {
  TokenizerOptions o;
  o.backend = s.choice("backend", o.backend, {"native", "cosmos"});
  o.checkpoint = s.path("checkpoint", o.checkpoint.string());
  o.native = native_autoencoder_options_from(s.child("native"));
  return o;
}

std::shared_ptr<Tokenizer> load_tokenizer(const TokenizerOptions& options) {
  if (options.backend == "cosmos") {
    // DESIGN §4: the port would copy named_parameters() of NVIDIA's encoder.jit/decoder.jit into
    // native modules; without those files there is nothing to port, and faking it would mislead.
    throw ConfigError(
        "tokenizer.backend: cosmos (Cosmos-0.1-Tokenizer-CI16x16) is not available in this "
        "build: the port needs NVIDIA's encoder.jit/decoder.jit weights, which are not "
        "distributed with wmfc; use backend: native (see docs/models.md)");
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
