#include "core/config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "core/errors.h"

namespace wmfc {
namespace fs = std::filesystem;

struct Config::State {
  YAML::Node root;                                        // merged document
  YAML::Node resolved = YAML::Node(YAML::NodeType::Map);  // every value read, defaults included
  std::map<std::string, std::string> origin;   // key path → file (or "--set") that set it
  std::map<std::string, fs::path> origin_dir;  // key path → folder of that file
  std::map<std::string, int> origin_line;      // key path → line of the key in that file
  std::set<std::string> read;                  // key paths some reader asked for
  std::map<std::string, fs::path> paths;       // key path → absolute value, for Section::path
  std::string top_file;
};

namespace {

constexpr int kMaxBaseDepth = 16;

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

// Records which file set every key path of `node`.
// Merged maps are new nodes without marks, so lines are recorded here, from the source file.
void record_origin(Config::State& state, const YAML::Node& node, const std::string& path,
                   const std::string& file, const fs::path& dir) {
  if (!path.empty()) {
    state.origin[path] = file;
    state.origin_dir[path] = dir;
  }
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string child = join(path, kv.first.as<std::string>());
      state.origin_line[child] = kv.first.Mark().line + 1;
      record_origin(state, kv.second, child, file, dir);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      record_origin(state, node[i], path + "[" + std::to_string(i) + "]", file, dir);
    }
  }
}

// Deep merge: maps merge key by key, anything else in `over` replaces `base`.
YAML::Node merge(const YAML::Node& base, const YAML::Node& over) {
  if (!base.IsMap() || !over.IsMap()) return over;
  YAML::Node out(YAML::NodeType::Map);
  for (const auto& kv : base)
    out[kv.first.as<std::string>()] = kv.second;
  for (const auto& kv : over) {
    const std::string key = kv.first.as<std::string>();
    // The value so far (`base`'s, or an earlier duplicate of the key in `over`) is the base.
    if (out[key].IsDefined() && out[key].IsMap() && kv.second.IsMap()) {
      out[key] = merge(out[key], kv.second);
    } else {
      out[key] = kv.second;
    }
  }
  return out;
}

// Every map key in `node` must be a plain name (`? [a, b]: 1` is valid YAML, not a config key),
// and appear once per map (yaml-cpp keeps both copies of a repeated key).
void check_keys(const YAML::Node& node, const std::string& origin) {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string where = origin + ":" + std::to_string(kv.first.Mark().line + 1) + ": ";
      if (!kv.first.IsScalar())
        throw ConfigError(where + "a key must be a name, not a list or map");
      if (!seen.insert(kv.first.Scalar()).second) {
        throw ConfigError(where + kv.first.Scalar() + ": the key appears twice in one map");
      }
      check_keys(kv.second, origin);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node)
      check_keys(item, origin);
  }
}

YAML::Node parse_yaml(const std::string& text, const std::string& origin) {
  try {
    YAML::Node doc = YAML::Load(text);
    if (doc.IsNull()) return YAML::Node(YAML::NodeType::Map);
    if (!doc.IsMap()) {
      throw ConfigError(origin + ":" + std::to_string(doc.Mark().line + 1) +
                        ": the document must be a map of keys");
    }
    check_keys(doc, origin);
    return doc;
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin + ":" + std::to_string(e.mark.line + 1) +
                      ": malformed YAML: " + e.msg);
  }
}

YAML::Node load_file(Config::State& state, const fs::path& path, int depth) {
  if (depth > kMaxBaseDepth)
    throw ConfigError(path.string() + ": `base:` chain is too deep (a cycle?)");
  if (!fs::exists(path)) throw ConfigError(path.string() + ": config file not found");
  // A folder or a device (`base: /dev/zero`) would be read forever or throw from the stream.
  if (!fs::is_regular_file(path)) throw ConfigError(path.string() + ": config is not a file");
  std::ifstream in(path);
  if (!in) throw ConfigError(path.string() + ": cannot read config file");
  std::stringstream text;
  text << in.rdbuf();
  YAML::Node doc = parse_yaml(text.str(), path.string());
  YAML::Node base_doc(YAML::NodeType::Map);
  if (doc["base"]) {
    const YAML::Node base_key = doc["base"];
    if (!base_key.IsScalar()) {
      throw ConfigError(path.string() + ":" + std::to_string(base_key.Mark().line + 1) +
                        ": base: must be a file name");
    }
    base_doc = load_file(state, path.parent_path() / base_key.as<std::string>(), depth + 1);
    doc.remove("base");
  }
  record_origin(state, doc, "", path.string(), path.parent_path());
  return merge(base_doc, doc);
}

std::string scalar_text(const YAML::Node& node) {
  if (node.IsScalar()) return node.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

Config Config::load(const fs::path& path) {
  Config config;
  config.state_ = std::make_shared<State>();
  config.state_->top_file = path.string();
  config.state_->root = load_file(*config.state_, path, 0);
  return config;
}

Config Config::load(const fs::path& path, const std::vector<std::string>& overrides) {
  Config config = load(path);
  for (const auto& assignment : overrides)
    config.set(assignment);
  return config;
}

Config Config::parse(const std::string& text, const std::string& origin, const fs::path& base_dir) {
  Config config;
  config.state_ = std::make_shared<State>();
  config.state_->top_file = origin;
  config.state_->root = parse_yaml(text, origin);
  record_origin(*config.state_, config.state_->root, "", origin,
                base_dir.empty() ? fs::current_path() : base_dir);
  return config;
}

void Config::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw UsageError("--set " + assignment + ": expected key.path=value");
  }
  const std::string key_path = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw UsageError("--set " + assignment + ": malformed value: " + e.msg);
  }
  check_keys(value, "--set " + assignment);
  // Walk/create the maps along the path, then replace the leaf.
  std::vector<std::string> parts;
  std::stringstream split(key_path);
  for (std::string part; std::getline(split, part, '.');) {
    if (part.empty()) throw UsageError("--set " + assignment + ": empty key in path");
    parts.push_back(part);
  }
  std::vector<YAML::Node> chain{state_->root};
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (!next.IsDefined() || !next.IsMap()) {
      if (next.IsDefined() && !next.IsNull()) {
        throw UsageError("--set " + assignment + ": " + parts[i] + " is not a map");
      }
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[i]];
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
  record_origin(*state_, value, key_path, "--set " + assignment, fs::current_path());
}

namespace {
void flatten(const YAML::Node& node, const std::string& path,
             std::map<std::string, std::string>& out) {
  if (node.IsMap()) {
    for (const auto& kv : node)
      flatten(kv.second, join(path, kv.first.as<std::string>()), out);
  } else if (node.IsSequence() && node.size() > 0 && node[0].IsMap()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      flatten(node[i], path + "[" + std::to_string(i) + "]", out);
    }
  } else {
    out[path] = scalar_text(node);
  }
}
}  // namespace

std::vector<std::string> Config::differences(const std::string& yaml_a, const std::string& yaml_b,
                                             const std::vector<std::string>& ignore) {
  std::map<std::string, std::string> a, b;
  flatten(parse_yaml(yaml_a, "a"), "", a);
  flatten(parse_yaml(yaml_b, "b"), "", b);
  std::set<std::string> keys;
  for (const auto& kv : a)
    keys.insert(kv.first);
  for (const auto& kv : b)
    keys.insert(kv.first);
  std::vector<std::string> out;
  for (const auto& key : keys) {
    if (std::find(ignore.begin(), ignore.end(), key) != ignore.end()) continue;
    const auto ia = a.find(key);
    const auto ib = b.find(key);
    const std::string va = ia == a.end() ? "(absent)" : ia->second;
    const std::string vb = ib == b.end() ? "(absent)" : ib->second;
    if (va != vb) out.push_back(key + ": " + va + " → " + vb);
  }
  return out;
}

std::string Config::resolved_yaml() const {
  YAML::Emitter out;
  out << state_->resolved;
  return std::string(out.c_str()) + "\n";
}

std::string Config::resolved_value_relative_to(const std::string& key_path,
                                               const fs::path& dir) const {
  YAML::Node node = YAML::Load(resolved_yaml_relative_to(dir));
  std::stringstream split(key_path);
  for (std::string part; std::getline(split, part, '.');) {
    if (!node.IsMap() || !node[part]) {
      throw UsageError(key_path + ": not a key of the resolved configuration");
    }
    // reset() rebinds the handle; assigning a YAML::Node would overwrite the node it refers to.
    node.reset(node[part]);
  }
  if (node.IsScalar()) return node.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

std::string Config::resolved_yaml_relative_to(const fs::path& dir) const {
  YAML::Node resolved = YAML::Clone(state_->resolved);
  for (const auto& [key_path, absolute] : state_->paths) {
    if (key_path.find('[') != std::string::npos) continue;  // paths inside lists: none so far
    std::vector<std::string> parts;
    std::stringstream split(key_path);
    for (std::string part; std::getline(split, part, '.');)
      parts.push_back(part);
    YAML::Node node = resolved;
    // reset() rebinds the handle; assigning a YAML::Node would overwrite the node it refers to.
    for (std::size_t i = 0; i + 1 < parts.size() && node.IsMap(); ++i)
      node.reset(node[parts[i]]);
    if (!node.IsMap()) continue;
    // Inside `dir`: relative, it travels with the folder. Elsewhere: absolute, it stays put.
    const fs::path relative = absolute.lexically_relative(dir);
    const bool inside = !relative.empty() && *relative.begin() != "..";
    node[parts.back()] = inside ? relative.string() : absolute.string();
  }
  YAML::Emitter out;
  out << resolved;
  return std::string(out.c_str()) + "\n";
}

std::string Config::resolved_yaml_of(const std::vector<std::string>& sections,
                                     const std::vector<std::string>& ignore) const {
  std::set<std::string> dropped(ignore.begin(), ignore.end());
  for (const auto& entry : state_->paths)
    dropped.insert(entry.first);
  // Copies `node` (at key path `path`) without the dropped key paths.
  const std::function<YAML::Node(const YAML::Node&, const std::string&)> kept =
      [&](const YAML::Node& node, const std::string& path) {
        if (!node.IsMap()) return YAML::Clone(node);
        YAML::Node copy(YAML::NodeType::Map);
        for (const auto& item : node) {
          const std::string key = join(path, item.first.as<std::string>());
          if (dropped.count(key) == 0) copy[item.first.as<std::string>()] = kept(item.second, key);
        }
        return copy;
      };
  const YAML::Node& resolved = state_->resolved;  // const: a lookup must not add the key
  YAML::Node out_node(YAML::NodeType::Map);
  for (const auto& section : sections) {
    if (resolved[section] && dropped.count(section) == 0)
      out_node[section] = kept(resolved[section], section);
  }
  YAML::Emitter out;
  out << out_node;
  return std::string(out.c_str()) + "\n";
}

Section Config::root() const {
  return Section(state_, state_->root, state_->resolved, "");
}

// ---- Section
// -------------------------------------------------------------------------------------

Section::Section(std::shared_ptr<Config::State> state, YAML::Node node, YAML::Node resolved,
                 std::string path)
    : state_(std::move(state)), node_(node), resolved_(resolved), path_(std::move(path)) {}

std::string Section::full(const std::string& key) const {
  return join(path_, key);
}

YAML::Node Section::value(const std::string& key) const {
  // An absent key reads as an *undefined* node (a default YAML::Node is a defined null).
  const YAML::Node absent(YAML::NodeType::Undefined);
  state_->read.insert(full(key));
  if (!node_.IsDefined() || !node_.IsMap()) return absent;
  YAML::Node v = node_[key];
  if (!v.IsDefined() || v.IsNull()) return absent;
  return v;
}

std::string Section::where(const std::string& key) const {
  // The most specific key path whose origin is known: its file and the line of its key.
  std::string probe = full(key);
  while (!probe.empty()) {
    auto it = state_->origin.find(probe);
    if (it != state_->origin.end()) {
      if (it->second.rfind("--set", 0) == 0) return it->second;
      auto line = state_->origin_line.find(probe);
      return line == state_->origin_line.end() ? it->second
                                               : it->second + ":" + std::to_string(line->second);
    }
    const auto cut = probe.find_last_of(".[");
    probe = cut == std::string::npos ? "" : probe.substr(0, cut);
  }
  return state_->top_file;
}

void Section::fail(const std::string& key, const std::string& message) const {
  throw ConfigError(where(key) + ": " + full(key) + ": " + message);
}

bool Section::has(const std::string& key) const {
  return node_.IsDefined() && node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

double Section::number(const std::string& key, double fallback) const {
  YAML::Node v = value(key);
  double out = fallback;
  if (v) {
    if (!v.IsScalar()) fail(key, "must be a number, got " + scalar_text(v));
    try {
      out = v.as<double>();
    } catch (const YAML::BadConversion&) {
      fail(key, "must be a number, got '" + v.Scalar() + "'");
    }
    if (!std::isfinite(out)) fail(key, "must be finite, got " + v.Scalar());
  }
  resolved_[key] = out;
  return out;
}

std::int64_t Section::integer(const std::string& key, std::int64_t fallback) const {
  YAML::Node v = value(key);
  std::int64_t out = fallback;
  if (v) {
    if (!v.IsScalar()) fail(key, "must be an integer, got " + scalar_text(v));
    try {
      out = v.as<long long>();
    } catch (const YAML::BadConversion&) {
      fail(key, "must be an integer, got '" + v.Scalar() + "'");
    }
  }
  resolved_[key] = static_cast<long long>(out);
  return out;
}

bool Section::boolean(const std::string& key, bool fallback) const {
  YAML::Node v = value(key);
  bool out = fallback;
  if (v) {
    if (!v.IsScalar()) fail(key, "must be true or false, got " + scalar_text(v));
    try {
      out = v.as<bool>();
    } catch (const YAML::BadConversion&) {
      fail(key, "must be true or false, got '" + v.Scalar() + "'");
    }
  }
  resolved_[key] = out;
  return out;
}

std::string Section::text(const std::string& key, const std::string& fallback) const {
  YAML::Node v = value(key);
  std::string out = fallback;
  if (v) {
    if (!v.IsScalar()) fail(key, "must be a string, got " + scalar_text(v));
    out = v.Scalar();
  }
  resolved_[key] = out;
  return out;
}

std::string Section::choice(const std::string& key, const std::string& fallback,
                            const std::vector<std::string>& choices) const {
  const std::string out = text(key, fallback);
  for (const auto& c : choices) {
    if (c == out) return out;
  }
  std::string list;
  for (const auto& c : choices)
    list += (list.empty() ? "" : "|") + c;
  fail(key, "must be one of " + list + ", got '" + out + "'");
}

fs::path Section::path(const std::string& key, const std::string& fallback) const {
  const bool given = has(key);
  const std::string raw = text(key, fallback);
  if (raw.empty()) return {};
  fs::path p(raw);
  if (!p.is_absolute() && given) {
    auto it = state_->origin_dir.find(full(key));
    if (it != state_->origin_dir.end()) p = (it->second / p).lexically_normal();
  }
  state_->paths[full(key)] = fs::absolute(p).lexically_normal();
  return p;
}

namespace {
template <class T>
std::vector<T> read_list(const Section& section, const YAML::Node& v, const std::string& key,
                         const char* what) {
  std::vector<T> out;
  if (!v.IsSequence()) section.fail(key, std::string("must be a list of ") + what);
  for (const auto& item : v) {
    try {
      out.push_back(item.as<T>());
    } catch (const YAML::BadConversion&) {
      section.fail(key, std::string("must be a list of ") + what + ", got " + scalar_text(v));
    }
  }
  return out;
}
}  // namespace

std::vector<double> Section::numbers(const std::string& key,
                                     const std::vector<double>& fallback) const {
  YAML::Node v = value(key);
  std::vector<double> out = v ? read_list<double>(*this, v, key, "numbers") : fallback;
  resolved_[key] = out;
  resolved_[key].SetStyle(YAML::EmitterStyle::Flow);
  return out;
}

std::vector<std::int64_t> Section::integers(const std::string& key,
                                            const std::vector<std::int64_t>& fallback) const {
  YAML::Node v = value(key);
  std::vector<std::int64_t> out;
  if (v) {
    for (long long x : read_list<long long>(*this, v, key, "integers"))
      out.push_back(x);
  } else {
    out = fallback;
  }
  std::vector<long long> emitted(out.begin(), out.end());
  resolved_[key] = emitted;
  resolved_[key].SetStyle(YAML::EmitterStyle::Flow);
  return out;
}

std::vector<std::string> Section::texts(const std::string& key,
                                        const std::vector<std::string>& fallback) const {
  YAML::Node v = value(key);
  std::vector<std::string> out = v ? read_list<std::string>(*this, v, key, "strings") : fallback;
  resolved_[key] = out;
  resolved_[key].SetStyle(YAML::EmitterStyle::Flow);
  return out;
}

double Section::positive(const std::string& key, double fallback) const {
  const double v = number(key, fallback);
  if (!(v > 0)) fail(key, "must be > 0, got " + format_number(v));
  return v;
}

double Section::non_negative(const std::string& key, double fallback) const {
  const double v = number(key, fallback);
  if (!(v >= 0)) fail(key, "must be >= 0, got " + format_number(v));
  return v;
}

double Section::in_range(const std::string& key, double fallback, double lo, double hi) const {
  const double v = number(key, fallback);
  if (!(v >= lo && v <= hi)) {
    fail(key, "must be in [" + format_number(lo) + ", " + format_number(hi) + "], got " +
                  format_number(v));
  }
  return v;
}

std::int64_t Section::positive_int(const std::string& key, std::int64_t fallback) const {
  const std::int64_t v = integer(key, fallback);
  if (v < 1) fail(key, "must be >= 1, got " + std::to_string(v));
  return v;
}

std::int64_t Section::int_in_range(const std::string& key, std::int64_t fallback, std::int64_t lo,
                                   std::int64_t hi) const {
  const std::int64_t v = integer(key, fallback);
  if (v < lo || v > hi) {
    fail(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                  std::to_string(v));
  }
  return v;
}

Section Section::child(const std::string& key) const {
  YAML::Node v = value(key);
  if (v && !v.IsMap()) fail(key, "must be a map of keys, got " + scalar_text(v));
  YAML::Node resolved = resolved_[key];
  if (!resolved.IsMap()) resolved_[key] = YAML::Node(YAML::NodeType::Map);
  return Section(state_, v ? v : YAML::Node(YAML::NodeType::Map), resolved_[key], full(key));
}

std::vector<Section> Section::children(const std::string& key) const {
  YAML::Node v = value(key);
  std::vector<Section> out;
  if (!v) return out;
  if (!v.IsSequence()) fail(key, "must be a list of maps");
  resolved_[key] = YAML::Node(YAML::NodeType::Sequence);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string item_path = full(key) + "[" + std::to_string(i) + "]";
    if (!v[i].IsMap()) {
      throw ConfigError(where(key) + ": " + item_path + ": must be a map of keys");
    }
    state_->read.insert(item_path);
    YAML::Node item_resolved(YAML::NodeType::Map);
    resolved_[key].push_back(item_resolved);
    out.push_back(Section(state_, v[i], resolved_[key][i], item_path));
  }
  return out;
}

std::vector<std::string> Section::keys() const {
  std::vector<std::string> out;
  if (!node_.IsDefined() || !node_.IsMap()) return out;
  for (const auto& kv : node_)
    out.push_back(kv.first.as<std::string>());
  return out;
}

void Section::reject_unknown() const {
  if (!node_.IsDefined() || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    const std::string path = full(key);
    if (!state_->read.count(path)) fail(key, "unknown key");
    if (kv.second.IsMap()) {
      Section(state_, kv.second, YAML::Node(), path).reject_unknown();
    } else if (kv.second.IsSequence()) {
      for (std::size_t i = 0; i < kv.second.size(); ++i) {
        const std::string item = path + "[" + std::to_string(i) + "]";
        if (kv.second[i].IsMap() && state_->read.count(item)) {
          Section(state_, kv.second[i], YAML::Node(), item).reject_unknown();
        }
      }
    }
  }
}

}  // namespace wmfc
