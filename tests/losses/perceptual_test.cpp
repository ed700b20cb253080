#include "losses/perceptual.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "core/tensor.h"
#include "losses/lpips.h"
#include "tests/losses/fake_tokenizer.h"
#include "tests/losses/support.h"

namespace fs = std::filesystem;
using namespace wmfc;
using wmfc::test::TempDir;

namespace {

// The real-photo fixture (64x48, MIT-0) and blurred copies of it, as [1,3,48,64] in [-1,1].
cv::Mat photo() {
  return cv::imread(std::string(WMFC_SOURCE_DIR) + "/tests/losses/data/ssim/base.png",
                    cv::IMREAD_COLOR);
}
torch::Tensor blurred(double sigma) {
  cv::Mat image = photo();
  if (sigma > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), sigma);
  return frame_to_tensor(image).unsqueeze(0);
}

PerceptualLoss tokenizer_loss(torch::Dtype dtype = torch::kFloat32,
                              PerceptualLossOptions options = {}) {
  return PerceptualLoss(options, std::make_shared<wmfc::testing::FakeTokenizer>(dtype));
}

// An LPIPS weight file of a seeded random AlexNet with non-negative lin weights (as trained
// LPIPS lin layers are).
fs::path random_alex_weights(const fs::path& dir) {
  torch::manual_seed(31);
  Lpips model(LpipsOptions().net("alex"));
  torch::NoGradGuard no_grad;
  for (auto& p : model->lin->parameters())
    p.abs_();
  const fs::path file = dir / "alex.pt";
  save_lpips_weights(model, file);
  return file;
}

}  // namespace

TEST(LpipsDistance, NormalisesChannelsAndSumsLayers) {
  // [1,2,1,2]: position 0 holds (3,4) and (0,1), position 1 holds (0,0) and (1,0).
  const torch::Tensor a = torch::tensor({3.0, 0.0, 4.0, 0.0}).view({1, 2, 1, 2});
  const torch::Tensor b = torch::tensor({0.0, 1.0, 1.0, 0.0}).view({1, 2, 1, 2});
  // Unit vectors (0.6,0.8) vs (0,1): 0.36 + 0.04; the zero vector stays zero vs (1,0): 1.
  EXPECT_NEAR(lpips_distance({a}, {b})[0].item<double>(), (0.40 + 1.0) / 2, 1e-6);
  // Channel weights scale each channel's squared difference; layers add up.
  EXPECT_NEAR(lpips_distance({a}, {b}, {torch::tensor({1.0, 0.0})})[0].item<double>(),
              (0.36 + 1.0) / 2, 1e-6);
  EXPECT_NEAR(lpips_distance({a, a}, {b, b})[0].item<double>(), 1.40, 1e-6);
  EXPECT_EQ(lpips_distance({a}, {a})[0].item<double>(), 0.0);
  EXPECT_NEAR(lpips_distance({a}, {b})[0].item<double>(),
              lpips_distance({b}, {a})[0].item<double>(), 1e-7);
}

TEST(LpipsDistance, ZeroFeatureVectorsHaveFiniteGradients) {
  torch::Tensor a = torch::zeros({1, 4, 3, 3}).requires_grad_(true);
  const torch::Tensor b = torch::rand({1, 4, 3, 3});
  lpips_distance({a}, {b})[0].backward();
  EXPECT_TRUE(torch::isfinite(a.grad()).all().item<bool>());
  EXPECT_LT(normalize_channels(torch::zeros({1, 4, 2, 2})).abs().max().item<double>(), 1e-12);
}

TEST(PerceptualLoss, TokenizerBackendIsZeroForPerfectPredictionAndSymmetric) {
  PerceptualLoss loss = tokenizer_loss();
  EXPECT_EQ(loss->name(), "tokenizer (fake, 1 stage, 1/2 scale)");
  const torch::Tensor a = blurred(0), b = blurred(2);
  EXPECT_LT(loss(a, a).abs().max().item<double>(), 1e-7);
  EXPECT_NEAR(loss(a, b).item<double>(), loss(b, a).item<double>(), 1e-6);
  EXPECT_GT(loss(a, b).item<double>(), 1e-3);
}

TEST(PerceptualLoss, TokenizerBackendGrowsWithBlurStrength) {
  for (const auto& options :
       {PerceptualLossOptions(), PerceptualLossOptions().scale(1).stages(3)}) {
    PerceptualLoss loss = tokenizer_loss(torch::kFloat32, options);
    const torch::Tensor sharp = blurred(0);
    double previous = 0.0;
    for (double sigma : {0.5, 1.0, 1.5, 2.0, 3.0, 4.0}) {
      const double d = loss(blurred(sigma), sharp).item<double>();
      EXPECT_GT(d, previous) << loss->name() << ", sigma " << sigma;
      previous = d;
    }
  }
}

TEST(PerceptualLoss, TokenizerBackendComparesTheFirstStagesOfTheDownscaledFrames) {
  // The oracle: lpips_distance of the stages asked for, on 2x2-averaged frames.
  auto tokenizer = std::make_shared<wmfc::testing::FakeTokenizer>();
  const torch::Tensor a = blurred(0), b = blurred(2);
  const auto half = [](const torch::Tensor& x) {
    using namespace torch::indexing;
    return (x.index({Slice(), Slice(), Slice(0, None, 2), Slice(0, None, 2)}) +
            x.index({Slice(), Slice(), Slice(1, None, 2), Slice(0, None, 2)}) +
            x.index({Slice(), Slice(), Slice(0, None, 2), Slice(1, None, 2)}) +
            x.index({Slice(), Slice(), Slice(1, None, 2), Slice(1, None, 2)})) /
           4;
  };
  for (std::int64_t stages : {1, 2, 3}) {
    PerceptualLoss full(PerceptualLossOptions().scale(1).stages(stages), tokenizer);
    EXPECT_NEAR(full(a, b).item<double>(),
                lpips_distance(tokenizer->encoder_features(a, stages),
                               tokenizer->encoder_features(b, stages))
                    .item<double>(),
                1e-6);
    PerceptualLoss halved(PerceptualLossOptions().scale(2).stages(stages), tokenizer);
    EXPECT_NEAR(halved(a, b).item<double>(),
                lpips_distance(tokenizer->encoder_features(half(a), stages),
                               tokenizer->encoder_features(half(b), stages))
                    .item<double>(),
                1e-6);
  }
  EXPECT_EQ(PerceptualLoss(PerceptualLossOptions().scale(1).stages(1), tokenizer)->name(),
            "tokenizer (fake, 1 stage, full scale)");
}

TEST(PerceptualLoss, SizesAndStagesTheOptionsCannotTakeAreErrors) {
  auto tokenizer = std::make_shared<wmfc::testing::FakeTokenizer>();
  // 64x48 quartered is 16x12; three fake stages need multiples of 8.
  PerceptualLoss three(PerceptualLossOptions().scale(4).stages(3), tokenizer);
  EXPECT_EQ(wmfc::testing::error_of([&] { three(blurred(0), blurred(1)); }),
            "perceptual loss: frames of 64x48 downscaled by loss.perceptual.scale 4 are 16x12, "
            "not multiples of 8 as loss.perceptual.stages 3 needs");
  EXPECT_THROW(three(blurred(0), blurred(1)), DataError);
  PerceptualLoss odd(PerceptualLossOptions().scale(5).stages(1), tokenizer);
  EXPECT_EQ(wmfc::testing::error_of([&] { odd(blurred(0), blurred(1)); }),
            "perceptual loss: frames of 64x48 are not divisible by loss.perceptual.scale 5");
  EXPECT_EQ(wmfc::testing::error_of(
                [&] { PerceptualLoss loss(PerceptualLossOptions().stages(4), tokenizer); }),
            "perceptual loss: stages must be in 1..3 for the fake tokenizer, got 4");
  EXPECT_EQ(wmfc::testing::error_of(
                [&] { PerceptualLoss loss(PerceptualLossOptions().scale(0), tokenizer); }),
            "perceptual loss: scale must be >= 1, got 0");
  EXPECT_EQ(wmfc::testing::error_of([&] { three(blurred(0), blurred(0).squeeze(0)); }),
            "perceptual loss: prediction [1, 3, 48, 64] and target [3, 48, 64] must both be "
            "[B,3,H,W]");
}

TEST(PerceptualLoss, TokenizerBackendGradientMatchesFiniteDifferences) {
  PerceptualLoss loss = tokenizer_loss(torch::kFloat64);
  const torch::Tensor target = blurred(0).to(torch::kFloat64);
  const torch::Tensor pred = blurred(1.5).to(torch::kFloat64);
  const auto check = wmfc::testing::gradcheck(
      [&](const torch::Tensor& p) { return loss(p, target).sum(); }, pred, 300);
  EXPECT_TRUE(check.all_finite);
  EXPECT_GT(check.max_gradient, 1e-6);
  EXPECT_LT(check.max_error, 1e-8 + 1e-4 * check.max_gradient);
}

TEST(PerceptualLoss, BackendsNeedTheirInputs) {
  EXPECT_EQ(wmfc::testing::error_of([] { PerceptualLoss loss(PerceptualLossOptions(), nullptr); }),
            "perceptual loss: the tokenizer backend needs the frozen tokenizer");
  EXPECT_EQ(wmfc::testing::error_of([] {
              PerceptualLoss loss(PerceptualLossOptions().backend(PerceptualBackend::kLpips));
            }),
            "perceptual loss: the lpips backend needs a weights file "
            "(loss.perceptual.lpips_weights; convert the public LPIPS weights with "
            "scripts/convert_lpips_weights.py, see docs/losses.md)");
}

TEST(Lpips, TrunksHaveTorchvisionLayoutAndLpipsTaps) {
  Lpips alex(LpipsOptions().net("alex"));
  std::vector<std::string> names;
  for (const auto& p : alex->named_parameters())
    names.push_back(p.key());
  EXPECT_EQ(names,
            (std::vector<std::string>{"features.0.weight", "features.0.bias", "features.3.weight",
                                      "features.3.bias", "features.6.weight", "features.6.bias",
                                      "features.8.weight", "features.8.bias", "features.10.weight",
                                      "features.10.bias", "lin.0.weight", "lin.1.weight",
                                      "lin.2.weight", "lin.3.weight", "lin.4.weight"}));
  torch::NoGradGuard no_grad;
  const auto alex_taps = alex->taps(torch::zeros({2, 3, 64, 64}));
  const std::vector<std::vector<std::int64_t>> alex_shapes{
      {2, 64, 15, 15}, {2, 192, 7, 7}, {2, 384, 3, 3}, {2, 256, 3, 3}, {2, 256, 3, 3}};
  ASSERT_EQ(alex_taps.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k)
    EXPECT_EQ(alex_taps[k].sizes(), alex_shapes[k]);

  Lpips vgg(LpipsOptions().net("vgg"));
  std::vector<std::string> convs;
  for (const auto& p : vgg->named_parameters()) {
    if (p.key().rfind(".weight") == p.key().size() - 7 && p.key().rfind("features.", 0) == 0) {
      convs.push_back(p.key());
    }
  }
  EXPECT_EQ(convs.size(), 13u);
  EXPECT_EQ(convs.front(), "features.0.weight");
  EXPECT_EQ(convs.back(), "features.28.weight");
  EXPECT_EQ(vgg->tap_channels(), (std::vector<std::int64_t>{64, 128, 256, 512, 512}));
  const auto vgg_taps = vgg->taps(torch::zeros({1, 3, 32, 48}));
  ASSERT_EQ(vgg_taps.size(), 5u);
  EXPECT_EQ(vgg_taps[0].sizes(), (std::vector<std::int64_t>{1, 64, 32, 48}));
  EXPECT_EQ(vgg_taps[4].sizes(), (std::vector<std::int64_t>{1, 512, 2, 3}));
  EXPECT_EQ(vgg->lin[4]->as<torch::nn::Conv2d>()->weight.sizes(),
            (std::vector<std::int64_t>{1, 512, 1, 1}));
  EXPECT_THROW(Lpips(LpipsOptions().net("squeeze")), RuntimeError);
}

TEST(Lpips, WeightFileRoundTripAndFrozenDistance) {
  TempDir dir;
  const fs::path file = random_alex_weights(dir.path);
  torch::manual_seed(31);
  Lpips original(LpipsOptions().net("alex"));
  {
    torch::NoGradGuard no_grad;
    for (auto& p : original->lin->parameters())
      p.abs_();
  }
  torch::manual_seed(99);
  Lpips loaded(LpipsOptions().net("alex"));
  load_lpips_weights(loaded, file);
  for (const auto& p : original->named_parameters()) {
    EXPECT_TRUE(torch::equal(p.value(), loaded->named_parameters()[p.key()])) << p.key();
  }
  for (const auto& p : loaded->parameters())
    EXPECT_FALSE(p.requires_grad());
  EXPECT_FALSE(loaded->is_training());

  // The 64x48 fixture is compared at full scale: halved, it is below LPIPS's 32x32.
  PerceptualLoss loss(
      PerceptualLossOptions().backend(PerceptualBackend::kLpips).lpips_weights(file).scale(1));
  EXPECT_EQ(loss->name(), "lpips (alex, full scale)");
  PerceptualLoss halved(
      PerceptualLossOptions().backend(PerceptualBackend::kLpips).lpips_weights(file));
  EXPECT_EQ(wmfc::testing::error_of([&] { halved(blurred(0), blurred(1)); }),
            "perceptual loss: frames of 64x48 downscaled by loss.perceptual.scale 2 are 32x24, "
            "smaller than the 32x32 the lpips backend needs");
  const torch::Tensor a = blurred(0), b = blurred(2);
  EXPECT_LT(loss(a, a).abs().max().item<double>(), 1e-7);
  EXPECT_GT(loss(a, b).item<double>(), 0.0);
  EXPECT_NEAR(loss(a, b).item<double>(), loss(b, a).item<double>(), 1e-6);
  EXPECT_NEAR(loss(a, b).item<double>(), loaded(a, b).item<double>(), 1e-7);
  torch::Tensor pred = b.clone().requires_grad_(true);
  loss(pred, a).sum().backward();
  EXPECT_TRUE(torch::isfinite(pred.grad()).all().item<bool>());
}

TEST(Lpips, BadWeightFilesAreClearErrors) {
  TempDir dir;
  const fs::path good = random_alex_weights(dir.path);
  Lpips alex(LpipsOptions().net("alex"));
  Lpips vgg(LpipsOptions().net("vgg"));
  const std::string where = "LPIPS weights ";
  EXPECT_EQ(wmfc::testing::error_of([&] { load_lpips_weights(alex, dir.path / "none.pt"); }),
            where + (dir.path / "none.pt").string() + ": cannot open the file");
  EXPECT_EQ(wmfc::testing::error_of([&] { load_lpips_weights(vgg, good); }),
            where + good.string() +
                ": holds weights for net 'alex', expected 'vgg' (loss.perceptual.lpips_net)");

  // Rewrites the good file's dict with one entry changed.
  const std::vector<char> bytes = [&] {
    std::ifstream in(good, std::ios::binary);
    return std::vector<char>((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  }();
  auto variant = [&](const std::string& name,
                     const std::function<void(c10::impl::GenericDict&)>& edit) {
    c10::impl::GenericDict dict = torch::pickle_load(bytes).toGenericDict();
    edit(dict);
    const std::vector<char> out = torch::pickle_save(c10::IValue(dict));
    const fs::path file = dir.path / name;
    std::ofstream(file, std::ios::binary)
        .write(out.data(), static_cast<std::streamsize>(out.size()));
    return file;
  };
  const fs::path missing =
      variant("missing.pt", [](auto& d) { EXPECT_EQ(d.erase(std::string("lin.2.weight")), 1u); });
  EXPECT_EQ(wmfc::testing::error_of([&] { load_lpips_weights(alex, missing); }),
            where + missing.string() + ": missing tensor \"lin.2.weight\"");
  const fs::path shape = variant("shape.pt", [](auto& d) {
    d.insert_or_assign(std::string("lin.0.weight"), torch::zeros({1, 32, 1, 1}));
  });
  EXPECT_EQ(
      wmfc::testing::error_of([&] { load_lpips_weights(alex, shape); }),
      where + shape.string() + ": \"lin.0.weight\" has shape [1,32,1,1], expected [1,64,1,1]");
  const fs::path extra = variant(
      "extra.pt", [](auto& d) { d.insert(std::string("lin.5.weight"), torch::zeros({1})); });
  EXPECT_EQ(wmfc::testing::error_of([&] { load_lpips_weights(alex, extra); }),
            where + extra.string() + ": unexpected entry \"lin.5.weight\"");
  const fs::path newer = variant("newer.pt", [](auto& d) {
    d.insert_or_assign(std::string("format_version"),
                       static_cast<std::int64_t>(kLpipsWeightsVersion + 1));
  });
  EXPECT_NE(wmfc::testing::error_of([&] {
              load_lpips_weights(alex, newer);
            }).find("format version 2 is newer"),
            std::string::npos);
  const fs::path junk = dir.path / "junk.pt";
  std::ofstream(junk) << "not a torch file";
  EXPECT_EQ(wmfc::testing::error_of([&] {
              load_lpips_weights(alex, junk);
            }).rfind(where + junk.string() + ": not a torch.save'd file", 0),
            0u);
}
