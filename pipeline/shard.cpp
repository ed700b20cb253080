#include "pipeline/shard.h"

#include <cstdint>
#include <cstring>

#include "core/distributed.h"
#include "core/errors.h"
#include "pipeline/detector.h"

namespace wmfc {

namespace {

template <typename T>
void put(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// Reads from `bytes` at `at`, checking that the bytes are there.
class Reader {
 public:
  explicit Reader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  T get() {
    T value;
    take(&value, sizeof(T));
    return value;
  }
  void take(void* into, std::size_t n) {
    if (n == 0) return;  // `into` may be the null data() of an empty vector
    if (bytes_.size() - at_ < n) throw DataError("packed scores: cut short");
    std::memcpy(into, bytes_.data() + at_, n);
    at_ += n;
  }
  bool done() const { return at_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  std::size_t at_ = 0;
};

// Every rank's (index, result) records, joined by index on rank 0.
std::vector<std::string> gathered(DistributedGroup& group, std::size_t videos,
                                  const std::vector<std::size_t>& indices,
                                  const std::vector<std::string>& results) {
  std::string mine;
  for (std::size_t k = 0; k < indices.size(); ++k) {
    put<std::uint64_t>(mine, indices[k]);
    put<std::uint64_t>(mine, results[k].size());
    mine += results[k];
  }
  const std::vector<std::string> all = group.gather_strings(mine);
  std::vector<std::string> by_index;
  if (!group.is_main()) return by_index;
  by_index.resize(videos);
  for (const std::string& part : all) {
    Reader reader(part);
    while (!reader.done()) {
      const auto index = reader.get<std::uint64_t>();
      const auto size = reader.get<std::uint64_t>();
      if (index >= videos) throw DataError("packed scores: video index out of range");
      by_index[index].resize(size);
      reader.take(by_index[index].data(), size);
    }
  }
  return by_index;
}

}  // namespace

std::vector<std::size_t> videos_of_rank(std::size_t count) {
  const auto group = default_group();
  const std::size_t world = group ? static_cast<std::size_t>(group->size()) : 1;
  const std::size_t rank = group ? static_cast<std::size_t>(group->rank()) : 0;
  std::vector<std::size_t> indices;
  for (std::size_t i = rank; i < count; i += world)
    indices.push_back(i);
  return indices;
}

std::vector<std::string> for_each_video_sharded(
    const std::vector<const ManifestEntry*>& videos, int workers, Progress& progress,
    const std::function<std::string(std::size_t index, const ManifestEntry& video)>& task) {
  const auto group = default_group();
  const std::vector<std::size_t> indices = videos_of_rank(videos.size());
  std::vector<const ManifestEntry*> mine;
  for (const std::size_t i : indices)
    mine.push_back(videos[i]);
  std::vector<std::string> results(mine.size());
  for_each_video(mine, workers, progress, [&](std::size_t k, const ManifestEntry& entry) {
    results[k] = task(indices[k], entry);
  });
  if (!group) return results;
  return gathered(*group, videos.size(), indices, results);
}

std::string pack_scores(const std::vector<PairScores>& scores) {
  std::string out;
  put<std::uint64_t>(out, scores.size());
  for (const PairScores& map : scores) {
    put<std::uint64_t>(out, map.size());
    for (const auto& [metric, values] : map) {
      put<std::uint64_t>(out, metric.size());
      out += metric;
      put<std::uint64_t>(out, values.size());
      if (!values.empty())
        out.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
    }
  }
  return out;
}

std::vector<PairScores> unpack_scores(const std::string& bytes) {
  Reader reader(bytes);
  // No count can exceed the size of the whole packet: a damaged one fails here, before it sizes
  // an allocation.
  auto count = [&] {
    const auto n = reader.get<std::uint64_t>();
    if (n > bytes.size()) throw DataError("packed scores: damaged count");
    return static_cast<std::size_t>(n);
  };
  std::vector<PairScores> scores(count());
  for (PairScores& map : scores) {
    const std::size_t entries = count();
    for (std::size_t e = 0; e < entries; ++e) {
      std::string metric(count(), '\0');
      reader.take(metric.data(), metric.size());
      std::vector<double>& values = map[metric];
      values.resize(count());
      reader.take(values.data(), values.size() * sizeof(double));
    }
  }
  if (!reader.done()) throw DataError("packed scores: bytes after the end");
  return scores;
}

}  // namespace wmfc
