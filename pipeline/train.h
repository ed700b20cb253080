// Training the detector's models from an experiment, each in its run folder e.train.out (DESIGN
// §6; resumable, see fit_in_run_folder): the native tokenizer (`wmfc tokenizer train`) and the
// world model of one class (`wmfc train`), with the reports that judge them.
#pragma once

#include <filesystem>

#include "pipeline/experiment.h"
#include "training/predictors.h"
#include "training/tokenizer_task.h"

namespace wmfc {

struct TokenizerQuality {
  std::string tokenizer_hash;  // content hash of the tokenizer assessed
  ReconstructionQuality quality;
};

// PSNR and SSIM of the tokenizer e.tokenizer.checkpoint on every 5th frame of the test split
// (about 2 frames a second of video). DataError naming the manifest when the split is empty.
TokenizerQuality tokenizer_quality(const Experiment& e);

struct TokenizerRun {
  FitResult fit;
  TokenizerQuality quality;  // of the exported tokenizer, also in e.train.out/quality.json
};

// Trains the native tokenizer (ConfigError for another tokenizer.backend) on the train split's
// frames (every train.frame_stride-th), validates on the val split, and exports the best epoch
// frozen to tokenizer.checkpoint.
TokenizerRun train_tokenizer(const Experiment& e, ResumeMode resume, bool overwrite);

// Trains the world model of class train.class on the frozen tokenizer's latents of that class's
// train/val split (split_videos). The latent objective loads no frames.
FitResult train_world_model(const Experiment& e, ResumeMode resume, bool overwrite);

// The loss and latent error of the floor, persistence and the world model in `checkpoint` on the
// pairs of `split` of both classes: train and val as `wmfc train` splits them, calib as the
// manifest lists them (never test: settings are chosen without it). `with_loss` false: latent
// errors only, nothing decoded. A class without videos in the split is left out, with a warning.
PredictorReport predictor_report(const Experiment& e, const std::filesystem::path& checkpoint,
                                 Split split, bool with_loss);

}  // namespace wmfc
