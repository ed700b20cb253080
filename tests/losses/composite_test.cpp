#include "losses/composite.h"

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/errors.h"
#include "tests/losses/fake_tokenizer.h"
#include "tests/losses/support.h"

using namespace wmfc;

namespace {

LossOptions options_of(const std::string& yaml) {
  const Config config = Config::parse(yaml, "exp.yaml");
  return loss_options_from(config.root().child("loss"));
}

// A frame pair with latents: x_t, x_{t+1} = x_t + motion, a prediction near x_{t+1}.
LossInputs pair(std::int64_t batch, std::int64_t h, std::int64_t w, std::uint64_t seed,
                torch::Dtype dtype = torch::kFloat32) {
  torch::manual_seed(seed);
  LossInputs in;
  in.current_frame = (torch::rand({batch, 3, h, w}) * 2 - 1).to(dtype);
  in.next_frame = (in.current_frame.roll(3, 3) * 0.9).to(dtype);
  in.predicted_frame = (in.next_frame + 0.1 * torch::randn({batch, 3, h, w}, dtype)).clamp(-1, 1);
  in.next_latent = torch::randn({batch, 4, h / 16, w / 16}, dtype);
  in.predicted_latent = in.next_latent + 0.2 * torch::randn({batch, 4, h / 16, w / 16}, dtype);
  return in;
}

CompositeLoss composite(LossOptions options = {}, torch::Dtype dtype = torch::kFloat32) {
  return CompositeLoss(options, std::make_shared<wmfc::testing::FakeTokenizer>(dtype));
}

}  // namespace

TEST(LossOptions, DefaultsAndConfigValues) {
  const LossOptions d = options_of("seed: 1\n");
  EXPECT_EQ(d.mse_weight(), 1.0);
  EXPECT_EQ(d.ssim_weight(), 1.0);
  EXPECT_EQ(d.cross_mode(), CrossMode::kHinge);
  EXPECT_EQ(d.cross_margin(), 0.01);
  EXPECT_EQ(d.hybrid_weight(), 0.5);
  EXPECT_EQ(d.centre_weight(), 0.1);
  EXPECT_EQ(d.centre_width(), 0.5);
  EXPECT_EQ(d.perceptual().backend(), PerceptualBackend::kTokenizer);
  EXPECT_EQ(d.perceptual().scale(), 2);
  EXPECT_EQ(d.perceptual().stages(), 1);
  const LossOptions o = options_of(
      "loss:\n  mse_weight: 2\n  ssim_weight: 0.25\n  cross_mode: paper\n  hybrid_weight: 0\n"
      "  centre_fraction: [0.6, 0.4]\n  perceptual:\n    backend: lpips\n    lpips_net: vgg\n"
      "    lpips_weights: w/vgg.pt\n    scale: 1\n    stages: 3\n");
  EXPECT_EQ(o.mse_weight(), 2.0);
  EXPECT_EQ(o.ssim_weight(), 0.25);
  EXPECT_EQ(o.cross_mode(), CrossMode::kPaper);
  EXPECT_EQ(o.hybrid_weight(), 0.0);
  EXPECT_EQ(o.centre_width(), 0.6);
  EXPECT_EQ(o.centre_height(), 0.4);
  EXPECT_EQ(o.perceptual().backend(), PerceptualBackend::kLpips);
  EXPECT_EQ(o.perceptual().lpips_net(), "vgg");
  EXPECT_EQ(o.perceptual().lpips_weights().filename(), "vgg.pt");
  EXPECT_EQ(o.perceptual().scale(), 1);
  EXPECT_EQ(o.perceptual().stages(), 3);
}

TEST(LossOptions, BadValuesNameTheKey) {
  EXPECT_EQ(wmfc::testing::error_of([] { options_of("loss:\n  mse_weight: -1\n"); }),
            "exp.yaml:2: loss.mse_weight: must be >= 0, got -1");
  EXPECT_EQ(wmfc::testing::error_of([] { options_of("loss:\n  cross_mode: linear\n"); }),
            "exp.yaml:2: loss.cross_mode: must be one of hinge|paper, got 'linear'");
  EXPECT_EQ(wmfc::testing::error_of([] { options_of("loss:\n  centre_fraction: [0.5, 1.5]\n"); }),
            "exp.yaml:2: loss.centre_fraction: must be [width, height] with each in (0, 1], got "
            "[0.5, 1.5]");
  EXPECT_EQ(
      wmfc::testing::error_of([] { options_of("loss:\n  perceptual:\n    backend: lpips\n"); }),
      "exp.yaml:2: loss.perceptual.lpips_weights: is required when backend is lpips "
      "(convert the public LPIPS weights with scripts/convert_lpips_weights.py, see "
      "docs/losses.md)");
  const Config config = Config::parse("loss:\n  mse_wieght: 1\n", "exp.yaml");
  loss_options_from(config.root().child("loss"));
  EXPECT_THROW(config.root().reject_unknown(), ConfigError);
}

TEST(CompositeLoss, PerfectPredictionGivesZeroTerms) {
  LossInputs in = pair(2, 32, 48, 1);
  in.predicted_frame = in.next_frame;
  in.predicted_latent = in.next_latent;
  CompositeLoss loss = composite();
  const LossTerms t = loss(in, Reduction::kNone);
  for (std::size_t i = 0; i < LossTerms::names().size(); ++i) {
    const std::string& name = LossTerms::names()[i];
    const torch::Tensor v = t.values()[i];
    ASSERT_EQ(v.sizes(), (std::vector<std::int64_t>{2})) << name;
    if (name == "ssim") {
      EXPECT_NEAR(v.min().item<double>(), 1.0, 1e-6);
    } else {
      EXPECT_LT(v.abs().max().item<double>(), 1e-6) << name;
    }
  }
  // The paper's unbounded form rewards distance from x_t instead: its minimum is −L_cross.
  CompositeLoss paper = composite(LossOptions().cross_mode(CrossMode::kPaper));
  const LossTerms p = paper(in, Reduction::kNone);
  EXPECT_TRUE((p.cross < -0.1).all().item<bool>());
  EXPECT_TRUE(torch::allclose(p.total, p.cross, 1e-5, 1e-6));
}

TEST(CompositeLoss, TotalIsThePapersFormula) {
  const LossInputs in = pair(3, 32, 48, 2);
  const LossOptions o = LossOptions()
                            .cross_weight(0.8)
                            .hybrid_weight(0.4)
                            .latent_weight(1.5)
                            .perceptual_weight(0.7)
                            .centre_weight(0.2);
  CompositeLoss loss = composite(o);
  const LossTerms t = loss(in, Reduction::kNone);
  EXPECT_TRUE(torch::allclose(t.hyb, 1.5 * t.latent + 0.7 * t.perceptual + 0.2 * t.centre));
  EXPECT_TRUE(torch::allclose(t.total, t.rec + 0.8 * t.cross + 0.4 * t.hyb));
  EXPECT_TRUE(torch::allclose(t.rec, t.mse + (1 - t.ssim)));
  EXPECT_TRUE(torch::allclose(t.latent, loss->latent(in.predicted_latent, in.next_latent)));
  EXPECT_TRUE(
      torch::allclose(t.centre, loss->centre_prior(in.predicted_frame, in.next_frame), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(
      t.cross, loss->cross_temporal(in.predicted_frame, in.next_frame, in.current_frame), 1e-5,
      1e-6));
  EXPECT_TRUE(torch::allclose(t.perceptual, loss->perceptual(in.predicted_frame, in.next_frame)));
  for (const torch::Tensor& v : t.values())
    EXPECT_TRUE(torch::isfinite(v).all().item<bool>());
}

TEST(CompositeLoss, PerSampleValuesAreIndependentOfTheBatchAndAverageToTheMean) {
  const LossInputs in = pair(4, 32, 32, 3);
  CompositeLoss loss = composite();
  const LossTerms per_sample = loss(in, Reduction::kNone);
  const LossTerms mean = loss(in);
  EXPECT_EQ(mean.total.dim(), 0);
  for (std::size_t i = 0; i < LossTerms::names().size(); ++i) {
    EXPECT_NEAR(per_sample.values()[i].mean().item<double>(), mean.values()[i].item<double>(),
                1e-6);
  }
  LossInputs one;
  one.predicted_frame = in.predicted_frame.slice(0, 2, 3);
  one.next_frame = in.next_frame.slice(0, 2, 3);
  one.current_frame = in.current_frame.slice(0, 2, 3);
  one.predicted_latent = in.predicted_latent.slice(0, 2, 3);
  one.next_latent = in.next_latent.slice(0, 2, 3);
  EXPECT_NEAR(loss(one, Reduction::kNone).total[0].item<double>(),
              per_sample.total[2].item<double>(), 1e-6);
}

TEST(CompositeLoss, GradientMatchesFiniteDifferencesInDouble) {
  const LossInputs in = pair(2, 32, 32, 4, torch::kFloat64);
  CompositeLoss loss = composite({}, torch::kFloat64);
  const auto wrt_frame = wmfc::testing::gradcheck(
      [&](const torch::Tensor& p) {
        LossInputs x = in;
        x.predicted_frame = p;
        return loss(x).total;
      },
      in.predicted_frame, 250);
  EXPECT_TRUE(wrt_frame.all_finite);
  EXPECT_GT(wrt_frame.max_gradient, 1e-6);
  EXPECT_LT(wrt_frame.max_error, 1e-9 + 1e-4 * wrt_frame.max_gradient);
  const auto wrt_latent = wmfc::testing::gradcheck(
      [&](const torch::Tensor& z) {
        LossInputs x = in;
        x.predicted_latent = z;
        return loss(x).total;
      },
      in.predicted_latent);
  EXPECT_LT(wrt_latent.max_error, 1e-9 + 1e-5 * wrt_latent.max_gradient);
}

TEST(CompositeLoss, UnweightedTermsNeedNoInputsAndMissingOnesAreNamed) {
  LossInputs in = pair(2, 32, 32, 5);
  in.current_frame = torch::Tensor();
  in.predicted_latent = torch::Tensor();
  in.next_latent = torch::Tensor();
  CompositeLoss frames_only(LossOptions().cross_weight(0).latent_weight(0).perceptual_weight(0));
  EXPECT_EQ(frames_only->perceptual_name(), "off");
  const LossTerms t = frames_only(in);
  EXPECT_EQ(t.cross.item<double>(), 0.0);
  EXPECT_EQ(t.latent.item<double>(), 0.0);
  EXPECT_NEAR(t.total.item<double>(), (t.rec + 0.5 * 0.1 * t.centre).item<double>(), 1e-6);
  CompositeLoss full = composite();
  EXPECT_EQ(wmfc::testing::error_of([&] { full(in); }),
            "composite loss: the current frame x_t is missing but cross_weight > 0");
  in.current_frame = in.next_frame;
  EXPECT_EQ(wmfc::testing::error_of([&] { full(in); }),
            "composite loss: the predicted latent is missing but latent_weight > 0");
}

TEST(CompositeLoss, NamesItsTermsAndThePerceptualBackend) {
  CompositeLoss loss = composite();
  EXPECT_EQ(loss->perceptual_name(), "tokenizer (fake, 1 stage, 1/2 scale)");
  EXPECT_NE(loss->description().find("perceptual backend: tokenizer (fake, 1 stage, 1/2 scale)"),
            std::string::npos);
  EXPECT_EQ(LossTerms::names(), (std::vector<std::string>{"total", "rec", "cross", "hyb", "latent",
                                                          "perceptual", "centre", "mse", "ssim"}));
  EXPECT_EQ(loss(pair(1, 32, 32, 6)).values().size(), LossTerms::names().size());
}
