// A checkpoint file (best.pt / last.pt of `wmfc train`, tokenizer.pt of `wmfc tokenizer train`)
// through every reader of one: the world model's weights as scoring loads them, a training run
// resuming from it, and the tokenizer checkpoint's header and weights. LibTorch's archive reader
// parses the bytes; its errors, and those of the trainer state's JSON, must come out as wmfc's
// typed errors. The seeds (fuzz/corpus/fuzz_checkpoint) are real checkpoints of a tiny world model
// (latent_channels 4, width 4, depth 1, residual) and a tiny native tokenizer (widths [4,4,4]).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/config.h"
#include "fuzz/fuzz_util.h"
#include "models/checkpoint.h"
#include "models/native_tokenizer.h"
#include "models/world_model.h"
#include "tests/pipeline/live_fixture.h"
#include "training/trainer.h"

namespace {

using namespace wmfc;

WorldModelOptions seed_architecture() {
  return WorldModelOptions().latent_channels(4).width(4).depth(1).bottleneck_width(0).residual(
      true);
}

// The architecture signature the world-model seed was trained under (its tokenizer's hash).
std::string seed_signature() {
  return to_string(seed_architecture()) + "@tokenizer:8364afcbd211cb7b";
}

}  // namespace

WMFC_FUZZ_TARGET(fuzz_checkpoint) {
  fuzz::silence_logs();
  torch::set_num_threads(1);
  const auto file = fuzz::write_file(fuzz::scratch_dir() / "checkpoint.pt",
                                     std::string_view(reinterpret_cast<const char*>(data), size));
  // As `wmfc calibrate`, `eval`, `monitor` and `serve` load a world model.
  WMFC_FUZZ_EXPECTED_ERRORS({
    WorldModel model(seed_architecture());
    const std::string resolved = load_model_weights(file, *model, seed_signature());
    Config::parse(resolved, file.string()).root().child("train").text("class", "");
  });
  // As `wmfc train --resume` continues a run.
  WMFC_FUZZ_EXPECTED_ERRORS({
    test::OneStepTask task{WorldModel(seed_architecture())};  // two latent pairs
    Trainer trainer(
        TrainerOptions().epochs(1).batch_size(2).train_workers(1).val_workers(1).architecture(
            seed_signature()));
    trainer.fit(task, file);
  });
  // As every command loads the frozen tokenizer.
  WMFC_FUZZ_EXPECTED_ERRORS({
    const TokenizerCheckpointInfo info = read_tokenizer_checkpoint_info(file);
    load_native_autoencoder(file, info.architecture);
  });
  return 0;
}
