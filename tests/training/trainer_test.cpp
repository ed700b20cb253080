#include "training/trainer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/interrupt.h"
#include "models/checkpoint.h"
#include "tests/core/test_util.h"
#include "tests/training/regression_task.h"
#include "training/callbacks.h"

namespace fs = std::filesystem;
using wmfc::test::add_callbacks;
using wmfc::test::error_of;
using wmfc::test::flat_weights;
using wmfc::test::options;
using wmfc::test::RegressionTask;
using wmfc::test::StopAfter;
using wmfc::test::TempDir;

namespace {

// Records the gradient after clipping (grads survive optimizer.step()).
class GradProbe : public wmfc::Callback {
 public:
  std::string name() const override { return "grad_probe"; }
  void on_batch_end(wmfc::Trainer& trainer, const std::map<std::string, double>&) override {
    double squared = 0;
    for (const auto& p : trainer.task().module().parameters()) {
      squared += p.grad().pow(2).sum().item<double>();
      max_abs = std::max(max_abs, p.grad().abs().max().item<double>());
    }
    max_norm = std::max(max_norm, std::sqrt(squared));
  }
  double max_norm = 0;
  double max_abs = 0;
};

}  // namespace

TEST(Trainer, SeededRunLossFalls) {
  TempDir dir;
  RegressionTask task;
  wmfc::Trainer trainer(options(8).lr(0.1));
  auto run = add_callbacks(trainer, dir.path);
  trainer.fit(task);
  const auto& rows = run.logger->rows();
  ASSERT_EQ(rows.size(), 8u);
  EXPECT_LT(rows.back()["val_loss"].get<double>(), 0.1 * rows.front()["val_loss"].get<double>());
  for (const char* key : {"train_loss", "train_mse", "train_mae", "val_loss", "val_mse", "lr",
                          "grad_norm", "pairs_per_s", "epoch_time_s"}) {
    EXPECT_TRUE(rows.back().contains(key)) << key;
  }
  EXPECT_TRUE(fs::exists(dir.path / "metrics.csv"));
  EXPECT_TRUE(fs::exists(dir.path / "metrics.jsonl"));
  EXPECT_TRUE(fs::exists(dir.path / "last.pt"));
  EXPECT_EQ(run.checkpoint->best_model_path(), dir.path / "best.pt");
}

TEST(Trainer, TwoPlusTwoEpochsWithResumeEqualsFour) {
  TempDir straight_dir, split_dir;
  RegressionTask straight;
  wmfc::Trainer full(options(4));
  auto full_run = add_callbacks(full, straight_dir.path);
  full.fit(straight);

  {
    RegressionTask first;
    wmfc::Trainer part(options(2));
    add_callbacks(part, split_dir.path);
    part.fit(first);
  }
  RegressionTask resumed;
  wmfc::Trainer rest(options(4));
  auto rest_run = add_callbacks(rest, split_dir.path);
  rest.fit(resumed, split_dir.path / "last.pt");

  EXPECT_TRUE(torch::equal(flat_weights(straight.module()), flat_weights(resumed.module())));
  ASSERT_EQ(rest_run.logger->rows().size(), 4u);
  for (std::size_t e = 0; e < 4; ++e) {
    EXPECT_EQ(rest_run.logger->rows()[e]["val_loss"], full_run.logger->rows()[e]["val_loss"]) << e;
    EXPECT_EQ(rest_run.logger->rows()[e]["train_loss"], full_run.logger->rows()[e]["train_loss"])
        << e;
  }
  EXPECT_EQ(rest_run.checkpoint->best_model_score(), full_run.checkpoint->best_model_score());
}

TEST(Trainer, InterruptMidEpochSavesAndResumesExactly) {
  TempDir straight_dir, split_dir;
  RegressionTask straight;
  wmfc::Trainer full(options(3));
  auto full_run = add_callbacks(full, straight_dir.path);
  full.fit(straight);

  {
    RegressionTask first;
    wmfc::Trainer part(options(3));
    add_callbacks(part, split_dir.path);
    part.add_callback(std::make_shared<StopAfter>(8));  // 6 batches per epoch: mid epoch 2
    wmfc::clear_stop_signal();
    EXPECT_EQ(error_of([&] { part.fit(first); }),
              "interrupted at epoch 2 step 2; resume with --resume");
    wmfc::clear_stop_signal();
  }
  RegressionTask resumed;
  wmfc::Trainer rest(options(3));
  auto rest_run = add_callbacks(rest, split_dir.path);
  rest.fit(resumed, split_dir.path / "last.pt");
  EXPECT_TRUE(torch::equal(flat_weights(straight.module()), flat_weights(resumed.module())));
  ASSERT_EQ(rest_run.logger->rows().size(), 3u);
  EXPECT_EQ(rest_run.logger->rows()[1]["train_loss"], full_run.logger->rows()[1]["train_loss"]);
}

TEST(Trainer, EarlyStoppingFiresOnPlateauAfterPatience) {
  TempDir dir;
  RegressionTask task;
  wmfc::Trainer trainer(options(50).lr(0.0));  // lr 0: the validation loss never moves
  auto run = add_callbacks(trainer, dir.path, /*patience=*/3);
  trainer.fit(task);
  EXPECT_EQ(trainer.epoch(), 4);  // epoch 1 sets the best, 2..4 fail to improve
  EXPECT_EQ(run.early->stopped_epoch(), 4);
  EXPECT_EQ(run.early->wait_count(), 3);
  EXPECT_TRUE(trainer.stop_requested());
}

TEST(Trainer, EarlyStoppingStartsAfterTheWarmUpEpochs) {
  TempDir dir;
  RegressionTask task;
  wmfc::Trainer trainer(options(50).lr(0.0));
  auto early = std::make_shared<wmfc::EarlyStopping>("val_loss", 3, 1e-5, "min", 5);
  trainer.add_callback(early);
  trainer.fit(task);
  // Epochs 1..5 are not monitored; 6 sets the best, 7..9 fail to improve.
  EXPECT_EQ(trainer.epoch(), 9);
  EXPECT_EQ(early->stopped_epoch(), 9);
  // The task heard of every epoch before its batches were loaded.
  EXPECT_EQ(task.epochs_started, (std::vector<std::int64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST(Trainer, BestCheckpointTracksMinimumValidationLoss) {
  TempDir dir;
  RegressionTask task;
  wmfc::Trainer trainer(options(6).lr(0.3));  // a large step makes the loss bounce
  auto run = add_callbacks(trainer, dir.path);
  trainer.fit(task);
  double best = 1e300;
  for (const auto& row : run.logger->rows())
    best = std::min(best, row["val_loss"].get<double>());
  EXPECT_EQ(run.checkpoint->best_model_score(), best);

  // Loading best.pt into a fresh model reproduces that validation loss.
  RegressionTask reloaded;
  wmfc::load_model_weights(dir.path / "best.pt", reloaded.module(), "linear4");
  torch::NoGradGuard no_grad;
  std::vector<std::int64_t> all(32);
  std::iota(all.begin(), all.end(), 0);
  const auto val = reloaded.load(wmfc::Phase::kVal, all);
  EXPECT_NEAR(reloaded.loss(val, wmfc::Phase::kVal).total.item<double>(), best, 1e-6);
}

TEST(Trainer, GradientClippingBoundsTheNorm) {
  TempDir dir;
  RegressionTask task;
  task.scale_ = 1000.0;  // huge gradients
  wmfc::Trainer trainer(options(1).clip_value(1.0));
  auto probe = std::make_shared<GradProbe>();
  trainer.add_callback(probe);
  trainer.fit(task);
  EXPECT_LE(probe->max_norm, 1.0 + 1e-5);

  RegressionTask by_value;
  by_value.scale_ = 1000.0;
  wmfc::Trainer value_trainer(options(1).clip_mode(wmfc::ClipMode::kValue).clip_value(0.25));
  auto value_probe = std::make_shared<GradProbe>();
  value_trainer.add_callback(value_probe);
  value_trainer.fit(by_value);
  EXPECT_LE(value_probe->max_abs, 0.25 + 1e-7);
  EXPECT_GT(value_probe->max_abs, 0.2);
}

TEST(Trainer, NanLossStopsWithMessageAndKeepsBest) {
  TempDir dir;
  RegressionTask task;
  task.poison_at_step_ = 9;  // second epoch (6 train steps + 2 val steps per epoch)
  wmfc::Trainer trainer(options(4));
  add_callbacks(trainer, dir.path);
  EXPECT_EQ(error_of([&] { trainer.fit(task); }),
            "non-finite loss at epoch 2 step 1 (global step 7): term 'mse' is NaN or Inf; best.pt "
            "is left as it was");
  ASSERT_TRUE(fs::exists(dir.path / "best.pt"));
  // best.pt is the epoch-1 checkpoint, still loadable.
  RegressionTask again;
  wmfc::Trainer reload(options(1));
  EXPECT_NO_THROW(reload.fit(again, dir.path / "best.pt"));
}

TEST(Trainer, CheckpointRoundTripRestoresCallbackState) {
  TempDir dir;
  RegressionTask task;
  wmfc::Trainer trainer(options(3).lr(0.0));
  auto run = add_callbacks(trainer, dir.path, 15);
  trainer.fit(task);

  RegressionTask again;
  wmfc::Trainer reload(options(3).lr(0.0));
  auto back = add_callbacks(reload, dir.path / "copy", 15);
  reload.fit(again, dir.path / "last.pt");  // nothing left to train
  EXPECT_EQ(reload.epoch(), 3);
  EXPECT_EQ(back.early->wait_count(), run.early->wait_count());
  EXPECT_EQ(back.early->best_score(), run.early->best_score());
  EXPECT_EQ(back.logger->rows(), run.logger->rows());
  EXPECT_EQ(back.checkpoint->best_model_score(), run.checkpoint->best_model_score());
  EXPECT_TRUE(torch::equal(flat_weights(task.module()), flat_weights(again.module())));
}

TEST(Trainer, RefusesCheckpointOfAnotherArchitectureOrNewerFormat) {
  TempDir dir;
  RegressionTask task;
  wmfc::Trainer trainer(options(1));
  add_callbacks(trainer, dir.path);
  trainer.fit(task);

  RegressionTask other;
  wmfc::Trainer mismatched(options(2).architecture("conv9"));
  EXPECT_EQ(
      error_of([&] { mismatched.fit(other, dir.path / "last.pt"); }),
      (dir.path / "last.pt").string() +
          ": checkpoint is of another architecture: it holds linear4, the config asks for conv9");

  const auto junk = dir.write("junk.pt", "not a checkpoint");
  wmfc::Trainer reader(options(2));
  EXPECT_EQ(error_of([&] { reader.fit(other, junk); }),
            junk.string() + ": cannot read checkpoint: not a zip archive (too short, or cut off)");
}

// A checkpoint of the right kind and architecture whose content is damaged: `format_version` a
// list instead of one number, or the trainer state missing its keys.
fs::path damaged_checkpoint(const TempDir& dir, const std::string& name, torch::Tensor version,
                            const std::string& trainer_state) {
  RegressionTask task;
  torch::serialize::OutputArchive archive;
  archive.write("format_version", version);
  archive.write("kind", c10::IValue(std::string("wmfc-training-checkpoint")));
  archive.write("architecture", c10::IValue(std::string("linear4")));
  archive.write("resolved_config", c10::IValue(std::string("")));
  torch::serialize::OutputArchive model;
  for (const auto& p : task.module().named_parameters())
    model.write(p.key(), p.value());
  archive.write("model", model);
  torch::optim::AdamW adamw(task.module().parameters());
  torch::serialize::OutputArchive optimizer;
  adamw.save(optimizer);
  archive.write("optimizer", optimizer);
  archive.write("trainer_state", c10::IValue(trainer_state));
  const fs::path file = dir.path / name;
  archive.save_to(file.string());
  return file;
}

TEST(Trainer, DamagedCheckpointContentIsADataErrorNamingTheFile) {
  TempDir dir;
  const fs::path list_version = damaged_checkpoint(dir, "version.pt", torch::tensor({1, 1}), "{}");
  const fs::path no_state = damaged_checkpoint(
      dir, "state.pt", torch::tensor(static_cast<std::int64_t>(1)), "{\"epoch\": 1}");
  const fs::path negative = damaged_checkpoint(
      dir, "negative.pt", torch::tensor(static_cast<std::int64_t>(1)),
      R"({"epoch": -5, "step_in_epoch": 0, "global_step": 0, "stop_requested": false,
          "stop_reason": "", "sums": {}, "samples": 0, "grad_norm_sum": 0, "elapsed_s": 0})");
  RegressionTask task;
  torch::nn::Linear probe(4, 1);
  const std::string version_error =
      error_of([&] { wmfc::load_model_weights(list_version, *probe, "linear4"); });
  EXPECT_EQ(version_error.rfind(list_version.string() + ": cannot read checkpoint: ", 0), 0u)
      << version_error;
  wmfc::Trainer trainer(options(2));
  const std::string state_error = error_of([&] { trainer.fit(task, no_state); });
  EXPECT_EQ(state_error.rfind(no_state.string() + ": checkpoint state is damaged: ", 0), 0u)
      << state_error;
  wmfc::Trainer again(options(2));
  EXPECT_EQ(error_of([&] { again.fit(task, negative); }),
            negative.string() + ": checkpoint state is damaged: negative epoch or step");
}

TEST(Trainer, EmptyTrainingSetIsDataError) {
  RegressionTask task(0, 4);
  wmfc::Trainer trainer(options(1));
  EXPECT_EQ(error_of([&] { trainer.fit(task); }), "training set is empty: regression");
}

TEST(Trainer, LearningRateFollowsTheStepAndCosineSchedules) {
  const auto lrs = [](wmfc::TrainerOptions o) {
    TempDir dir;
    RegressionTask task;
    wmfc::Trainer trainer(o);
    auto run = add_callbacks(trainer, dir.path);
    trainer.fit(task);
    std::vector<double> out;
    for (const auto& row : run.logger->rows())
      out.push_back(row["lr"].get<double>());
    return out;
  };
  const std::vector<double> step =
      lrs(options(5).lr(0.1).schedule(wmfc::LrSchedule::kStep).step_size(2).gamma(0.5));
  ASSERT_EQ(step.size(), 5u);
  const double expected_step[] = {0.1, 0.1, 0.05, 0.05, 0.025};
  for (std::size_t e = 0; e < 5; ++e)
    EXPECT_NEAR(step[e], expected_step[e], 1e-12) << e;
  // lr_e = min_lr + (lr − min_lr)(1 + cos(π e / E)) / 2 with E = 4.
  const std::vector<double> cosine =
      lrs(options(4).lr(0.1).schedule(wmfc::LrSchedule::kCosine).min_lr(0.01));
  ASSERT_EQ(cosine.size(), 4u);
  const double expected_cosine[] = {0.1, 0.0868198, 0.055, 0.0231802};
  for (std::size_t e = 0; e < 4; ++e)
    EXPECT_NEAR(cosine[e], expected_cosine[e], 1e-6) << e;
}
