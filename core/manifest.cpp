#include "core/manifest.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/recording.h"
#include "core/video.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {
constexpr const char* kClassNames[] = {"success", "failure", "ood"};
constexpr const char* kSplitNames[] = {"train", "val", "calib", "test"};
constexpr const char* kRegimeNames[] = {"", "site", "new_scenes"};

// Valid UTF-8 (RFC 3629: no overlong forms, no surrogates, at most U+10FFFF) without control
// characters: what an id, path or scenario must be to survive save_manifest and a reload (the
// YAML emitter rewrites invalid bytes), and to be printed in tables and file names.
bool printable_utf8(const std::string& text) {
  const auto* p = reinterpret_cast<const unsigned char*>(text.data());
  const auto* end = p + text.size();
  while (p < end) {
    const unsigned c = *p;
    if (c < 0x80) {
      if (c < 0x20 || c == 0x7f) return false;
      ++p;
      continue;
    }
    int n = 0;
    unsigned code = 0;
    if ((c & 0xe0) == 0xc0) {
      n = 1, code = c & 0x1f;
    } else if ((c & 0xf0) == 0xe0) {
      n = 2, code = c & 0x0f;
    } else if ((c & 0xf8) == 0xf0) {
      n = 3, code = c & 0x07;
    } else {
      return false;
    }
    if (end - p <= n) return false;
    for (int i = 1; i <= n; ++i) {
      if ((p[i] & 0xc0) != 0x80) return false;
      code = (code << 6) | (p[i] & 0x3f);
    }
    static constexpr unsigned kMin[] = {0, 0x80, 0x800, 0x10000};
    if (code < kMin[n] || code > 0x10ffff || (code >= 0xd800 && code <= 0xdfff)) return false;
    p += n + 1;
  }
  return true;
}

[[noreturn]] void fail_at(const std::filesystem::path& file, const YAML::Node& at,
                          const std::string& message) {
  throw DataError(file.string() + ":" + std::to_string(at.Mark().line + 1) + ": " + message);
}
}  // namespace

const char* to_string(VideoClass c) {
  return kClassNames[static_cast<int>(c)];
}
const char* to_string(Split s) {
  return kSplitNames[static_cast<int>(s)];
}

const char* to_string(Regime r) {
  return kRegimeNames[static_cast<int>(r)];
}

std::optional<Regime> parse_regime(const std::string& text) {
  for (int i = 1; i < 3; ++i) {
    if (text == kRegimeNames[i]) return static_cast<Regime>(i);
  }
  return std::nullopt;
}

std::optional<VideoClass> parse_video_class(const std::string& text) {
  for (int i = 0; i < 3; ++i) {
    if (text == kClassNames[i]) return static_cast<VideoClass>(i);
  }
  return std::nullopt;
}

std::optional<Split> parse_split(const std::string& text) {
  for (int i = 0; i < 4; ++i) {
    if (text == kSplitNames[i]) return static_cast<Split>(i);
  }
  return std::nullopt;
}

std::vector<const ManifestEntry*> Manifest::select(Split split) const {
  std::vector<const ManifestEntry*> out;
  for (const auto& v : videos) {
    if (v.split == split) out.push_back(&v);
  }
  return out;
}

std::vector<const ManifestEntry*> Manifest::select(Split split, VideoClass video_class) const {
  std::vector<const ManifestEntry*> out;
  for (const auto& v : videos) {
    if (v.split == split && v.video_class == video_class) out.push_back(&v);
  }
  return out;
}

std::string Manifest::counts_table() const {
  int counts[4][3] = {};
  for (const auto& v : videos)
    ++counts[static_cast<int>(v.split)][static_cast<int>(v.video_class)];
  std::ostringstream out;
  char line[128];
  std::snprintf(line, sizeof(line), "%-6s %8s %8s %8s %8s\n", "split", "success", "failure", "ood",
                "total");
  out << line;
  int totals[3] = {};
  for (int s = 0; s < 4; ++s) {
    std::snprintf(line, sizeof(line), "%-6s %8d %8d %8d %8d\n", kSplitNames[s], counts[s][0],
                  counts[s][1], counts[s][2], counts[s][0] + counts[s][1] + counts[s][2]);
    out << line;
    for (int c = 0; c < 3; ++c)
      totals[c] += counts[s][c];
  }
  std::snprintf(line, sizeof(line), "%-6s %8d %8d %8d %8d\n", "all", totals[0], totals[1],
                totals[2], totals[0] + totals[1] + totals[2]);
  out << line;
  return out.str();
}

namespace {

// A video's place as tables and messages name it: "station", or "site/station" when the
// manifest lists more than one site.
struct PlaceKey {
  std::string site, station;
  bool operator<(const PlaceKey& o) const {
    return site != o.site ? site < o.site : station < o.station;
  }
};

}  // namespace

std::string Manifest::stations_table() const {
  std::vector<PlaceKey> order;
  std::map<PlaceKey, std::array<int, 4>> counts;
  std::set<std::string> sites;
  for (const auto& v : videos) {
    if (v.station.empty()) continue;
    const PlaceKey k{v.site, v.station};
    if (!counts.count(k)) {
      order.push_back(k);
      counts[k] = {0, 0, 0, 0};
    }
    ++counts[k][static_cast<std::size_t>(v.split)];
    sites.insert(v.site);
  }
  if (order.empty()) return "no video names its station\n";
  bool recurring = false;
  for (const auto& [k, c] : counts)
    recurring = recurring || c[0] + c[1] + c[2] + c[3] > 1;
  std::ostringstream out;
  const std::string where =
      sites.size() == 1 ? "site " + *sites.begin() : std::to_string(sites.size()) + " sites";
  const std::string stations =
      std::to_string(order.size()) + (order.size() == 1 ? " station" : " stations");
  if (!recurring) {
    out << where << ": " << stations << ", one video each\n";
    return out.str();
  }
  out << where << ": " << stations << "\n";
  std::size_t width = 7;
  auto name = [&](const PlaceKey& k) {
    return sites.size() == 1 ? k.station : k.site + "/" + k.station;
  };
  for (const auto& k : order)
    width = std::max(width, name(k).size());
  char line[256];
  std::snprintf(line, sizeof(line), "%-*s %6s %6s %6s %6s %6s\n", static_cast<int>(width),
                "station", "train", "val", "calib", "test", "total");
  out << line;
  for (const auto& k : order) {
    const auto& c = counts[k];
    std::snprintf(line, sizeof(line), "%-*s %6d %6d %6d %6d %6d\n", static_cast<int>(width),
                  name(k).c_str(), c[0], c[1], c[2], c[3], c[0] + c[1] + c[2] + c[3]);
    out << line;
  }
  return out.str();
}

void check_regime(const Manifest& m) {
  if (m.regime == Regime::kUndeclared) return;
  const std::string file = m.file.string();
  const std::string regime = to_string(m.regime);
  std::map<PlaceKey, std::array<const ManifestEntry*, 4>> first;  // per station, per split
  std::string site;
  for (const auto& v : m.videos) {
    if (v.station.empty()) {
      throw DataError(file + ": regime " + regime + ": video " + v.id +
                      " names no site and station (every video of a declared regime does)");
    }
    if (m.regime == Regime::kSite) {
      if (site.empty()) site = v.site;
      if (v.site != site) {
        throw DataError(file + ": regime site: video " + v.id + " is at site " + v.site +
                        ", the others before it at " + site + " (a site data set is one site)");
      }
    }
    auto& at = first[PlaceKey{v.site, v.station}];
    auto& slot = at[static_cast<std::size_t>(v.split)];
    if (!slot) slot = &v;
  }
  for (const auto& v : m.videos) {
    const auto& at = first[PlaceKey{v.site, v.station}];
    if (m.regime == Regime::kSite && v.split != Split::kTrain && !at[0]) {
      throw DataError(file + ": regime site: station " + v.station + " (site " + v.site + ") has " +
                      to_string(v.split) + " videos (" + v.id +
                      ") but none in train; every station of a site is seen in training");
    }
    if (m.regime == Regime::kNewScenes) {
      for (int s = 0; s < 4; ++s) {
        const ManifestEntry* other = at[static_cast<std::size_t>(s)];
        if (!other || static_cast<int>(v.split) == s) continue;
        // Name the earlier split first.
        const bool other_first = s < static_cast<int>(v.split);
        const ManifestEntry& one = other_first ? *other : v;
        const ManifestEntry& two = other_first ? v : *other;
        throw DataError(file + ": regime new_scenes: station " + v.station + " (site " + v.site +
                        ") has videos in " + to_string(one.split) + " (" + one.id + ") and " +
                        to_string(two.split) + " (" + two.id +
                        "); a new scene is seen in one split only");
      }
    }
  }
}

Manifest load_manifest(const fs::path& file, bool probe_videos) {
  if (!fs::exists(file)) throw DataError(file.string() + ": manifest not found");
  if (!fs::is_regular_file(file)) throw DataError(file.string() + ": manifest is not a file");
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {  // malformed text, or not a readable file
    throw DataError(file.string() + ":" + std::to_string(e.mark.line + 1) +
                    ": malformed YAML: " + e.msg);
  }
  auto fail = [&](const YAML::Node& at, const std::string& message) { fail_at(file, at, message); };
  if (!doc.IsMap()) throw DataError(file.string() + ": manifest must be a map with `videos:`");
  const int version = doc["format_version"] ? doc["format_version"].as<int>(0) : 1;
  check_format_version(file, "manifest", version, kManifestFormatVersion);
  const YAML::Node videos = doc["videos"];
  if (!videos || !videos.IsSequence()) fail(doc, "manifest has no `videos:` list");

  Manifest manifest;
  manifest.file = fs::absolute(file);
  if (const YAML::Node r = doc["regime"]) {
    const auto parsed = r.IsScalar() ? parse_regime(r.Scalar()) : std::nullopt;
    if (!parsed) {
      fail(r, "regime: unknown regime '" + (r.IsScalar() ? r.Scalar() : std::string("(not text)")) +
                  "' (site|new_scenes)");
    }
    manifest.regime = *parsed;
  }
  const fs::path root = manifest.file.parent_path();
  std::set<std::string> ids;
  static const std::set<std::string> kKnown = {"id",   "path",    "class",    "split",
                                               "fps",  "onset_s", "scenario", "severity",
                                               "site", "station", "topic"};
  for (std::size_t i = 0; i < videos.size(); ++i) {
    const YAML::Node v = videos[i];
    const std::string where = "videos[" + std::to_string(i) + "]";
    if (!v.IsMap()) fail(v, where + ": must be a map");
    for (const auto& kv : v) {
      if (!kv.first.IsScalar()) fail(kv.first, where + ": keys must be names");
      if (!kKnown.count(kv.first.Scalar())) {
        fail(kv.first, where + "." + kv.first.Scalar() + ": unknown key");
      }
    }
    auto need = [&](const char* key) {
      if (!v[key] || v[key].IsNull()) fail_at(file, v, where + ": missing `" + key + "`");
      return v[key];
    };
    // A text value; a list or map there is an error naming the key.
    auto text = [&](const YAML::Node& node, const char* key) {
      if (!node.IsScalar()) fail(node, where + "." + key + ": must be text");
      if (!printable_utf8(node.Scalar())) {
        fail(node, where + "." + key + ": must be UTF-8 text without control characters");
      }
      return node.Scalar();
    };
    auto number = [&](const char* key) {
      try {
        return need(key).as<double>();
      } catch (const YAML::BadConversion&) {
        fail_at(file, v[key],
                where + "." + key + ": must be a number, got '" + v[key].Scalar() + "'");
      }
    };
    ManifestEntry e;
    e.id = text(need("id"), "id");
    if (!ids.insert(e.id).second) fail(v, where + ": duplicate id '" + e.id + "'");
    e.relative_path = text(need("path"), "path");
    e.path = (root / e.relative_path).lexically_normal();
    // A data set is its folder: a path that leaves it would make copies, hashes and
    // `replace_folder` of the data set miss (or reach) files that are not its own.
    const fs::path inside = e.path.lexically_relative(root);
    if (fs::path(e.relative_path).is_absolute() || inside.empty() || *inside.begin() == "..") {
      fail(need("path"), where + " (" + e.id + "): path '" + e.relative_path +
                             "' leads outside the manifest's folder (a path is relative to it)");
    }
    const std::string cls = text(need("class"), "class");
    const auto parsed_class = parse_video_class(cls);
    if (!parsed_class)
      fail(v, where + " (" + e.id + "): unknown class '" + cls + "' (success|failure|ood)");
    e.video_class = *parsed_class;
    const std::string split = text(need("split"), "split");
    const auto parsed_split = parse_split(split);
    if (!parsed_split)
      fail(v, where + " (" + e.id + "): unknown split '" + split + "' (train|val|calib|test)");
    e.split = *parsed_split;
    if (v["topic"]) e.topic = text(v["topic"], "topic");
    // A recording's fps may come from its time stamps; their count is then its frame count, so
    // probing below does not read it a second time.
    std::optional<int> recorded_frames;
    if (!v["fps"] && is_recording(e.path) && fs::exists(e.path)) {
      const auto stamps = read_recording_stamps(e.path, e.topic).stamps_ns;
      e.fps = fps_from_stamps(stamps, e.path.string() + " (" + e.id + ")");
      recorded_frames = static_cast<int>(stamps.size());
    } else {
      e.fps = number("fps");
    }
    if (!(e.fps > 0)) fail(v, where + " (" + e.id + "): fps must be > 0");
    e.onset_s = number("onset_s");
    if (!(e.onset_s >= 0)) fail(v, where + " (" + e.id + "): onset_s must be >= 0");
    if (v["scenario"]) e.scenario = text(v["scenario"], "scenario");
    if (v["severity"]) {
      e.severity = number("severity");
      if (e.severity < 0 || e.severity > 1)
        fail(v, where + " (" + e.id + "): severity must be in [0,1]");
    }
    if (v["site"]) e.site = text(v["site"], "site");
    if (v["station"]) e.station = text(v["station"], "station");
    if (e.site.empty() != e.station.empty()) {
      fail(v, where + " (" + e.id + "): `site` and `station` come together (" +
                  (e.site.empty() ? "station without site" : "site without station") + ")");
    }
    if (!fs::exists(e.path))
      fail(v, where + " (" + e.id + "): video not found: " + e.path.string());
    if (probe_videos) {
      const int frames = recorded_frames ? *recorded_frames : probe_video(e.path, e.topic).frames;
      const double duration = frames / e.fps;
      if (e.onset_s > duration) {
        fail(v, where + " (" + e.id + "): onset_s " + std::to_string(e.onset_s) +
                    " is after the end of the video (" + std::to_string(duration) + " s)");
      }
    }
    manifest.videos.push_back(std::move(e));
  }
  if (manifest.videos.empty()) fail(videos, "manifest lists no videos");
  check_regime(manifest);
  return manifest;
}

void save_manifest(const Manifest& manifest, const fs::path& file) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "format_version" << YAML::Value << kManifestFormatVersion;
  if (manifest.regime != Regime::kUndeclared)
    out << YAML::Key << "regime" << YAML::Value << to_string(manifest.regime);
  out << YAML::Key << "videos" << YAML::Value << YAML::BeginSeq;
  for (const auto& e : manifest.videos) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value << e.id;
    out << YAML::Key << "path" << YAML::Value << e.relative_path;
    out << YAML::Key << "class" << YAML::Value << to_string(e.video_class);
    out << YAML::Key << "split" << YAML::Value << to_string(e.split);
    out << YAML::Key << "fps" << YAML::Value << e.fps;
    out << YAML::Key << "onset_s" << YAML::Value << e.onset_s;
    if (!e.scenario.empty()) out << YAML::Key << "scenario" << YAML::Value << e.scenario;
    if (e.severity >= 0) out << YAML::Key << "severity" << YAML::Value << e.severity;
    if (!e.station.empty()) {
      out << YAML::Key << "site" << YAML::Value << e.site;
      out << YAML::Key << "station" << YAML::Value << e.station;
    }
    if (!e.topic.empty()) out << YAML::Key << "topic" << YAML::Value << e.topic;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  atomic_write_text(file, std::string(out.c_str()) + "\n");
}

}  // namespace wmfc
