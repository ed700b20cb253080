#include "models/haar.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/errors.h"
#include "tests/core/test_util.h"

using wmfc::haar_forward;
using wmfc::haar_inverse;
using wmfc::test::error_of;

TEST(Haar, ForwardThenInverseIsIdentity) {
  torch::manual_seed(1);
  for (const auto& [h, w] : std::vector<std::pair<int, int>>{{16, 16}, {36, 64}, {144, 256}}) {
    const torch::Tensor x = torch::rand({2, 3, h, w}) * 2 - 1;
    for (int levels : {1, 2}) {
      const torch::Tensor y = haar_forward(x, levels);
      ASSERT_EQ(y.sizes(),
                (std::vector<std::int64_t>{2, 3 << (2 * levels), h >> levels, w >> levels}));
      EXPECT_LE((haar_inverse(y, levels) - x).abs().max().item<double>(), 1e-6) << h << "x" << w;
    }
  }
}

TEST(Haar, InverseThenForwardIsIdentity) {
  torch::manual_seed(2);
  const torch::Tensor y = torch::randn({3, 48, 5, 7});
  EXPECT_LE((haar_forward(haar_inverse(y, 2), 2) - y).abs().max().item<double>(), 1e-6);
}

TEST(Haar, IsOrthonormal) {
  // Parseval: the sum of squares is preserved.
  torch::manual_seed(3);
  const torch::Tensor x = torch::randn({1, 3, 32, 48});
  EXPECT_NEAR(haar_forward(x, 2).pow(2).sum().item<double>(), x.pow(2).sum().item<double>(), 1e-2);
}

TEST(Haar, KnownCoefficientsOfOneBlock) {
  // Block (a b / c d) = (1 2 / 3 4): LL = 10/2, LH = (1-2+3-4)/2, HL = (1+2-3-4)/2, HH = 0.
  const torch::Tensor x = torch::tensor({1.0f, 2.0f, 3.0f, 4.0f}).reshape({1, 1, 2, 2});
  const torch::Tensor y = haar_forward(x, 1).flatten();
  EXPECT_TRUE(torch::allclose(y, torch::tensor({5.0f, -1.0f, -2.0f, 0.0f})));
  // A constant image has only the LL coefficient, 2^levels times the value.
  const torch::Tensor c = haar_forward(torch::full({1, 1, 4, 4}, 0.5f), 2).flatten();
  EXPECT_FLOAT_EQ(c[0].item<float>(), 2.0f);
  EXPECT_FLOAT_EQ(c.slice(0, 1).abs().sum().item<float>(), 0.0f);
}

TEST(Haar, FusedPathEqualsTheOpsToTheBit) {
  // Without a gradient the levels run as one pass each; with one, as LibTorch ops. Same
  // arithmetic in the same order, so the same bits.
  torch::manual_seed(4);
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const torch::Tensor x = torch::randn({2, 3, 16, 24}, dtype);
    const torch::Tensor xg = x.clone().requires_grad_(true);
    for (int levels : {1, 2}) {
      const torch::Tensor y = haar_forward(x, levels);
      EXPECT_TRUE(torch::equal(y, haar_forward(xg, levels).detach())) << levels;
      const torch::Tensor yg = y.clone().requires_grad_(true);
      EXPECT_TRUE(torch::equal(haar_inverse(y, levels), haar_inverse(yg, levels).detach()))
          << levels;
    }
  }
}

TEST(Haar, InverseToFloatEqualsTheInverseInAnyLayoutAndPrecision) {
  torch::manual_seed(5);
  const torch::Tensor y = torch::randn({2, 48, 5, 7});
  const torch::Tensor last = y.contiguous(at::MemoryFormat::ChannelsLast);
  const torch::Tensor expected = haar_inverse(y, 2);
  EXPECT_TRUE(torch::equal(wmfc::haar_inverse_to_float(y, 2), expected));
  EXPECT_TRUE(torch::equal(wmfc::haar_inverse_to_float(last, 2), expected));
  const torch::Tensor half = last.to(torch::kBFloat16);
  const torch::Tensor from_half = wmfc::haar_inverse_to_float(half, 2);
  EXPECT_EQ(from_half.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(from_half.is_contiguous());
  EXPECT_TRUE(torch::equal(from_half, haar_inverse(half.to(torch::kFloat32).contiguous(), 2)));
  // One level (not fused) and 12 channels: the plain inverse.
  const torch::Tensor one = torch::randn({1, 12, 3, 4});
  EXPECT_TRUE(torch::equal(wmfc::haar_inverse_to_float(one, 1), haar_inverse(one, 1)));
}

TEST(Haar, RejectsSizesNotDivisible) {
  EXPECT_EQ(error_of([] {
              haar_forward(torch::zeros({1, 3, 10, 16}), 2);
            }),
            "haar_forward: expected [B,C,H,W] with H and W divisible by 4, got [1, 3, 10, 16]");
  EXPECT_EQ(error_of([] {
              haar_inverse(torch::zeros({1, 12, 4, 4}), 2);
            }),
            "haar_inverse: expected [B,C,h,w] with C divisible by 16, got [1, 12, 4, 4]");
}
