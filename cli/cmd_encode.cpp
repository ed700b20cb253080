// `wmfc encode --config CFG`: fills the latent cache for every video of the manifest, at the
// model resolution, with the configured frozen tokenizer (sections data, cache, tokenizer).
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/config.h"
#include "core/distributed.h"
#include "core/manifest.h"
#include "pipeline/shard.h"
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
        CacheStats stats;
        if (const auto group = default_group()) {
          // Data parallel: each rank encodes its share (videos_of_rank); rank 0 adds up what they
          // did.
          std::vector<const ManifestEntry*> mine;
          for (const std::size_t i : videos_of_rank(entries.size()))
            mine.push_back(entries[i]);
          const CacheStats own = cache.ensure(mine);
          const auto all = group->gather_strings(nlohmann::json{
              {"hits", own.hits},
              {"misses", own.misses},
              {"rebuilt", own.rebuilt},
              {"frames", own.frames_encoded},
              {"seconds", own.encode_seconds}}.dump());
          if (!group->is_main()) return;
          for (const auto& text : all) {
            const auto rank = nlohmann::json::parse(text);
            stats.hits += rank.at("hits").get<std::int64_t>();
            stats.misses += rank.at("misses").get<std::int64_t>();
            stats.rebuilt += rank.at("rebuilt").get<std::int64_t>();
            stats.frames_encoded += rank.at("frames").get<std::int64_t>();
            // The ranks encode side by side: the job took as long as the slowest.
            stats.encode_seconds = std::max(stats.encode_seconds, rank.at("seconds").get<double>());
          }
        } else {
          stats = cache.ensure(entries);
        }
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
