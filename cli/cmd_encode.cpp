// `wmfc encode --config CFG`: fills the latent cache for every video of the manifest, at the
// model resolution, with the configured frozen tokenizer (sections data, cache, tokenizer).
#include <spdlog/spdlog.h>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/config.h"
#include "core/manifest.h"
#include "models/data_options.h"
#include "models/latent_cache.h"
#include "models/tokenizer_factory.h"

namespace wmfc::cli {

void add_encode_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  CLI::App* encode =
      registry.add(app, "encode", "encode every video of the manifest into the latent cache", [] {
        DataOptions data;
        CacheOptions cache_options;
        TokenizerOptions tokenizer_options;
        // Only these sections are this command's: an experiment config also carries train/loss/…
        read_config_sections(config_path, overrides, {"data", "cache", "tokenizer"},
                             [&](const Section& root) {
                               data = data_options_from(root.child("data"));
                               cache_options = cache_options_from(root.child("cache"));
                               tokenizer_options = tokenizer_options_from(root.child("tokenizer"));
                             });
        const Manifest manifest = load_manifest(data.manifest);
        LatentCache cache(cache_options, load_tokenizer(tokenizer_options), data.read_options());
        std::vector<const ManifestEntry*> entries;
        for (const auto& video : manifest.videos)
          entries.push_back(&video);
        spdlog::info("encoding {} videos of {} at {}x{} (skip {}, trim {}) into {}", entries.size(),
                     manifest.file.string(), data.width, data.height, data.skip, data.trim_frames,
                     cache_options.dir.string());
        const CacheStats stats = cache.ensure(entries);
        const double rate =
            stats.encode_seconds > 0 ? stats.frames_encoded / stats.encode_seconds : 0;
        std::printf("latent cache %s (tokenizer %s %s)\n", cache_options.dir.string().c_str(),
                    cache.tokenizer().backend().c_str(), cache.tokenizer().content_hash().c_str());
        std::printf("videos %zu: %lld hits, %lld misses, %lld rebuilt (stale or corrupt)\n",
                    entries.size(), static_cast<long long>(stats.hits),
                    static_cast<long long>(stats.misses), static_cast<long long>(stats.rebuilt));
        std::printf("encoded %lld frames in %.1f s (%.1f frames/s, video decoding included)\n",
                    static_cast<long long>(stats.frames_encoded), stats.encode_seconds, rate);
      });
  encode
      ->add_option("-c,--config", config_path,
                   "experiment config (sections data, cache, tokenizer)")
      ->required()
      ->check(CLI::ExistingFile);
  encode->add_option("--set", overrides, "override a config key: key.path=value (repeatable)");
}

}  // namespace wmfc::cli
