#include "models/latent_cache.h"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/progress.h"
#include "core/tensor.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'W', 'M', 'F', 'C', 'L', 'A', 'T', '\n'};
constexpr std::uint32_t kMaxHeaderBytes = 1 << 20;

// The topic only where there is one, so that the entries of every other video keep the header
// they had before topics were keys.
nlohmann::json key_json(const LatentKey& k) {
  nlohmann::json j = {{"tokenizer", k.tokenizer_hash},
                      {"video", k.video_hash},
                      {"width", k.width},
                      {"height", k.height},
                      {"skip", k.skip},
                      {"trim_frames", k.trim_frames},
                      {"dtype", k.fp16 ? "float16" : "float32"}};
  if (!k.topic.empty()) j["topic"] = k.topic;
  return j;
}

LatentKey key_from_json(const nlohmann::json& j) {
  LatentKey k;
  k.tokenizer_hash = j.at("tokenizer").get<std::string>();
  k.video_hash = j.at("video").get<std::string>();
  if (j.contains("topic")) k.topic = j.at("topic").get<std::string>();
  k.width = j.at("width").get<int>();
  k.height = j.at("height").get<int>();
  k.skip = j.at("skip").get<int>();
  k.trim_frames = j.at("trim_frames").get<int>();
  const std::string dtype = j.at("dtype").get<std::string>();
  if (dtype != "float16" && dtype != "float32") throw std::runtime_error("dtype '" + dtype + "'");
  k.fp16 = dtype == "float16";
  return k;
}

std::string payload_hash(const torch::Tensor& payload) {
  return Hasher()
      .update(payload.data_ptr(),
              static_cast<std::size_t>(payload.numel()) * payload.element_size())
      .hex();
}

// Size and newest modification time of a file or a folder's files: when both are unchanged the
// remembered content hash is reused instead of re-reading the video.
std::pair<std::uintmax_t, fs::file_time_type> fingerprint(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) {
    const auto size = fs::file_size(path, ec);
    if (ec) throw DataError(path.string() + ": cannot read video: " + ec.message());
    return {size, fs::last_write_time(path, ec)};
  }
  std::uintmax_t size = 0;
  fs::file_time_type newest = fs::last_write_time(path, ec);
  for (const auto& entry : fs::directory_iterator(path)) {
    if (!entry.is_regular_file()) continue;
    size += entry.file_size();
    newest = std::max(newest, entry.last_write_time());
  }
  return {size, newest};
}

}  // namespace

std::string key_text(const LatentKey& key) {
  return key_json(key).dump();
}

std::string cache_file_stem(const std::string& id) {
  std::string out = id;
  for (char& c : out) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || c == '_';
    if (!ok) c = '_';
  }
  return out.empty() || out[0] == '.' ? "_" + out : out;
}

bool LatentKey::operator==(const LatentKey& o) const {
  return tokenizer_hash == o.tokenizer_hash && video_hash == o.video_hash && topic == o.topic &&
         width == o.width && height == o.height && skip == o.skip && trim_frames == o.trim_frames &&
         fp16 == o.fp16;
}

const char* to_string(CacheStatus status) {
  switch (status) {
    case CacheStatus::kHit:
      return "hit";
    case CacheStatus::kMissing:
      return "missing";
    case CacheStatus::kStale:
      return "stale";
    case CacheStatus::kCorrupt:
      return "corrupt";
  }
  return "?";
}

// ---- file format --------------------------------------------------------------------------------

void write_latent_file(const fs::path& file, const LatentFile& content) {
  const torch::Tensor payload =
      content.latents.detach()
          .to(torch::kCPU, content.key.fp16 ? torch::kFloat16 : torch::kFloat32)
          .contiguous();
  if (content.key.fp16 && !torch::isfinite(payload).all().item<bool>()) {
    throw RuntimeError(file.string() + ": latents exceed the float16 range; set cache.fp16: false");
  }
  nlohmann::json header = {{"format_version", kLatentCacheFormatVersion},
                           {"video_id", content.video_id},
                           {"key", key_json(content.key)},
                           {"shape", payload.sizes().vec()},
                           {"payload_bytes", payload.numel() * payload.element_size()},
                           {"payload_hash", payload_hash(payload)}};
  const std::string text = header.dump();
  const auto length = static_cast<std::uint32_t>(text.size());
  atomic_write_with(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(kMagic, sizeof(kMagic));
    out.write(reinterpret_cast<const char*>(&length), sizeof(length));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.write(static_cast<const char*>(payload.data_ptr()),
              static_cast<std::streamsize>(payload.numel() * payload.element_size()));
    out.flush();
    if (!out) throw RuntimeError(file.string() + ": cannot write: " + std::strerror(errno));
  });
}

LatentFile read_latent_file(const fs::path& file, CacheStatus* status, std::string* problem) {
  LatentFile out;
  auto corrupt = [&](const std::string& why) {
    *status = CacheStatus::kCorrupt;
    if (problem) *problem = why;
    return LatentFile{};
  };
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    *status = CacheStatus::kMissing;
    return out;
  }
  in.seekg(0, std::ios::end);
  const auto file_size = static_cast<std::int64_t>(in.tellg());
  in.seekg(0);
  char magic[sizeof(kMagic)] = {};
  std::uint32_t length = 0;
  in.read(magic, sizeof(magic));
  in.read(reinterpret_cast<char*>(&length), sizeof(length));
  if (!in || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) return corrupt("not a latent file");
  if (length > kMaxHeaderBytes) return corrupt("header length " + std::to_string(length));
  std::string text(length, '\0');
  in.read(text.data(), length);
  if (!in) return corrupt("truncated header");

  nlohmann::json header;
  std::vector<std::int64_t> shape;
  std::int64_t payload_bytes = 0;
  std::string recorded_hash;
  try {
    header = nlohmann::json::parse(text);
    const int version = header.at("format_version").get<int>();
    check_format_version(file, "latent cache", version, kLatentCacheFormatVersion);
    out.video_id = header.at("video_id").get<std::string>();
    out.key = key_from_json(header.at("key"));
    shape = header.at("shape").get<std::vector<std::int64_t>>();
    payload_bytes = header.at("payload_bytes").get<std::int64_t>();
    recorded_hash = header.at("payload_hash").get<std::string>();
  } catch (const DataError&) {
    throw;  // a newer format: refuse rather than overwrite another wmfc's cache
  } catch (const std::exception& e) {
    return corrupt(std::string("bad header: ") + e.what());
  }
  std::int64_t numel = 1;
  for (auto s : shape)
    numel *= s;
  const std::int64_t element = out.key.fp16 ? 2 : 4;
  const std::int64_t data_offset =
      static_cast<std::int64_t>(sizeof(kMagic) + sizeof(length) + length);
  if (shape.size() != 4 || numel <= 0 || numel * element != payload_bytes) {
    return corrupt("header shape and payload size disagree");
  }
  if (file_size - data_offset != payload_bytes) {
    return corrupt("payload is " + std::to_string(file_size - data_offset) + " bytes, expected " +
                   std::to_string(payload_bytes));
  }
  torch::Tensor payload = torch::empty(
      shape, torch::TensorOptions().dtype(out.key.fp16 ? torch::kFloat16 : torch::kFloat32));
  in.read(static_cast<char*>(payload.data_ptr()), static_cast<std::streamsize>(payload_bytes));
  if (!in) return corrupt("truncated payload");
  if (payload_hash(payload) != recorded_hash) return corrupt("payload hash mismatch");
  out.latents = payload.to(torch::kFloat32);
  // A hash only says the bytes are the ones written: a latent that is NaN or Inf would poison
  // every score computed from it.
  if (!torch::isfinite(out.latents).all().item<bool>()) {
    const std::int64_t bad = (~torch::isfinite(out.latents)).sum().item<std::int64_t>();
    return corrupt(std::to_string(bad) + " latent values are NaN or Inf");
  }
  *status = CacheStatus::kHit;
  return out;
}

// ---- LatentCache
// ----------------------------------------------------------------------------------

LatentCache::LatentCache(CacheOptions options, std::shared_ptr<Tokenizer> tokenizer,
                         VideoReadOptions read)
    : options_(std::move(options)), tokenizer_(std::move(tokenizer)), read_(read) {
  if (!tokenizer_) throw RuntimeError("LatentCache: no tokenizer");
  check_tokenizer_size(read_.height, read_.width, "latent cache");
}

LatentKey LatentCache::key_for(const ManifestEntry& entry) {
  const auto [size, modified] = fingerprint(entry.path);
  VideoHash& known = video_hashes_[entry.path.string()];
  if (known.hash.empty() || known.size != size || known.modified != modified) {
    known = {size, modified, hash_file(entry.path)};
  }
  LatentKey key;
  key.tokenizer_hash = tokenizer_->content_hash();
  key.video_hash = known.hash;
  key.topic = entry.topic;
  key.width = read_.width;
  key.height = read_.height;
  key.skip = read_.skip;
  key.trim_frames = read_.max_frames;
  key.fp16 = options_.fp16;
  return key;
}

fs::path LatentCache::file_for(const ManifestEntry& entry, const LatentKey& key) const {
  const std::string variant = std::to_string(key.width) + "x" + std::to_string(key.height) +
                              "-skip" + std::to_string(key.skip) + "-trim" +
                              std::to_string(key.trim_frames) + (key.fp16 ? "-f16" : "-f32");
  return options_.dir / key.tokenizer_hash / variant / (cache_file_stem(entry.id) + ".latent");
}

CacheStatus LatentCache::status(const ManifestEntry& entry) {
  std::lock_guard<std::mutex> lock(mutex_);
  const LatentKey key = key_for(entry);
  CacheStatus status = CacheStatus::kMissing;
  const LatentFile found = read_latent_file(file_for(entry, key), &status);
  if (status == CacheStatus::kHit && (found.key != key || found.video_id != entry.id)) {
    status = CacheStatus::kStale;
  }
  return status;
}

torch::Tensor LatentCache::latents(const ManifestEntry& entry, std::vector<cv::Mat>* decoded) {
  std::lock_guard<std::mutex> lock(mutex_);
  return latents_locked(entry, totals_, decoded);
}

torch::Tensor LatentCache::latents_locked(const ManifestEntry& entry, CacheStats& stats,
                                          std::vector<cv::Mat>* decoded) {
  const LatentKey key = key_for(entry);
  const fs::path file = file_for(entry, key);
  CacheStatus status = CacheStatus::kMissing;
  std::string problem;
  LatentFile found = read_latent_file(file, &status, &problem);
  if (status == CacheStatus::kHit) {
    const LatentShape expected = tokenizer_->latent_shape(key.height, key.width);
    if (found.key != key || found.video_id != entry.id) {
      status = CacheStatus::kStale;
      problem = "its key does not match (video, tokenizer or read options changed)";
    } else if (found.latents.size(1) != expected.channels ||
               found.latents.size(2) != expected.height ||
               found.latents.size(3) != expected.width) {
      status = CacheStatus::kCorrupt;
      problem = "latent shape " + c10::str(found.latents.sizes()) + " does not fit the tokenizer";
    } else {
      ++stats.hits;
      return found.latents;
    }
  }
  if (status == CacheStatus::kMissing) {
    ++stats.misses;
  } else {
    ++stats.rebuilt;
    spdlog::warn("latent cache: {} is {} ({}): re-encoding", file.string(), to_string(status),
                 problem);
  }
  const auto start = std::chrono::steady_clock::now();
  LatentFile fresh;
  fresh.key = key;
  fresh.video_id = entry.id;
  fresh.latents = encode_video(entry, decoded);
  if (!torch::isfinite(fresh.latents).all().item<bool>()) {
    throw DataError(entry.path.string() + ": the tokenizer gave NaN or Inf latents (video " +
                    entry.id + "); nothing was written to the cache");
  }
  write_latent_file(file, fresh);
  stats.frames_encoded += fresh.latents.size(0);
  stats.encode_seconds +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // Return what a later hit returns (fp16 storage rounds the values).
  return key.fp16 ? fresh.latents.to(torch::kFloat16).to(torch::kFloat32) : fresh.latents;
}

torch::Tensor LatentCache::encode_video(const ManifestEntry& entry, std::vector<cv::Mat>* decoded) {
  VideoReadOptions read = read_;
  if (read.fps <= 0) read.fps = entry.fps;  // frame folders have no container fps
  read.topic = entry.topic;
  VideoClip clip = read_video(entry.path, read);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parts;
  const auto frames = static_cast<std::int64_t>(clip.frames.size());
  for (std::int64_t begin = 0; begin < frames; begin += options_.batch_size) {
    const std::int64_t end = std::min(frames, begin + options_.batch_size);
    const std::vector<cv::Mat> batch(clip.frames.begin() + begin, clip.frames.begin() + end);
    parts.push_back(
        tokenizer_->encode(frames_to_tensor(batch).to(tokenizer_->device())).to(torch::kCPU));
  }
  if (decoded) *decoded = std::move(clip.frames);
  return torch::cat(parts, 0).contiguous();
}

CacheStats LatentCache::ensure(const std::vector<const ManifestEntry*>& entries) {
  std::lock_guard<std::mutex> lock(mutex_);
  CacheStats call;
  Progress progress("latent cache", static_cast<std::int64_t>(entries.size()), "videos");
  for (const ManifestEntry* entry : entries) {
    latents_locked(*entry, call);
    progress.set_suffix(std::to_string(call.hits) + " hits, " +
                        std::to_string(call.frames_encoded) + " frames encoded");
    progress.advance();
  }
  progress.finish();
  totals_.hits += call.hits;
  totals_.misses += call.misses;
  totals_.rebuilt += call.rebuilt;
  totals_.frames_encoded += call.frames_encoded;
  totals_.encode_seconds += call.encode_seconds;
  return call;
}

CacheStats LatentCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return totals_;
}

}  // namespace wmfc
