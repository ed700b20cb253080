#include "models/world_model.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/config.h"
#include "core/errors.h"
#include "tests/core/test_util.h"

using wmfc::WorldModel;
using wmfc::WorldModelOptions;
using wmfc::test::error_of;

TEST(WorldModel, UntrainedResidualModelPredictsPersistence) {
  torch::manual_seed(0);
  WorldModel model(WorldModelOptions().width(16).depth(1));
  const torch::Tensor z = torch::randn({4, 16, 9, 16});
  const auto out = model(z);
  EXPECT_EQ(out.next_latent.sizes(), z.sizes());
  EXPECT_TRUE(torch::equal(out.next_latent, z));
  EXPECT_EQ(out.delta.abs().max().item<float>(), 0.0f);
}

TEST(WorldModel, HistoryOfKLatentsOnChannels) {
  torch::manual_seed(0);
  WorldModel model(WorldModelOptions().latent_channels(8).width(16).depth(1).history(3));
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

TEST(WorldModel, LearnsAConstantLatentShift) {
  // Known dynamic: z_{t+1} = z_t + s with a fixed per-channel shift s. Persistence (the
  // untrained prediction) errs by mean(s²); the trained model must get close to zero.
  torch::manual_seed(7);
  const std::int64_t c = 4;
  const torch::Tensor shift = torch::linspace(-0.5, 0.5, c).reshape({1, c, 1, 1});
  WorldModel model(WorldModelOptions().latent_channels(c).width(16).depth(1));
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(3e-3));
  const double persistence = shift.pow(2).mean().item<double>();
  double loss_value = 0;
  for (int step = 0; step < 300; ++step) {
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
  EXPECT_LT(test_error, 0.01 * persistence) << "train loss " << loss_value;
}

TEST(WorldModel, OptionsFromConfig) {
  auto config = wmfc::Config::parse(
      "world_model:\n  width: 32\n  depth: 3\n  history: 2\n"
      "  residual: false\n",
      "w.yaml");
  const auto o = wmfc::world_model_options_from(config.root().child("world_model"), 16);
  EXPECT_EQ(o.width(), 32);
  EXPECT_EQ(o.depth(), 3);
  EXPECT_EQ(o.history(), 2);
  EXPECT_FALSE(o.residual());
  EXPECT_EQ(o.latent_channels(), 16);
  auto bad = wmfc::Config::parse("world_model:\n  history: 0\n", "w.yaml");
  EXPECT_EQ(error_of([&] { wmfc::world_model_options_from(bad.root().child("world_model"), 16); }),
            "w.yaml:2: world_model.history: must be in [1, 64], got 0");
}
