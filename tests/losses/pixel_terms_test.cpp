#include "losses/pixel_terms.h"

#include <gtest/gtest.h>

#include "tests/losses/support.h"

using wmfc::ImageRegion;
using wmfc::PixelTerms;

namespace {

const std::vector<ImageRegion> kRegions{wmfc::whole_image(22, 27), {5, 4, 12, 16}};
const wmfc::ValueMap kUnit{0.5, 0.5};

}  // namespace

TEST(PixelTerms, KernelMatchesReferenceForSeveralTargets) {
  torch::manual_seed(11);
  const torch::Tensor pred = torch::rand({2, 3, 22, 27}) * 2 - 1;
  const torch::Tensor next = torch::rand({2, 3, 22, 27}) * 2 - 1;
  const torch::Tensor current = (next + 0.1 * torch::randn({2, 3, 22, 27})).clamp(-1, 1);
  const torch::Tensor w_ssim = torch::randn({2, 2, 2}), w_mse = torch::randn({2, 2, 2});
  torch::Tensor p1 = pred.clone().requires_grad_(true), p2 = pred.clone().requires_grad_(true);
  const PixelTerms a = wmfc::pixel_terms(p1, {next, current}, kRegions, kUnit);
  const PixelTerms b = wmfc::pixel_terms_reference(p2, {next, current}, kRegions, kUnit);
  ASSERT_EQ(a.ssim.sizes(), (std::vector<std::int64_t>{2, 2, 2}));
  EXPECT_TRUE(torch::allclose(a.ssim, b.ssim, 0, 1e-5));
  EXPECT_TRUE(torch::allclose(a.mse, b.mse, 1e-5, 1e-7));
  ((a.ssim * w_ssim).sum() + (a.mse * w_mse).sum()).backward();
  ((b.ssim * w_ssim).sum() + (b.mse * w_mse).sum()).backward();
  EXPECT_TRUE(torch::allclose(p1.grad(), p2.grad(), 1e-3, 1e-7));
  // MSE over a region is the plain mean over its pixels of the [0,1] images.
  const torch::Tensor crop = ((pred - next) * 0.5).slice(2, 5, 17).slice(3, 4, 20);
  EXPECT_NEAR(a.mse[1][0][1].item<double>(), crop[1].square().mean().item<double>(), 1e-6);
}

TEST(PixelTerms, GradientMatchesFiniteDifferencesInDouble) {
  torch::manual_seed(12);
  const auto opts = torch::dtype(torch::kFloat64);
  const torch::Tensor pred = torch::rand({2, 2, 22, 27}, opts) * 2 - 1;
  const torch::Tensor next = torch::rand({2, 2, 22, 27}, opts) * 2 - 1;
  const torch::Tensor current = torch::rand({2, 2, 22, 27}, opts) * 2 - 1;
  const torch::Tensor w_ssim = torch::randn({2, 2, 2}, opts), w_mse = torch::randn({2, 2, 2}, opts);
  const auto check = wmfc::testing::gradcheck(
      [&](const torch::Tensor& p) {
        const PixelTerms t = wmfc::pixel_terms(p, {next, current}, kRegions, kUnit);
        return (t.ssim * w_ssim).sum() + (t.mse * w_mse).sum();
      },
      pred, 400);
  EXPECT_TRUE(check.all_finite);
  EXPECT_GT(check.max_gradient, 1e-4);
  EXPECT_LT(check.max_error, 1e-7 + 1e-5 * check.max_gradient);
}

TEST(PixelTerms, TargetsThatNeedAGradientGetOne) {
  torch::manual_seed(13);
  const torch::Tensor pred = torch::rand({1, 3, 16, 16});
  torch::Tensor target = torch::rand({1, 3, 16, 16}).requires_grad_(true);
  const PixelTerms t = wmfc::pixel_terms(pred, {target}, {wmfc::whole_image(16, 16)});
  (t.ssim.sum() + t.mse.sum()).backward();
  ASSERT_TRUE(target.grad().defined());
  EXPECT_GT(target.grad().abs().max().item<double>(), 0.0);
}
