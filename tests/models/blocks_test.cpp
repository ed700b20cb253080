#include "models/blocks.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <limits>

TEST(Silu, BFloat16KernelIsWithinOneUlpOfTheExactValue) {
  torch::NoGradGuard no_grad;
  // Every bfloat16 value in [-20, 20] (and both zeros), channels-last like the decoder's.
  const torch::Tensor values = torch::linspace(-20.0, 20.0, 40001).to(torch::kBFloat16);
  const torch::Tensor x = values.reshape({1, 1, 1, -1})
                              .expand({2, 3, 1, -1})
                              .contiguous(at::MemoryFormat::ChannelsLast);
  const torch::Tensor y = wmfc::silu(x);
  EXPECT_EQ(y.scalar_type(), torch::kBFloat16);
  EXPECT_EQ(y.strides(), x.strides());
  // The reference: silu in float32, rounded once to bfloat16.
  const torch::Tensor reference = torch::silu(x.to(torch::kFloat32));
  const torch::Tensor error = (y.to(torch::kFloat32) - reference).abs();
  const torch::Tensor ulp = reference.abs().clamp_min(1e-30) * std::pow(2.0, -7);
  EXPECT_TRUE((error <= ulp).all().item<bool>()) << "worst error " << error.max().item<double>();
  EXPECT_EQ(wmfc::silu(torch::zeros({4}, torch::kBFloat16)).abs().sum().item<float>(), 0.0f);

  // Far out: x for large x, ~0 for very negative x, NaN stays NaN.
  const torch::Tensor edges =
      torch::tensor({100.0f, -100.0f, std::numeric_limits<float>::infinity(),
                     std::numeric_limits<float>::quiet_NaN()})
          .to(torch::kBFloat16);
  const torch::Tensor e = wmfc::silu(edges).to(torch::kFloat32);
  EXPECT_EQ(e[0].item<float>(), 100.0f);
  EXPECT_LT(std::abs(e[1].item<float>()), 1e-30f);
  EXPECT_TRUE(std::isinf(e[2].item<float>()));
  EXPECT_TRUE(std::isnan(e[3].item<float>()));
}

TEST(Silu, EverythingElseIsLibTorchsSilu) {
  torch::manual_seed(2);
  const torch::Tensor x = torch::randn({2, 4, 3, 3});
  EXPECT_TRUE(torch::equal(wmfc::silu(x), torch::silu(x)));
  // A bfloat16 tensor that needs a gradient keeps autograd.
  const torch::Tensor h = x.to(torch::kBFloat16).requires_grad_(true);
  wmfc::silu(h).to(torch::kFloat32).sum().backward();
  ASSERT_TRUE(h.grad().defined());
  EXPECT_TRUE(torch::equal(wmfc::silu(h).detach(), torch::silu(h).detach()));
}
