// The training checkpoint format (best.pt, last.pt; DESIGN §6): the trainer writes it
// (training/trainer.h), and everything that scores with trained weights opens it here, without
// depending on the training loop.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>

#include "models/tokenizer.h"
#include "models/world_model.h"

namespace wmfc {

constexpr int kCheckpointFormatVersion = 1;
constexpr const char* kTrainingCheckpointKind = "wmfc-training-checkpoint";

void write_checkpoint_string(torch::serialize::OutputArchive& archive, const std::string& key,
                             const std::string& value);
// DataError "<file>: not a <what> (no '<key>')" when the key is absent or not a string.
std::string read_checkpoint_string(torch::serialize::InputArchive& archive, const std::string& key,
                                   const std::filesystem::path& file,
                                   const std::string& what = "wmfc checkpoint");

// Opens checkpoint `path` (zip records checked, models/archive.h) and checks its format version,
// its kind and that it holds `architecture`; DataError naming the file otherwise.
torch::serialize::InputArchive open_checkpoint(const std::filesystem::path& path,
                                               const std::string& architecture);

// Copies the archive's "model" parameters (each present, of the module's shape) and buffers into
// `module`.
void read_checkpoint_weights(torch::serialize::InputArchive& archive,
                             const std::filesystem::path& path, torch::nn::Module& module);

// Runs `read` on checkpoint `path`: what LibTorch's archive reader (c10::Error) and the JSON parser
// of the trainer state throw on a damaged file becomes a DataError naming the file; wmfc's own
// errors pass unchanged.
void reading_checkpoint(const std::filesystem::path& path, const std::function<void()>& read);

// Reads the model weights of a training checkpoint into `module`, e.g. to score with a trained
// world model. Refuses another architecture, a newer format or a corrupt file with a DataError
// naming the file. Returns the checkpoint's resolved configuration.
std::string load_model_weights(const std::filesystem::path& path, torch::nn::Module& module,
                               const std::string& architecture);

// Architecture signature stored in world-model checkpoints: a checkpoint trained with another
// architecture (models/world_model.h to_string) or against another tokenizer is refused.
std::string world_model_architecture(const WorldModelOptions& options, const Tokenizer& tokenizer);

}  // namespace wmfc
