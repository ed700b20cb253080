// WorldModelTask (training/world_model_task.h): the latent-only warm-up and the predictor report
// (training/predictors.h), on tiny seeded videos whose frames are exactly the fake tokenizer's
// decodings of their latents.
#include "training/world_model_task.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numeric>

#include "core/errors.h"
#include "tests/core/test_util.h"
#include "tests/losses/fake_tokenizer.h"
#include "training/callbacks.h"
#include "training/predictors.h"
#include "training/trainer.h"

namespace {

using wmfc::Phase;
using wmfc::Predictor;
using wmfc::test::error_of;

// T frames of a drifting latent field in [-0.9, 0.9]; frames = D(z) as bytes, so the floor
// prediction ẑ = z_{t+1} reconstructs x_{t+1} up to 8-bit rounding.
wmfc::VideoSample drifting_video(const std::string& id, std::int64_t frames, double speed,
                                 wmfc::Tokenizer& tokenizer) {
  const torch::Tensor base = torch::rand({4, 2, 4}) * 0.8 - 0.4;
  const torch::Tensor drift = speed * (torch::rand({4, 2, 4}) - 0.5);
  std::vector<torch::Tensor> latents;
  for (std::int64_t t = 0; t < frames; ++t)
    latents.push_back((base + drift * static_cast<double>(t)).clamp(-0.9, 0.9));
  wmfc::VideoSample v;
  v.id = id;
  v.latents = torch::stack(latents);
  const torch::Tensor images = tokenizer.decode(v.latents);
  v.frames = ((images + 1.0) * 127.5).round().clamp(0, 255).to(torch::kUInt8);
  return v;
}

struct Fixture {
  std::shared_ptr<wmfc::testing::FakeTokenizer> tokenizer =
      std::make_shared<wmfc::testing::FakeTokenizer>();
  wmfc::PairDataset train{2};
  wmfc::PairDataset val{2};
  Fixture() {
    torch::manual_seed(4);
    train.add(drifting_video("a", 6, 0.1, *tokenizer));
    train.add(drifting_video("b", 5, 0.2, *tokenizer));
    val.add(drifting_video("c", 4, 0.1, *tokenizer));
  }
  wmfc::WorldModel model(bool residual = false, bool class_head = false) const {
    torch::manual_seed(2);
    return wmfc::WorldModel(wmfc::WorldModelOptions()
                                .latent_channels(4)
                                .width(8)
                                .depth(1)
                                .bottleneck_width(8)
                                .history(2)
                                .residual(residual)
                                .class_head(class_head));
  }
  wmfc::CompositeLoss loss() const { return wmfc::CompositeLoss(wmfc::LossOptions(), tokenizer); }
};

std::vector<std::int64_t> first(std::int64_t n) {
  std::vector<std::int64_t> i(static_cast<std::size_t>(n));
  std::iota(i.begin(), i.end(), 0);
  return i;
}

}  // namespace

TEST(WorldModelTask, WarmUpEpochsTrainOnTheLatentTermAloneAndValidateOnTheWholeLoss) {
  Fixture f;
  wmfc::WorldModel model = f.model();
  wmfc::CompositeLoss loss = f.loss();
  wmfc::WorldModelTask task(model, f.tokenizer, loss, f.train, f.val, "success",
                            wmfc::WorldModelTaskOptions().latent_warmup_epochs(2));
  task.set_epoch(1);
  ASSERT_TRUE(task.warming_up());
  const wmfc::Batch warm = task.load(Phase::kTrain, first(3));
  EXPECT_EQ(warm.tensors.count("x_next"), 0u);  // nothing is decoded, so no frames are loaded
  const wmfc::StepLoss latent_only = task.loss(warm, Phase::kTrain);
  const double expected =
      torch::mse_loss(model(warm.at("z_t")).next_latent, warm.at("z_next")).item<double>();
  EXPECT_NEAR(latent_only.total.item<double>(), expected, 1e-7);
  EXPECT_EQ(latent_only.terms.size(), 1u);
  EXPECT_EQ(latent_only.terms.count("latent"), 1u);

  // Validation during the warm-up is the composite loss, the quantity val_loss is after it.
  const wmfc::Batch val = task.load(Phase::kVal, first(2));
  const wmfc::StepLoss composite = task.loss(val, Phase::kVal);
  EXPECT_EQ(composite.terms.count("rec"), 1u);
  EXPECT_NEAR(composite.total.item<double>(),
              wmfc::predicted_latent_loss(model(val.at("z_t")).next_latent, *f.tokenizer, loss, val,
                                          wmfc::Reduction::kMean)
                  .total.item<double>(),
              1e-6);

  task.set_epoch(2);
  EXPECT_FALSE(task.warming_up());
  const wmfc::Batch full = task.load(Phase::kTrain, first(3));
  EXPECT_EQ(full.tensors.count("x_next"), 1u);
  EXPECT_EQ(task.loss(full, Phase::kTrain).terms.count("rec"), 1u);
}

TEST(WorldModelTask, TrainerLogsTheWarmUpEpochsAsLatentOnly) {
  Fixture f;
  wmfc::test::TempDir dir;
  wmfc::WorldModelTask task(f.model(), f.tokenizer, f.loss(), f.train, f.val, "success",
                            wmfc::WorldModelTaskOptions().latent_warmup_epochs(2));
  wmfc::Trainer trainer(
      wmfc::TrainerOptions().epochs(3).batch_size(4).train_workers(1).seed(1).architecture("t"));
  auto logger = std::make_shared<wmfc::MetricsLogger>(dir.path);
  trainer.add_callback(logger);
  trainer.fit(task);
  const auto& rows = logger->rows();
  ASSERT_EQ(rows.size(), 3u);
  for (int e : {0, 1}) {
    EXPECT_TRUE(rows[e].contains("train_latent"));
    EXPECT_FALSE(rows[e].contains("train_rec"));
    EXPECT_TRUE(rows[e].contains("val_rec"));
  }
  EXPECT_TRUE(rows[2].contains("train_rec"));
}

TEST(WorldModelTask, ContrastAddsTheHingeOnTheOtherClassesPairs) {
  Fixture f;
  wmfc::PairDataset others{2};
  others.add(drifting_video("o", 7, 0.3, *f.tokenizer));
  // The untrained residual model predicts persistence, so on every pair its error equals
  // persistence's and the hinge max(0, 3·p − p) is 2·p.
  wmfc::WorldModel model = f.model(/*residual=*/true);
  wmfc::WorldModelTask task(model, f.tokenizer, f.loss(), f.train, f.val, "success",
                            wmfc::WorldModelTaskOptions()
                                .objective(wmfc::WorldModelObjective::kLatent)
                                .contrast_weight(0.5)
                                .contrast_factor(3.0));
  wmfc::PairDataset val_others{2};
  val_others.add(drifting_video("w", 4, 0.3, *f.tokenizer));
  task.set_contrast_pairs(others, val_others);
  task.set_epoch(4);
  const wmfc::Batch batch = task.load(Phase::kTrain, {2, 0, 5});
  ASSERT_EQ(batch.at("contrast_z_t").sizes(), batch.at("z_t").sizes());
  const torch::Tensor z_t = batch.at("contrast_z_t").select(1, 1);  // the newest latent
  const double persistence = torch::mse_loss(z_t, batch.at("contrast_z_next")).item<double>();
  const wmfc::StepLoss step = task.loss(batch, Phase::kTrain);
  ASSERT_EQ(step.terms.count("contrast"), 1u);
  EXPECT_NEAR(step.terms.at("contrast").item<double>(), 2.0 * persistence, 1e-7);
  EXPECT_NEAR(step.total.item<double>(),
              step.terms.at("latent").item<double>() + 0.5 * 2.0 * persistence, 1e-7);
  // The same epoch and batch draw the same pairs of the other class (a resumed epoch repeats
  // them); another epoch draws others.
  EXPECT_TRUE(torch::equal(task.load(Phase::kTrain, {2, 0, 5}).at("contrast_z_next"),
                           batch.at("contrast_z_next")));
  task.set_epoch(5);
  EXPECT_FALSE(torch::equal(task.load(Phase::kTrain, {2, 0, 5}).at("contrast_z_next"),
                            batch.at("contrast_z_next")));
  // Validation holds the term too, on the other class's val pairs, drawn alike every epoch.
  const wmfc::Batch val = task.load(Phase::kVal, first(2));
  EXPECT_EQ(task.loss(val, Phase::kVal).terms.count("contrast"), 1u);
  task.set_epoch(6);
  EXPECT_TRUE(torch::equal(task.load(Phase::kVal, first(2)).at("contrast_z_next"),
                           val.at("contrast_z_next")));
  EXPECT_FALSE(torch::equal(val.at("contrast_z_next")[0], batch.at("contrast_z_next")[0]));
}

TEST(WorldModelTask, ContrastNeedsTheLatentObjectiveAndPairsOfTheOtherClass) {
  Fixture f;
  const auto options = wmfc::WorldModelTaskOptions().contrast_weight(1.0);
  EXPECT_EQ(error_of([&] {
              wmfc::WorldModelTask(f.model(), f.tokenizer, f.loss(), f.train, f.val, "success",
                                   options);
            }),
            "train.contrast: the contrast term needs train.objective: latent");
  wmfc::WorldModelTask task(
      f.model(), f.tokenizer, f.loss(), f.train, f.val, "success",
      wmfc::WorldModelTaskOptions(options).objective(wmfc::WorldModelObjective::kLatent));
  EXPECT_EQ(error_of([&] { task.set_contrast_pairs(f.train, wmfc::PairDataset(2)); }),
            "train.contrast: no val pairs of the other class to contrast success with");
  wmfc::PairDataset single{1};
  single.add(drifting_video("s", 3, 0.1, *f.tokenizer));
  EXPECT_EQ(error_of([&] { task.set_contrast_pairs(f.train, single); }),
            "train.contrast: the other class's pairs have a history of 1 latents, the model's 2");
  EXPECT_EQ(error_of([&] { task.load(Phase::kTrain, first(2)); }),
            "world model task: no pairs of the other class (set_contrast_pairs)");
}

TEST(WorldModelTask, ClassHeadAddsTheCrossEntropyOfOwnAgainstOtherPairs) {
  Fixture f;
  wmfc::PairDataset others{2};
  others.add(drifting_video("o", 7, 0.3, *f.tokenizer));
  wmfc::PairDataset val_others{2};
  val_others.add(drifting_video("w", 4, 0.3, *f.tokenizer));
  for (const auto objective :
       {wmfc::WorldModelObjective::kComposite, wmfc::WorldModelObjective::kLatent}) {
    wmfc::WorldModel model = f.model(/*residual=*/false, /*class_head=*/true);
    wmfc::CompositeLoss loss = f.loss();
    wmfc::WorldModelTask task(model, f.tokenizer, loss, f.train, f.val, "success",
                              wmfc::WorldModelTaskOptions().objective(objective).head_weight(0.25));
    task.set_contrast_pairs(others, val_others);
    const wmfc::Batch batch = task.load(Phase::kTrain, {1, 3, 0});
    const wmfc::StepLoss step = task.loss(batch, Phase::kTrain);
    // Independently: −log σ(own logit) and −log(1 − σ(other logit)), each a batch mean.
    const torch::Tensor own = model(batch.at("z_t")).class_logit;
    const torch::Tensor other = model(batch.at("contrast_z_t")).class_logit;
    const double expected = 0.5 * (-torch::log(torch::sigmoid(own)).mean().item<double>() -
                                   torch::log(1 - torch::sigmoid(other)).mean().item<double>());
    ASSERT_EQ(step.terms.count("class_head"), 1u);
    EXPECT_NEAR(step.terms.at("class_head").item<double>(), expected, 1e-6);
    // The prediction terms are those of the model's own pairs alone.
    const double prediction =
        objective == wmfc::WorldModelObjective::kLatent
            ? torch::mse_loss(model(batch.at("z_t")).next_latent, batch.at("z_next")).item<double>()
            : wmfc::predicted_latent_loss(model(batch.at("z_t")).next_latent, *f.tokenizer, loss,
                                          batch, wmfc::Reduction::kMean)
                  .total.item<double>();
    EXPECT_NEAR(step.total.item<double>(), prediction + 0.25 * expected, 1e-5);
    EXPECT_EQ(task.loss(task.load(Phase::kVal, first(2)), Phase::kVal).terms.count("class_head"),
              1u);
  }
}

TEST(WorldModelTask, ClassHeadTrainingSeparatesTheClasses) {
  // Own pairs near +0.5, the other class's near −0.5: a few hundred steps of the task's own loss
  // make the head tell them apart on pairs it has not seen.
  Fixture f;
  const auto video = [&](const std::string& id, double level) {
    wmfc::VideoSample v = drifting_video(id, 6, 0.05, *f.tokenizer);
    v.latents = (v.latents * 0.2 + level).clamp(-0.9, 0.9);
    v.frames =
        ((f.tokenizer->decode(v.latents) + 1.0) * 127.5).round().clamp(0, 255).to(torch::kUInt8);
    return v;
  };
  wmfc::PairDataset own{2}, own_val{2}, other{2}, other_val{2};
  for (int i = 0; i < 3; ++i) {
    own.add(video("s" + std::to_string(i), 0.5));
    other.add(video("f" + std::to_string(i), -0.5));
  }
  own_val.add(video("sv", 0.5));
  other_val.add(video("fv", -0.5));
  wmfc::WorldModel model = f.model(/*residual=*/true, /*class_head=*/true);
  wmfc::WorldModelTask task(
      model, f.tokenizer, f.loss(), own, own_val, "success",
      wmfc::WorldModelTaskOptions().objective(wmfc::WorldModelObjective::kLatent).head_weight(1.0));
  task.set_contrast_pairs(other, other_val);
  torch::optim::Adam optimiser(model->parameters(), torch::optim::AdamOptions(1e-2));
  for (int step = 0; step < 200; ++step) {
    task.set_epoch(step);
    const wmfc::StepLoss loss =
        task.loss(task.load(Phase::kTrain, first(own.size())), Phase::kTrain);
    optimiser.zero_grad();
    loss.total.backward();
    optimiser.step();
  }
  torch::NoGradGuard no_grad;
  const wmfc::Batch val = task.load(Phase::kVal, first(own_val.size()));
  EXPECT_GT(torch::sigmoid(model(val.at("z_t")).class_logit).min().item<double>(), 0.9);
  EXPECT_LT(torch::sigmoid(model(val.at("contrast_z_t")).class_logit).max().item<double>(), 0.1);
}

TEST(WorldModelTask, ClassHeadNeedsAHeadAndPairsOfTheOtherClass) {
  Fixture f;
  EXPECT_EQ(error_of([&] {
              wmfc::WorldModelTask(f.model(), f.tokenizer, f.loss(), f.train, f.val, "success",
                                   wmfc::WorldModelTaskOptions().head_weight(1.0));
            }),
            "train.head_weight: the class head's term needs a world model with "
            "world_model.class_head: true");
  EXPECT_EQ(error_of([&] {
              wmfc::WorldModelTask(f.model(false, true), f.tokenizer, f.loss(), f.train, f.val,
                                   "success");
            }),
            "world_model.class_head: the head would stay untrained; set train.head_weight > 0");
  wmfc::WorldModelTask task(f.model(false, true), f.tokenizer, f.loss(), f.train, f.val, "failure",
                            wmfc::WorldModelTaskOptions().head_weight(1.0));
  EXPECT_EQ(error_of([&] { task.set_contrast_pairs(wmfc::PairDataset(2), f.val); }),
            "train.head_weight: no train pairs of the other class to contrast failure with");
  EXPECT_EQ(error_of([&] { task.load(Phase::kTrain, first(2)); }),
            "world model task: no pairs of the other class (set_contrast_pairs)");
}

TEST(Predictors, FloorPersistenceAndModelOnKnownPairs) {
  Fixture f;
  wmfc::WorldModel persistence_model = f.model(/*residual=*/true);  // untrained: ẑ = z_t
  wmfc::CompositeLoss loss = f.loss();
  const wmfc::PredictorRow row =
      wmfc::evaluate_predictors(persistence_model, *f.tokenizer, loss, f.train, "success", 3);
  EXPECT_EQ(row.videos, 2);
  EXPECT_EQ(row.pairs, 5 + 4);

  // Independently: the persistence error of every pair, and its mean.
  const wmfc::Batch all = f.train.collate(first(9));
  const torch::Tensor z_t = all.at("z_t").select(1, 1);
  const double persistence = (z_t - all.at("z_next")).pow(2).mean().item<double>();
  EXPECT_NEAR(row.of(Predictor::kPersistence).latent, persistence, 1e-7);
  EXPECT_EQ(row.of(Predictor::kFloor).latent, 0.0);
  // The frames are the decodings of the latents: the floor leaves only 8-bit rounding.
  EXPECT_LT(row.of(Predictor::kFloor).rec, 1e-3);
  EXPECT_GT(row.of(Predictor::kPersistence).rec, 10 * row.of(Predictor::kFloor).rec);
  EXPECT_LT(row.of(Predictor::kFloor).loss, row.of(Predictor::kPersistence).loss);
  // The untrained residual model is persistence, to the last bit.
  EXPECT_EQ(row.of(Predictor::kModel).latent, row.of(Predictor::kPersistence).latent);
  EXPECT_EQ(row.of(Predictor::kModel).loss, row.of(Predictor::kPersistence).loss);
  EXPECT_DOUBLE_EQ(row.latent_ratio(), 1.0);

  wmfc::PredictorReport report;
  report.model = "success";
  report.split = "val";
  report.rows = {row};
  const auto j = report.to_json();
  EXPECT_EQ(j.at("kind"), "wmfc-predictors");
  EXPECT_EQ(j.at("format_version"), wmfc::kPredictorReportVersion);
  EXPECT_EQ(j.at("rows").at(0).at("data"), "success");
  EXPECT_DOUBLE_EQ(j.at("rows").at(0).at("persistence").at("latent").get<double>(),
                   row.of(Predictor::kPersistence).latent);
  EXPECT_NE(report.markdown().find("| success (2 videos, 9 pairs) | persistence |"),
            std::string::npos)
      << report.markdown();

  // Latent only: the same latent errors, nothing decoded, the loss terms null in JSON.
  const wmfc::PredictorRow latent = wmfc::evaluate_predictors(persistence_model, *f.tokenizer, loss,
                                                              f.train, "success", 4, false);
  EXPECT_NEAR(latent.of(Predictor::kPersistence).latent, row.of(Predictor::kPersistence).latent,
              1e-9);
  EXPECT_TRUE(std::isnan(latent.of(Predictor::kModel).loss));
  report.rows = {latent};
  EXPECT_TRUE(report.to_json().at("rows").at(0).at("model").at("loss").is_null());
  EXPECT_NE(report.markdown().find("| model | – | – |"), std::string::npos) << report.markdown();

  EXPECT_EQ(error_of([&] {
              wmfc::evaluate_predictors(persistence_model, *f.tokenizer, loss, wmfc::PairDataset(2),
                                        "failure", 3);
            }),
            "predictor report: no failure pairs");
}
