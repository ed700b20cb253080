#include "losses/ssim.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "losses/reconstruction.h"
#include "tests/losses/support.h"

namespace fs = std::filesystem;
using wmfc::ImageRegion;

namespace {

const fs::path kFixtures = fs::path(WMFC_SOURCE_DIR) / "tests/losses/data/ssim";

// An 8-bit RGB PNG as [1,3,H,W] double in [0,1] (value / 255, as the oracle reads it).
torch::Tensor load_png(const std::string& name) {
  cv::Mat bgr = cv::imread((kFixtures / name).string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(bgr.empty()) << name;
  auto hwc = torch::from_blob(bgr.data, {bgr.rows, bgr.cols, 3}, torch::kUInt8).clone();
  return hwc.flip({2}).permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat64).div(255.0).contiguous();
}

nlohmann::json golden() {
  std::ifstream in(kFixtures / "golden.json");
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(Ssim, MatchesScikitImageOnFixtures) {
  const auto meta = golden();
  ASSERT_GE(meta["pairs"].size(), 5u);
  for (const auto& pair : meta["pairs"]) {
    const torch::Tensor a = load_png(pair["a"]);
    const torch::Tensor b = load_png(pair["b"]);
    const auto c = pair["centre"];
    const ImageRegion centre{c[0], c[1], c[2], c[3]};
    const ImageRegion ours = wmfc::centre_region(pair["height"], pair["width"], 0.5, 0.5);
    EXPECT_EQ(std::vector<std::int64_t>({ours.top, ours.left, ours.height, ours.width}),
              c.get<std::vector<std::int64_t>>());
    // The bar is 1e-4; in double the kernel agrees to rounding.
    for (auto [dtype, tol] : {std::pair{torch::kFloat64, 1e-9}, std::pair{torch::kFloat32, 1e-4}}) {
      const torch::Tensor x = a.to(dtype), y = b.to(dtype);
      const torch::Tensor got =
          wmfc::ssim_regions(x, y, {wmfc::whole_image(x.size(2), x.size(3)), centre});
      EXPECT_NEAR(got[0][0].item<double>(), pair["ssim"].get<double>(), tol) << pair["name"];
      EXPECT_NEAR(got[0][1].item<double>(), pair["ssim_centre"].get<double>(), tol) << pair["name"];
      EXPECT_NEAR(wmfc::ssim(x, y).item<double>(), pair["ssim"].get<double>(), tol);
      const torch::Tensor ref =
          wmfc::ssim_regions_reference(x, y, {wmfc::whole_image(x.size(2), x.size(3)), centre});
      EXPECT_NEAR(ref[0][0].item<double>(), pair["ssim"].get<double>(), tol) << pair["name"];
      EXPECT_NEAR(ref[0][1].item<double>(), pair["ssim_centre"].get<double>(), tol);
    }
  }
}

TEST(Ssim, IdenticalImagesGiveOneAndValueIsSymmetric) {
  torch::manual_seed(1);
  const torch::Tensor x = torch::rand({3, 3, 20, 17});
  const torch::Tensor y = torch::rand({3, 3, 20, 17});
  EXPECT_TRUE(torch::allclose(wmfc::ssim(x, x), torch::ones({3}), 0, 1e-6));
  EXPECT_TRUE(torch::allclose(wmfc::ssim(x, y), wmfc::ssim(y, x), 0, 1e-6));
  const torch::Tensor s = wmfc::ssim(x, y);
  EXPECT_TRUE((s < 1).all().item<bool>());
  EXPECT_TRUE((s > -1).all().item<bool>());
  // Per sample: each sample's value is that of the sample alone.
  EXPECT_NEAR(s[1].item<double>(), wmfc::ssim(x.slice(0, 1, 2), y.slice(0, 1, 2))[0].item<double>(),
              1e-6);
}

TEST(Ssim, RegionEqualsSsimOfTheCroppedImages) {
  torch::manual_seed(2);
  const torch::Tensor x = torch::rand({2, 3, 30, 40}, torch::kFloat64);
  const torch::Tensor y = (x + 0.2 * torch::rand({2, 3, 30, 40}, torch::kFloat64)).clamp(0, 1);
  const ImageRegion r{5, 9, 14, 21};
  const torch::Tensor got = wmfc::ssim_regions(x, y, {r})[0];
  const torch::Tensor crop_x = x.slice(2, 5, 19).slice(3, 9, 30);
  const torch::Tensor crop_y = y.slice(2, 5, 19).slice(3, 9, 30);
  EXPECT_NEAR(got.item<double>(), wmfc::ssim(crop_x, crop_y)[0].item<double>(), 1e-12);
}

TEST(Ssim, KernelMatchesLibTorchReferenceForwardAndGradient) {
  torch::manual_seed(3);
  const torch::Tensor x0 = torch::rand({2, 3, 24, 31});
  const torch::Tensor y0 = torch::rand({2, 3, 24, 31});
  const std::vector<ImageRegion> regions{wmfc::whole_image(24, 31), {4, 6, 12, 15}};
  const torch::Tensor coeff = torch::randn({2, 2});
  // Only the first image needs a gradient: the fused kernel; the reference is LibTorch autograd.
  torch::Tensor x1 = x0.clone().requires_grad_(true);
  torch::Tensor x2 = x0.clone().requires_grad_(true);
  const torch::Tensor a = wmfc::ssim_regions(x1, y0, regions);
  const torch::Tensor b = wmfc::ssim_regions_reference(x2, y0, regions);
  EXPECT_TRUE(torch::allclose(a, b, 0, 1e-5));
  (a * coeff).sum().backward();
  (b * coeff).sum().backward();
  EXPECT_TRUE(torch::allclose(x1.grad(), x2.grad(), 1e-3, 1e-7));
}

TEST(Ssim, GradientMatchesFiniteDifferencesInDouble) {
  torch::manual_seed(4);
  const torch::Tensor x = torch::rand({2, 2, 14, 13}, torch::kFloat64);
  const torch::Tensor y = torch::rand({2, 2, 14, 13}, torch::kFloat64);
  const std::vector<ImageRegion> regions{wmfc::whole_image(14, 13), {1, 2, 12, 11}};
  const torch::Tensor coeff = torch::randn({2, 2}, torch::kFloat64);
  const auto wrt_x = wmfc::testing::gradcheck(
      [&](const torch::Tensor& v) { return (wmfc::ssim_regions(v, y, regions) * coeff).sum(); }, x);
  EXPECT_TRUE(wrt_x.all_finite);
  EXPECT_GT(wrt_x.max_gradient, 1e-3);
  EXPECT_LT(wrt_x.max_error, 1e-7 + 1e-5 * wrt_x.max_gradient);
  const auto wrt_y = wmfc::testing::gradcheck(
      [&](const torch::Tensor& v) { return (wmfc::ssim_regions(x, v, regions) * coeff).sum(); }, y);
  EXPECT_LT(wrt_y.max_error, 1e-7 + 1e-5 * wrt_y.max_gradient);
}

TEST(Ssim, GradientIsFiniteAndZeroForIdenticalImages) {
  torch::manual_seed(5);
  const torch::Tensor y = torch::rand({1, 3, 16, 16});
  // Flat images: every variance is 0, the constants keep the quotient finite.
  for (const torch::Tensor& base : {y, torch::full({1, 3, 16, 16}, 0.5)}) {
    torch::Tensor x = base.clone().requires_grad_(true);
    wmfc::ssim(x, base).sum().backward();
    EXPECT_TRUE(torch::isfinite(x.grad()).all().item<bool>());
    EXPECT_LT(x.grad().abs().max().item<double>(), 1e-6);  // SSIM is at its maximum
  }
}

TEST(Ssim, RejectsBadInputWithClearErrors) {
  const torch::Tensor x = torch::rand({1, 3, 16, 16});
  EXPECT_THROW(wmfc::ssim(x, torch::rand({1, 3, 16, 15})), wmfc::RuntimeError);
  EXPECT_THROW(wmfc::ssim(x, x.to(torch::kFloat64)), wmfc::RuntimeError);
  try {
    wmfc::ssim(torch::rand({1, 3, 10, 16}), torch::rand({1, 3, 10, 16}));
    FAIL() << "no error";
  } catch (const wmfc::DataError& e) {
    EXPECT_STREQ(e.what(),
                 "ssim: an image region of 16x10 pixels is smaller than the 11x11 window");
  }
  EXPECT_THROW(wmfc::ssim_regions(x, x, {{8, 0, 11, 11}}), wmfc::RuntimeError);
}
