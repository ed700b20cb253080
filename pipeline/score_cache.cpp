#include "pipeline/score_cache.h"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <utility>

#include "core/artifacts.h"
#include "core/errors.h"
#include "pipeline/shard.h"

namespace wmfc {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'W', 'M', 'F', 'C', 'S', 'C', 'R', '\n'};
constexpr std::uint32_t kMaxHeaderBytes = 1 << 20;

}  // namespace

std::string scoring_identity(const Bands& bands, const std::vector<std::string>& metrics,
                             InferencePrecision precision) {
  if (bands.file.empty()) throw RuntimeError("score cache: the bands were not read from a file");
  return nlohmann::json{{"format_version", kScoreCacheFormatVersion},
                        {"bands", hash_file(bands.file)},
                        {"metrics", metrics},
                        {"precision", to_string(precision)}}
      .dump();
}

ScoreCache::ScoreCache(const fs::path& dir, std::string identity)
    : identity_(std::move(identity)), folder_(dir / hash_text(identity_)) {}

fs::path ScoreCache::file_for(const ManifestEntry& entry) const {
  return folder_ / (cache_file_stem(entry.id) + ".scores");
}

std::string ScoreCache::header_for(const ManifestEntry& entry, const LatentKey& key) const {
  return nlohmann::json{{"identity", nlohmann::json::parse(identity_)},
                        {"video_id", entry.id},
                        {"video", nlohmann::json::parse(key_text(key))}}
      .dump();
}

std::optional<std::string> ScoreCache::read(const ManifestEntry& entry, const LatentKey& key) {
  const fs::path file = file_for(entry);
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  const auto corrupt = [&](const std::string& why) -> std::optional<std::string> {
    spdlog::warn("score cache: {} is corrupt ({}): scoring again", file.string(), why);
    return std::nullopt;
  };
  char magic[sizeof(kMagic)] = {};
  std::uint32_t header_bytes = 0;
  std::uint64_t payload_bytes = 0;
  in.read(magic, sizeof(magic));
  in.read(reinterpret_cast<char*>(&header_bytes), sizeof(header_bytes));
  if (!in || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) return corrupt("not a score file");
  if (header_bytes > kMaxHeaderBytes)
    return corrupt("header length " + std::to_string(header_bytes));
  std::string header(header_bytes, '\0');
  in.read(header.data(), header_bytes);
  std::string payload_hash(16, '\0');
  in.read(payload_hash.data(), static_cast<std::streamsize>(payload_hash.size()));
  in.read(reinterpret_cast<char*>(&payload_bytes), sizeof(payload_bytes));
  if (!in) return corrupt("truncated header");
  if (header != header_for(entry, key)) return std::nullopt;  // stale: another identity or video
  const std::streamoff start = in.tellg();
  in.seekg(0, std::ios::end);
  if (static_cast<std::uint64_t>(in.tellg() - start) != payload_bytes) {
    return corrupt("payload of " + std::to_string(in.tellg() - start) + " bytes, the header says " +
                   std::to_string(payload_bytes));
  }
  in.seekg(start);
  std::string packed(payload_bytes, '\0');
  in.read(packed.data(), static_cast<std::streamsize>(payload_bytes));
  if (!in) return corrupt("truncated payload");
  if (hash_text(packed) != payload_hash) return corrupt("payload hash differs");
  try {
    unpack_scores(packed);
  } catch (const DataError& e) {
    return corrupt(e.what());
  }
  ++hits_;
  return packed;
}

void ScoreCache::write(const ManifestEntry& entry, const LatentKey& key,
                       const std::string& packed) {
  const fs::path file = file_for(entry);
  const std::string header = header_for(entry, key);
  const auto header_bytes = static_cast<std::uint32_t>(header.size());
  const std::string payload_hash = hash_text(packed);
  const auto payload_bytes = static_cast<std::uint64_t>(packed.size());
  fs::create_directories(folder_);
  atomic_write_with(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(kMagic, sizeof(kMagic));
    out.write(reinterpret_cast<const char*>(&header_bytes), sizeof(header_bytes));
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    out.write(payload_hash.data(), static_cast<std::streamsize>(payload_hash.size()));
    out.write(reinterpret_cast<const char*>(&payload_bytes), sizeof(payload_bytes));
    out.write(packed.data(), static_cast<std::streamsize>(packed.size()));
    out.flush();
    if (!out) throw RuntimeError(file.string() + ": cannot write: " + std::strerror(errno));
  });
}

}  // namespace wmfc
