#include "models/checkpoint.h"

#include <nlohmann/json.hpp>

#include "core/artifacts.h"
#include "core/errors.h"
#include "models/archive.h"

namespace wmfc {
namespace fs = std::filesystem;

void write_checkpoint_string(torch::serialize::OutputArchive& archive, const std::string& key,
                             const std::string& value) {
  archive.write(key, c10::IValue(value));
}

std::string read_checkpoint_string(torch::serialize::InputArchive& archive, const std::string& key,
                                   const fs::path& file, const std::string& what) {
  c10::IValue value;
  if (!archive.try_read(key, value) || !value.isString()) {
    throw DataError(file.string() + ": not a " + what + " (no '" + key + "')");
  }
  return value.toStringRef();
}

torch::serialize::InputArchive open_checkpoint(const fs::path& path,
                                               const std::string& architecture) {
  if (!fs::exists(path)) throw DataError(path.string() + ": checkpoint not found");
  torch::serialize::InputArchive archive;
  load_checked_archive(archive, path, "cannot read checkpoint");
  torch::Tensor version;
  if (!archive.try_read("format_version", version)) {
    throw DataError(path.string() + ": not a wmfc checkpoint (no format version)");
  }
  check_format_version(path, "checkpoint", static_cast<int>(version.item<std::int64_t>()),
                       kCheckpointFormatVersion);
  if (read_checkpoint_string(archive, "kind", path) != kTrainingCheckpointKind) {
    throw DataError(path.string() + ": not a training checkpoint");
  }
  const std::string found = read_checkpoint_string(archive, "architecture", path);
  if (found != architecture) {
    throw DataError(path.string() + ": checkpoint is of another architecture: it holds " + found +
                    ", the config asks for " + architecture);
  }
  return archive;
}

void read_checkpoint_weights(torch::serialize::InputArchive& archive, const fs::path& path,
                             torch::nn::Module& module) {
  torch::serialize::InputArchive model;
  archive.read("model", model);
  torch::NoGradGuard no_grad;
  for (auto& p : module.named_parameters()) {
    torch::Tensor value;
    if (!model.try_read(p.key(), value) || value.sizes() != p.value().sizes()) {
      throw DataError(path.string() + ": parameter '" + p.key() + "' missing or of another shape");
    }
    p.value().copy_(value);
  }
  for (auto& b : module.named_buffers()) {
    torch::Tensor value;
    if (model.try_read(b.key(), value, true)) b.value().copy_(value);
  }
}

void reading_checkpoint(const fs::path& path, const std::function<void()>& read) {
  try {
    read();
  } catch (const Error&) {
    throw;
  } catch (const c10::Error& e) {
    throw DataError(path.string() + ": cannot read checkpoint: " + e.what_without_backtrace());
  } catch (const nlohmann::json::exception& e) {
    throw DataError(path.string() + ": checkpoint state is damaged: " + e.what());
  } catch (const std::exception& e) {  // torch::jit::ErrorReport and the like
    throw DataError(path.string() + ": cannot read checkpoint: " + e.what());
  }
}

std::string load_model_weights(const fs::path& path, torch::nn::Module& module,
                               const std::string& architecture) {
  std::string resolved;
  reading_checkpoint(path, [&] {
    auto archive = open_checkpoint(path, architecture);
    read_checkpoint_weights(archive, path, module);
    resolved = read_checkpoint_string(archive, "resolved_config", path);
  });
  return resolved;
}

std::string world_model_architecture(const WorldModelOptions& o, const Tokenizer& tokenizer) {
  return to_string(o) + "@tokenizer:" + tokenizer.content_hash();
}

}  // namespace wmfc
