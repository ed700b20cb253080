#include "models/world_model.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>
#include <string>

#include "core/config.h"
#include "core/errors.h"
#include "tests/core/test_util.h"

using wmfc::WorldModel;
using wmfc::WorldModelOptions;
using wmfc::test::error_of;

namespace {

// Sequences of a known linear latent dynamic: constant velocity, z_{t+1} = 2·z_t − z_{t−1}, with
// a random velocity per sequence (the camera moves at its own speed in each video). Returns the
// history inputs [N,2,C,h,w] (z_{t−1}, z_t) and the targets z_{t+1} [N,C,h,w].
std::pair<torch::Tensor, torch::Tensor> constant_velocity(std::int64_t n, std::int64_t c) {
  const torch::Tensor z0 = torch::randn({n, c, 4, 6});
  const torch::Tensor v = 0.2 * torch::randn({n, c, 4, 6});
  return {torch::stack({z0, z0 + v}, 1), z0 + 2 * v};
}

double train_and_test(WorldModel model, std::int64_t history, int steps) {
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(3e-3));
  const auto input = [&](const torch::Tensor& h) { return history == 2 ? h : h.select(1, 1); };
  for (int step = 0; step < steps; ++step) {
    const auto [h, target] = constant_velocity(32, model->options.latent_channels());
    const torch::Tensor loss = torch::mse_loss(model(input(h)).next_latent, target);
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
  }
  torch::NoGradGuard no_grad;
  const auto [h, target] = constant_velocity(64, model->options.latent_channels());
  const double error = torch::mse_loss(model(input(h)).next_latent, target).item<double>();
  const double persistence = torch::mse_loss(h.select(1, 1), target).item<double>();
  return error / persistence;
}

}  // namespace

TEST(WorldModel, DefaultIsTheDirectFormWithABottleneck) {
  const WorldModelOptions o;
  EXPECT_FALSE(o.residual());
  EXPECT_GT(o.bottleneck_width(), 0);
  EXPECT_EQ(o.history(), 1);
  torch::manual_seed(0);
  WorldModel model(o);
  // The latent grids of 256x144 (16x9) and 512x288 (32x18), odd sizes included.
  for (const auto& [h, w] :
       {std::pair<std::int64_t, std::int64_t>{9, 16}, {18, 32}, {5, 3}, {1, 1}}) {
    const torch::Tensor z = torch::randn({2, 16, h, w});
    const auto out = model(z);
    EXPECT_EQ(out.next_latent.sizes(), z.sizes());
    EXPECT_TRUE(torch::allclose(out.delta, out.next_latent - z, 1e-5, 1e-6));
    // Direct: the untrained prediction is not persistence.
    EXPECT_GT((out.next_latent - z).abs().max().item<float>(), 0.01f);
  }
}

TEST(WorldModel, UntrainedResidualModelPredictsPersistence) {
  torch::manual_seed(0);
  for (std::int64_t bottleneck : {0, 32}) {
    WorldModel model(
        WorldModelOptions().width(16).depth(1).bottleneck_width(bottleneck).residual(true));
    const torch::Tensor z = torch::randn({4, 16, 9, 16});
    const auto out = model(z);
    EXPECT_EQ(out.next_latent.sizes(), z.sizes());
    EXPECT_TRUE(torch::equal(out.next_latent, z));
    EXPECT_EQ(out.delta.abs().max().item<float>(), 0.0f);
  }
}

TEST(WorldModel, FlatNetKeepsTheNamesAndSignatureOfFormat1) {
  // Run folders trained before the bottleneck (width 48, depth 2, residual) must still load.
  const WorldModelOptions old =
      WorldModelOptions().width(48).depth(2).bottleneck_width(0).residual(true);
  EXPECT_EQ(wmfc::to_string(old),
            "world_model{latent_channels=16,width=48,depth=2,history=1,residual=1}");
  WorldModel model(old);
  std::set<std::string> names;
  for (const auto& p : model->named_parameters())
    names.insert(p.key());
  EXPECT_EQ(names, (std::set<std::string>{
                       "conv_in.weight", "conv_in.bias", "blocks.0.conv1.weight",
                       "blocks.0.conv1.bias", "blocks.0.conv2.weight", "blocks.0.conv2.bias",
                       "blocks.1.conv1.weight", "blocks.1.conv1.bias", "blocks.1.conv2.weight",
                       "blocks.1.conv2.bias", "conv_out.weight", "conv_out.bias"}));
  EXPECT_EQ(wmfc::to_string(WorldModelOptions()),
            "world_model{latent_channels=16,width=64,depth=2,history=1,residual=0,"
            "bottleneck_width=128,bottleneck_depth=2}");
}

TEST(WorldModel, HistoryOfKLatentsOnChannels) {
  torch::manual_seed(0);
  WorldModel model(WorldModelOptions()
                       .latent_channels(8)
                       .width(16)
                       .depth(1)
                       .bottleneck_width(16)
                       .history(3)
                       .residual(true));
  EXPECT_EQ(model->conv_in->weight.size(1), 24);
  const torch::Tensor history = torch::randn({2, 3, 8, 4, 6});
  const auto out = model(history);
  EXPECT_EQ(out.next_latent.sizes(), (std::vector<std::int64_t>{2, 8, 4, 6}));
  // Residual around the newest latent z_t (the last of the history).
  EXPECT_TRUE(torch::equal(out.next_latent, history.select(1, 2)));
  EXPECT_EQ(error_of([&] {
              model(torch::randn({2, 8, 4, 6}));
            }),
            "world model: expected history [B,3,8,h,w], got [2, 8, 4, 6]");
  WorldModel single(WorldModelOptions().latent_channels(8).width(8).depth(0));
  EXPECT_EQ(error_of([&] {
              single(torch::randn({2, 4, 4, 6}));
            }),
            "world model: expected history [B,1,8,h,w] or [B,8,h,w], got [2, 4, 4, 6]");
}

TEST(WorldModel, HistoryWindowRepeatsTheFirstLatentBeforeTheVideo) {
  const torch::Tensor latents =
      torch::arange(5).to(torch::kFloat32).view({5, 1, 1, 1}).expand({5, 2, 3, 4}).contiguous();
  EXPECT_EQ(wmfc::history_window(latents, 3, 1).sizes(), (std::vector<std::int64_t>{2, 3, 4}));
  EXPECT_EQ(wmfc::history_window(latents, 3, 1)[0][0][0].item<float>(), 3.0f);
  const torch::Tensor late = wmfc::history_window(latents, 3, 3);
  ASSERT_EQ(late.sizes(), (std::vector<std::int64_t>{3, 2, 3, 4}));
  EXPECT_TRUE(
      torch::equal(late.select(1, 0).select(1, 0).select(1, 0), torch::tensor({1.f, 2.f, 3.f})));
  const torch::Tensor early = wmfc::history_window(latents, 1, 3);
  EXPECT_TRUE(torch::equal(early[0], latents[0]));
  EXPECT_TRUE(torch::equal(early[1], latents[0]));
  EXPECT_TRUE(torch::equal(early[2], latents[1]));
  EXPECT_TRUE(torch::equal(wmfc::newest_latent(early.unsqueeze(0))[0], latents[1]));
  EXPECT_EQ(error_of([&] { wmfc::history_window(latents, 5, 2); }),
            "history window: need latents [T,C,h,w], 0 <= t < T and k >= 1, got [5, 2, 3, 4], "
            "t = 5, k = 2");
}

TEST(WorldModel, DirectModelLearnsAConstantLatentShift) {
  // Known dynamic: z_{t+1} = z_t + s with a fixed per-channel shift s. Persistence errs by
  // mean(s²); the trained direct model (which must also learn to carry z_t over) gets close to 0.
  torch::manual_seed(7);
  const std::int64_t c = 4;
  const torch::Tensor shift = torch::linspace(-0.5, 0.5, c).reshape({1, c, 1, 1});
  WorldModel model(WorldModelOptions().latent_channels(c).width(16).depth(1).bottleneck_width(16));
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(3e-3));
  const double persistence = shift.pow(2).mean().item<double>();
  double loss_value = 0;
  for (int step = 0; step < 400; ++step) {
    const torch::Tensor z = torch::randn({16, c, 6, 8});
    const torch::Tensor loss = torch::mse_loss(model(z).next_latent, z + shift);
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    loss_value = loss.item<double>();
  }
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({8, c, 6, 8});
  const double test_error = torch::mse_loss(model(z).next_latent, z + shift).item<double>();
  EXPECT_LT(test_error, 0.1 * persistence) << "train loss " << loss_value;
}

TEST(WorldModel, HistoryLetsTheModelPredictAConstantVelocity) {
  // z_{t+1} = 2·z_t − z_{t−1} with a velocity drawn per sequence: with two latents of history
  // the model learns the dynamic and beats persistence by far; from z_t alone the velocity is
  // unknowable and it cannot.
  torch::manual_seed(3);
  const auto options =
      WorldModelOptions().latent_channels(4).width(16).depth(1).bottleneck_width(16);
  const double with_history =
      train_and_test(WorldModel(WorldModelOptions(options).history(2)), 2, 400);
  torch::manual_seed(3);
  const double without = train_and_test(WorldModel(options), 1, 400);
  EXPECT_LT(with_history, 0.2) << "error / persistence with k = 2";
  EXPECT_GT(without, 0.85) << "error / persistence with k = 1";
}

TEST(WorldModel, OptionsFromConfig) {
  auto config = wmfc::Config::parse(
      "world_model:\n  width: 32\n  depth: 3\n  history: 2\n"
      "  residual: true\n  bottleneck_width: 0\n  bottleneck_depth: 1\n",
      "w.yaml");
  const auto o = wmfc::world_model_options_from(config.root().child("world_model"), 16);
  EXPECT_EQ(o.width(), 32);
  EXPECT_EQ(o.depth(), 3);
  EXPECT_EQ(o.history(), 2);
  EXPECT_TRUE(o.residual());
  EXPECT_EQ(o.bottleneck_width(), 0);
  EXPECT_EQ(o.bottleneck_depth(), 1);
  EXPECT_EQ(o.latent_channels(), 16);
  auto bad = wmfc::Config::parse("world_model:\n  history: 0\n", "w.yaml");
  EXPECT_EQ(error_of([&] { wmfc::world_model_options_from(bad.root().child("world_model"), 16); }),
            "w.yaml:2: world_model.history: must be in [1, 64], got 0");
  auto negative = wmfc::Config::parse("world_model:\n  bottleneck_width: -8\n", "w.yaml");
  EXPECT_EQ(
      error_of([&] { wmfc::world_model_options_from(negative.root().child("world_model"), 16); }),
      "w.yaml:2: world_model.bottleneck_width: must be in [0, 4096], got -8");
}

TEST(WorldModel, ClassHeadGivesOneLogitPerPairFromTheMeanOfTheLastFeatures) {
  torch::manual_seed(0);
  const WorldModelOptions plain = WorldModelOptions().width(8).depth(1).bottleneck_width(0);
  WorldModel without(plain);
  const torch::Tensor z = torch::randn({3, 16, 9, 16});
  EXPECT_FALSE(without(z).class_logit.defined());
  EXPECT_FALSE(without->head);

  const WorldModelOptions with = WorldModelOptions(plain).class_head(true);
  EXPECT_EQ(wmfc::to_string(with),
            "world_model{latent_channels=16,width=8,depth=1,history=1,residual=0,class_head=1}");
  torch::manual_seed(1);
  WorldModel model(with);
  const auto out = model(z);
  ASSERT_EQ(out.class_logit.sizes(), (std::vector<std::int64_t>{3}));
  // The head's input, recomputed from the modules: the spatial mean of SiLU(last features).
  torch::NoGradGuard no_grad;
  const torch::Tensor features = torch::silu(model->blocks->forward(model->conv_in(z)));
  const torch::Tensor expected = model->head(features.mean({2, 3})).squeeze(1);
  EXPECT_TRUE(torch::allclose(out.class_logit, expected, 1e-5, 1e-6));
  // The prediction is that of the same net without the head.
  torch::manual_seed(1);
  WorldModel twin(plain);
  EXPECT_TRUE(torch::allclose(out.next_latent, twin(z).next_latent, 1e-5, 1e-6));
  // A config turns it on.
  auto config = wmfc::Config::parse("world_model:\n  class_head: true\n", "w.yaml");
  EXPECT_TRUE(wmfc::world_model_options_from(config.root().child("world_model"), 16).class_head());
}
