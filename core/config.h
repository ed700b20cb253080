// YAML configuration → typed options. Every key a reader asks for is recorded, with its default
// when absent, so that (1) keys nobody asked for are reported as unknown and (2) the resolved
// configuration, defaults included, can be written back as YAML.
//
// Errors name the file, the line and the key path:
//   success.yaml:12: train.optimizer.lr: must be > 0, got -1
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace wmfc {

// A loaded configuration document: `base:` inheritance resolved, `--set` overrides applied.
class Config {
 public:
  // Loads `path`, following `base: other.yaml` (relative to the including file) recursively.
  // Keys of the including file override those of its base; maps merge key by key.
  static Config load(const std::filesystem::path& path);
  // The same, then `overrides` (--set key.path=value) applied in order.
  static Config load(const std::filesystem::path& path, const std::vector<std::string>& overrides);
  // Parses YAML text; `origin` names it in error messages. Relative paths in it resolve against
  // `base_dir` (the working directory when empty).
  static Config parse(const std::string& text, const std::string& origin,
                      const std::filesystem::path& base_dir = {});

  // Applies `key.path=value` (value parsed as YAML scalar or flow sequence/map).
  void set(const std::string& assignment);

  // Emits the resolved document: every key that was read, with the value used (defaults included).
  std::string resolved_yaml() const;
  // The same, with every value read by Section::path (as resolved against the file that set it)
  // written relative to `dir`, an absolute folder, when it lies inside it, and absolute otherwise.
  // Config::parse(text, origin, dir) reads the same paths back, and after the folder is moved or
  // copied the paths inside it follow it (bands.json records its experiment this way).
  std::string resolved_yaml_relative_to(const std::filesystem::path& dir) const;
  // One key of that document ("data.resolution"): a scalar as its text, a sequence or map in YAML
  // flow style ("[256, 144]"). UsageError naming the key when the document has none.
  std::string resolved_value_relative_to(const std::string& key_path,
                                         const std::filesystem::path& dir) const;
  // The resolved values of the top-level `sections` only, in that order, without the values read
  // by Section::path (where files lie, not what they hold) and without the key paths in `ignore`
  // ("calibration.quantiles"). A key added to one of the sections later enters it unasked: what
  // a hash of this text stands for cannot fall behind the options.
  std::string resolved_yaml_of(const std::vector<std::string>& sections,
                               const std::vector<std::string>& ignore = {}) const;
  // Keys whose values differ between two resolved documents ("train.lr: 0.001 → 0.002"),
  // ignoring the key paths in `ignore`. Used to check that --resume continues the same run.
  static std::vector<std::string> differences(const std::string& yaml_a, const std::string& yaml_b,
                                              const std::vector<std::string>& ignore = {});

  class Section root() const;

  struct State;

 private:
  friend class Section;
  std::shared_ptr<State> state_;
};

// A view onto one map of the configuration at a key path ("train.optimizer").
class Section {
 public:
  // Typed readers. `fallback` is used (and recorded) when the key is absent.
  double number(const std::string& key, double fallback) const;
  std::int64_t integer(const std::string& key, std::int64_t fallback) const;
  bool boolean(const std::string& key, bool fallback) const;
  std::string text(const std::string& key, const std::string& fallback) const;
  // Like `text` but the value must be one of `choices`.
  std::string choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& choices) const;
  // The same for an enum: `choices` pairs each accepted text with its value; `fallback` is a text
  // among them.
  template <typename Enum>
  Enum choice(const std::string& key, const std::string& fallback,
              const std::vector<std::pair<std::string, Enum>>& choices) const {
    std::vector<std::string> texts;
    for (const auto& c : choices)
      texts.push_back(c.first);
    const std::string chosen = choice(key, fallback, texts);
    for (const auto& c : choices) {
      if (c.first == chosen) return c.second;
    }
    return choices.front().second;  // not reached: choice() accepted one of them
  }
  // A path; relative values resolve against the directory of the file that set them.
  std::filesystem::path path(const std::string& key, const std::string& fallback) const;
  std::vector<double> numbers(const std::string& key, const std::vector<double>& fallback) const;
  std::vector<std::int64_t> integers(const std::string& key,
                                     const std::vector<std::int64_t>& fallback) const;
  std::vector<std::string> texts(const std::string& key,
                                 const std::vector<std::string>& fallback) const;
  bool has(const std::string& key) const;

  // Range checks on a value already read; they throw ConfigError naming file, line and key.
  double positive(const std::string& key, double fallback) const;                        // > 0
  double non_negative(const std::string& key, double fallback) const;                    // >= 0
  double in_range(const std::string& key, double fallback, double lo, double hi) const;  // [lo, hi]
  std::int64_t positive_int(const std::string& key, std::int64_t fallback) const;        // >= 1
  std::int64_t int_in_range(const std::string& key, std::int64_t fallback, std::int64_t lo,
                            std::int64_t hi) const;

  // A sub-map; absent → an empty section (all defaults).
  Section child(const std::string& key) const;
  // A sequence of maps (e.g. a list of scenarios).
  std::vector<Section> children(const std::string& key) const;
  // Keys present in this map, in document order.
  std::vector<std::string> keys() const;

  // Throws ConfigError at `key` with "file:line: path.key: message".
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  // Throws ConfigError for every key in this section (recursively) that no reader asked for.
  void reject_unknown() const;

  const std::string& key_path() const { return path_; }

 private:
  friend class Config;
  Section(std::shared_ptr<Config::State> state, YAML::Node node, YAML::Node resolved,
          std::string path);
  std::string full(const std::string& key) const;
  YAML::Node value(const std::string& key) const;   // marks the key as read; null when absent
  std::string where(const std::string& key) const;  // "file:line" (or "--set k=v")
  std::shared_ptr<Config::State> state_;
  YAML::Node node_;
  mutable YAML::Node resolved_;
  std::string path_;
};

}  // namespace wmfc
