#include "losses/reconstruction.h"

#include <gtest/gtest.h>

#include "core/errors.h"
#include "tests/losses/support.h"

using namespace wmfc;

namespace {

torch::Tensor frames(std::int64_t b, std::int64_t h, std::int64_t w, std::uint64_t seed) {
  torch::manual_seed(seed);
  return torch::rand({b, 3, h, w}) * 2 - 1;
}

}  // namespace

TEST(ReconstructionLoss, IsWeightedMseAndSsimOfUnitRangeImages) {
  const torch::Tensor a = frames(2, 20, 24, 1), b = frames(2, 20, 24, 2);
  ReconstructionLoss loss(ReconstructionLossOptions().mse_weight(0.7).ssim_weight(0.3));
  const torch::Tensor got = loss(a, b);
  const torch::Tensor ua = (a + 1) / 2, ub = (b + 1) / 2;
  const torch::Tensor expected =
      0.7 * (ua - ub).square().mean(std::vector<std::int64_t>{1, 2, 3}) + 0.3 * (1 - ssim(ua, ub));
  ASSERT_EQ(got.sizes(), (std::vector<std::int64_t>{2}));
  EXPECT_TRUE(torch::allclose(got, expected, 1e-5, 1e-6));
}

TEST(ReconstructionLoss, ZeroForPerfectPredictionAndSymmetric) {
  const torch::Tensor a = frames(3, 16, 32, 3), b = frames(3, 16, 32, 4);
  ReconstructionLoss loss;
  EXPECT_LT(loss(a, a).abs().max().item<double>(), 1e-6);
  EXPECT_TRUE(torch::allclose(loss(a, b), loss(b, a), 1e-5, 1e-6));
  EXPECT_TRUE((loss(a, b) > 0.1).all().item<bool>());
}

TEST(ReconstructionLoss, TermsCoverEveryTargetAndRegion) {
  const torch::Tensor pred = frames(2, 24, 30, 5), next = frames(2, 24, 30, 6);
  const torch::Tensor current = frames(2, 24, 30, 7);
  ReconstructionLoss loss;
  const ImageRegion centre{6, 7, 12, 15};
  const ReconstructionTerms t = loss->terms(pred, {next, current}, {whole_image(24, 30), centre});
  ASSERT_EQ(t.loss.sizes(), (std::vector<std::int64_t>{2, 2, 2}));
  EXPECT_TRUE(torch::allclose(t.loss.select(2, 0).select(1, 1), loss(pred, current), 1e-5, 1e-6));
  const torch::Tensor crop_pred = pred.slice(2, 6, 18).slice(3, 7, 22);
  const torch::Tensor crop_next = next.slice(2, 6, 18).slice(3, 7, 22);
  EXPECT_TRUE(
      torch::allclose(t.loss.select(2, 1).select(1, 0), loss(crop_pred, crop_next), 1e-5, 1e-6));
}

TEST(CrossTemporalLoss, HingeIsBoundedBelowAndPaperFormIsNot) {
  const torch::Tensor next = frames(4, 16, 16, 8), current = frames(4, 16, 16, 9);
  CrossTemporalLoss hinge(CrossTemporalLossOptions().margin(0.05));
  CrossTemporalLoss paper(CrossTemporalLossOptions().mode(CrossMode::kPaper));
  ReconstructionLoss rec;
  // A perfect prediction of x_{t+1}: L_rec = 0 < L_cross, so the hinge is 0 and the paper's
  // form is −L_cross, as low as the frames are far apart.
  EXPECT_LT(hinge(next, next, current).abs().max().item<double>(), 1e-6);
  EXPECT_TRUE(torch::allclose(paper(next, next, current), -rec(next, current), 1e-5, 1e-5));
  // Predicting x_t instead: the hinge is L_rec(x_t, x_{t+1}) + m.
  EXPECT_TRUE(
      torch::allclose(hinge(current, next, current), rec(current, next) + 0.05, 1e-5, 1e-5));
  for (std::uint64_t seed = 10; seed < 20; ++seed) {
    const torch::Tensor pred = frames(4, 16, 16, seed);
    EXPECT_GE(hinge(pred, next, current).min().item<double>(), 0.0);
  }
  EXPECT_TRUE(
      torch::allclose(hinge->from_errors(torch::tensor({0.1, 0.5}), torch::tensor({0.3, 0.2})),
                      torch::tensor({0.0, 0.35}), 0, 1e-6));
}

TEST(CrossTemporalLoss, GradientIsFiniteAndZeroWhereTheHingeIsInactive) {
  const torch::Tensor next = frames(1, 16, 16, 21), current = frames(1, 16, 16, 22);
  CrossTemporalLoss hinge;
  torch::Tensor pred = next.clone().requires_grad_(true);
  hinge(pred, next, current).sum().backward();
  EXPECT_EQ(pred.grad().abs().max().item<double>(), 0.0);
  torch::Tensor away = current.clone().requires_grad_(true);
  hinge(away, next, current).sum().backward();
  EXPECT_TRUE(torch::isfinite(away.grad()).all().item<bool>());
  EXPECT_GT(away.grad().abs().max().item<double>(), 0.0);
}

TEST(CentrePriorLoss, CoversTheMiddleHalfAndIgnoresTheBorder) {
  const ImageRegion r = centre_region(144, 256, 0.5, 0.5);
  EXPECT_EQ(r.top, 36);
  EXPECT_EQ(r.left, 64);
  EXPECT_EQ(r.height, 72);
  EXPECT_EQ(r.width, 128);
  const torch::Tensor target = frames(2, 48, 64, 23);
  CentrePriorLoss centre;
  EXPECT_LT(centre(target, target).abs().max().item<double>(), 1e-6);
  // Wrong everywhere outside the centre [12,36) × [16,48): still 0.
  torch::Tensor pred = -target.clone();
  pred.slice(2, 12, 36).slice(3, 16, 48).copy_(target.slice(2, 12, 36).slice(3, 16, 48));
  EXPECT_LT(centre(pred, target).abs().max().item<double>(), 1e-6);
  const torch::Tensor other = frames(2, 48, 64, 24);
  ReconstructionLoss rec;
  EXPECT_TRUE(torch::allclose(
      centre(other, target),
      rec(other.slice(2, 12, 36).slice(3, 16, 48), target.slice(2, 12, 36).slice(3, 16, 48)), 1e-5,
      1e-6));
}

TEST(CentrePriorLoss, TooSmallRegionIsAClearError) {
  try {
    centre_region(16, 16, 0.5, 0.5);
    FAIL() << "no error";
  } catch (const DataError& e) {
    EXPECT_STREQ(e.what(),
                 "centre prior: the central 8x8 region of a 16x16 frame is smaller than the 11x11 "
                 "SSIM window (raise loss.centre_fraction)");
  }
}

TEST(LatentLoss, IsTheMeanSquaredErrorPerSample) {
  torch::manual_seed(25);
  const torch::Tensor a = torch::randn({3, 16, 9, 16}), b = torch::randn({3, 16, 9, 16});
  LatentLoss loss;
  EXPECT_TRUE(
      torch::allclose(loss(a, b), (a - b).square().mean(std::vector<std::int64_t>{1, 2, 3})));
  EXPECT_TRUE(torch::allclose(loss(a, b), loss(b, a)));
  EXPECT_EQ(loss(a, a).abs().max().item<double>(), 0.0);
  EXPECT_THROW(loss(a, b.slice(1, 0, 8)), RuntimeError);
}

TEST(ReconstructionLoss, GradientMatchesFiniteDifferencesInDouble) {
  const torch::Tensor pred = frames(1, 16, 20, 26).to(torch::kFloat64);
  const torch::Tensor target = frames(1, 16, 20, 27).to(torch::kFloat64);
  ReconstructionLoss loss;
  const auto check = wmfc::testing::gradcheck(
      [&](const torch::Tensor& p) { return loss(p, target).sum(); }, pred, 300);
  EXPECT_TRUE(check.all_finite);
  EXPECT_LT(check.max_error, 1e-7 + 1e-5 * check.max_gradient);
}
