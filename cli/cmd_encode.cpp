// `wmfc encode --config CFG`: fills the latent cache for every video of the manifest, at the
// model resolution, with the configured frozen tokenizer (sections data, cache, tokenizer;
// stage::encode).
#include <cstdio>

#include "cli/commands.h"
#include "pipeline/stages.h"

namespace wmfc::cli {

void add_encode_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  CLI::App* encode = registry.add(
      app, "encode", "encode every video of the manifest into the latent cache",
      [] {
        const stage::EncodeResult r =
            stage::encode(stage::load_encode_setup(config_path, overrides));
        if (!r.complete) return;
        const CacheStats& s = r.stats;
        const double rate = s.encode_seconds > 0 ? s.frames_encoded / s.encode_seconds : 0;
        std::printf("latent cache %s (tokenizer %s %s)\n", r.cache_dir.string().c_str(),
                    r.tokenizer_backend.c_str(), r.tokenizer_hash.c_str());
        std::printf("videos %zu: %lld hits, %lld misses, %lld rebuilt (stale or corrupt)\n",
                    r.videos, static_cast<long long>(s.hits), static_cast<long long>(s.misses),
                    static_cast<long long>(s.rebuilt));
        std::printf("encoded %lld frames in %.1f s (%.1f frames/s, video decoding included)\n",
                    static_cast<long long>(s.frames_encoded), s.encode_seconds, rate);
      },
      kDataParallel);
  encode
      ->add_option("-c,--config", config_path,
                   "experiment config (sections data, cache, tokenizer)")
      ->required()
      ->check(CLI::ExistingFile);
  encode->add_option("--set", overrides, "override a config key: key.path=value (repeatable)");
}

}  // namespace wmfc::cli
