#include "core/tensor.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

TEST(Tensor, BytesToUnitMatchesTheFormulaForEveryByte) {
  const torch::Tensor all = torch::arange(256, torch::kUInt8).reshape({1, 1, 16, 16});
  const torch::Tensor expected = all.to(torch::kFloat32).div(127.5).sub(1.0);
  const torch::Tensor unit = wmfc::bytes_to_unit(all);
  EXPECT_EQ(unit.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::equal(unit, expected));
  EXPECT_EQ(unit.flatten()[0].item<float>(), -1.0f);
  EXPECT_EQ(unit.flatten()[255].item<float>(), 1.0f);
  // A larger, non-contiguous input takes the same table and keeps its shape.
  const torch::Tensor frames = torch::randint(0, 256, {5, 3, 8, 12}, torch::kUInt8);
  const torch::Tensor strided = frames.transpose(2, 3);
  EXPECT_TRUE(
      torch::equal(wmfc::bytes_to_unit(strided), strided.to(torch::kFloat32).div(127.5).sub(1.0)));
}

TEST(Tensor, BoxDownscaleEqualsAvgPoolToTheBit) {
  torch::manual_seed(4);
  for (std::int64_t k : {2, 3}) {
    const torch::Tensor images = torch::randn({3, 3, 6 * k, 10 * k});
    const torch::Tensor fast = wmfc::box_downscale(images, k);
    EXPECT_TRUE(torch::equal(fast, torch::avg_pool2d(images, {k, k}))) << k;
    EXPECT_EQ(fast.sizes(), (std::vector<std::int64_t>{3, 3, 6, 10}));
  }
  // What the single pass does not cover goes to avg_pool2d: gradients, doubles, other layouts.
  const torch::Tensor x = torch::randn({2, 3, 8, 8}, torch::requires_grad());
  const torch::Tensor pooled = wmfc::box_downscale(x, 2);
  pooled.sum().backward();
  EXPECT_TRUE(torch::allclose(x.grad(), torch::full_like(x, 0.25)));
  const torch::Tensor d = torch::randn({1, 2, 4, 6}, torch::kFloat64);
  EXPECT_TRUE(torch::equal(wmfc::box_downscale(d, 2), torch::avg_pool2d(d, {2, 2})));
  const torch::Tensor last = torch::randn({2, 3, 8, 8}).contiguous(at::MemoryFormat::ChannelsLast);
  EXPECT_TRUE(torch::allclose(wmfc::box_downscale(last, 2), torch::avg_pool2d(last, {2, 2})));
}
