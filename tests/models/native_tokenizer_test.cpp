#include "models/native_tokenizer.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "core/config.h"
#include "core/errors.h"
#include "models/tokenizer_factory.h"
#include "tests/core/test_util.h"

using wmfc::NativeAutoencoder;
using wmfc::NativeAutoencoderOptions;
using wmfc::NativeTokenizer;
using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

NativeAutoencoderOptions small() {
  return NativeAutoencoderOptions().widths({16, 24, 32}).blocks({1, 1, 1});
}

NativeAutoencoder seeded(const NativeAutoencoderOptions& options, std::uint64_t seed) {
  torch::manual_seed(seed);
  return NativeAutoencoder(options);
}

// Smooth, structured test images in [-1,1]: sums of oriented sinusoids.
torch::Tensor pattern_images(std::int64_t n, std::int64_t h, std::int64_t w) {
  const auto v = torch::linspace(0, 1, h).reshape({1, 1, h, 1});
  const auto u = torch::linspace(0, 1, w).reshape({1, 1, 1, w});
  const auto i = torch::arange(n, torch::kFloat32).reshape({n, 1, 1, 1});
  const auto c = torch::arange(3, torch::kFloat32).reshape({1, 3, 1, 1});
  return (torch::sin(6.0 * u * (1 + i) + 2.0 * c) * torch::cos(4.0 * v * (1 + c) + i)) * 0.9;
}

}  // namespace

TEST(NativeTokenizer, EncodeDecodeShapes) {
  NativeTokenizer tokenizer(seeded(small(), 0));
  torch::NoGradGuard no_grad;
  for (const auto& [h, w] : std::vector<std::pair<int, int>>{{16, 16}, {32, 64}, {144, 256}}) {
    const torch::Tensor z = tokenizer.encode(torch::zeros({2, 3, h, w}));
    EXPECT_EQ(z.sizes(), (std::vector<std::int64_t>{2, 16, h / 16, w / 16}));
    EXPECT_EQ(tokenizer.decode(z).sizes(), (std::vector<std::int64_t>{2, 3, h, w}));
    const auto shape = tokenizer.latent_shape(h, w);
    EXPECT_EQ(shape.channels, 16);
    EXPECT_EQ(shape.height, h / 16);
    EXPECT_EQ(shape.width, w / 16);
  }
  const auto features = tokenizer.encoder_features(torch::zeros({1, 3, 32, 64}), 3);
  ASSERT_EQ(features.size(), 3u);
  EXPECT_EQ(features[0].sizes(), (std::vector<std::int64_t>{1, 16, 8, 16}));
  EXPECT_EQ(features[1].sizes(), (std::vector<std::int64_t>{1, 24, 4, 8}));
  EXPECT_EQ(features[2].sizes(), (std::vector<std::int64_t>{1, 32, 2, 4}));
}

TEST(NativeTokenizer, FewerFeatureStagesAreAPrefixAndNeedASmallerMultiple) {
  NativeTokenizer tokenizer(seeded(small(), 0));
  torch::NoGradGuard no_grad;
  EXPECT_EQ(tokenizer.encoder_stages(), 3);
  EXPECT_EQ(tokenizer.feature_multiple(1), 4);
  EXPECT_EQ(tokenizer.feature_multiple(2), 8);
  EXPECT_EQ(tokenizer.feature_multiple(3), 16);
  const torch::Tensor images = pattern_images(2, 32, 64);
  const auto all = tokenizer.encoder_features(images, 3);
  for (std::int64_t stages : {1, 2}) {
    const auto some = tokenizer.encoder_features(images, stages);
    ASSERT_EQ(some.size(), static_cast<std::size_t>(stages));
    for (std::int64_t s = 0; s < stages; ++s)
      EXPECT_TRUE(torch::equal(some[s], all[s])) << "stage " << s;
  }
  // 72x40 is a multiple of 8 but not of 16: two stages run, three do not.
  EXPECT_EQ(tokenizer.encoder_features(torch::zeros({1, 3, 40, 72}), 2)[1].sizes(),
            (std::vector<std::int64_t>{1, 24, 5, 9}));
  EXPECT_EQ(error_of([&] {
              tokenizer.encoder_features(torch::zeros({1, 3, 40, 72}), 3);
            }),
            "native tokenizer features: image size 72x40 (width x height) is not divisible by 16; "
            "use a resolution whose width and height are multiples of 16, e.g. 80x48");
  EXPECT_EQ(error_of([&] { tokenizer.encoder_features(images, 4); }),
            "native encoder: the number of feature stages must be in 1..3, got 4");
}

TEST(NativeTokenizer, SizesNotDivisibleBy16AreADataError) {
  NativeTokenizer tokenizer(seeded(small(), 0));
  EXPECT_EQ(error_of([&] {
              tokenizer.encode(torch::zeros({1, 3, 64, 100}));
            }),
            "native tokenizer: image size 100x64 (width x height) is not divisible by 16; use a "
            "resolution whose width and height are multiples of 16, e.g. 96x64");
  EXPECT_THROW(tokenizer.encode(torch::zeros({1, 3, 64, 100})), wmfc::DataError);
  EXPECT_EQ(error_of([&] { tokenizer.latent_shape(150, 256); }),
            "native tokenizer: image size 256x150 (width x height) is not divisible by 16; use a "
            "resolution whose width and height are multiples of 16, e.g. 256x144");
  EXPECT_EQ(error_of([&] {
              tokenizer.encode(torch::zeros({1, 1, 16, 16}));
            }),
            "native tokenizer: expected images [B,3,H,W], got [1, 1, 16, 16]");
  EXPECT_EQ(error_of([&] {
              tokenizer.decode(torch::zeros({1, 8, 2, 2}));
            }),
            "native tokenizer: expected latents [B,16,h,w], got [1, 8, 2, 2]");
}

TEST(NativeTokenizer, BFloat16DecodeIsCloseAndFloat32DecodeIsExact) {
  NativeTokenizer tokenizer(seeded(NativeAutoencoderOptions().widths({16, 24, 32}), 5));
  torch::NoGradGuard no_grad;
  const torch::Tensor images = pattern_images(3, 32, 64);
  const torch::Tensor z = tokenizer.encode(images);
  const torch::Tensor exact = tokenizer.decode(z);
  EXPECT_TRUE(torch::equal(tokenizer.decode_values(z, wmfc::InferencePrecision::kFloat32), exact));
  const torch::Tensor fast = tokenizer.decode_values(z, wmfc::InferencePrecision::kBFloat16);
  EXPECT_EQ(fast.scalar_type(), torch::kFloat32);
  EXPECT_EQ(fast.sizes(), exact.sizes());
  const double scale = exact.abs().max().item<double>();
  const double worst = (fast - exact).abs().max().item<double>();
  EXPECT_GT(worst, 0.0);           // computed in bfloat16, not float32
  EXPECT_LT(worst, 3e-2 * scale);  // bfloat16 keeps 8 bits of each value
  // A squared-error score moves far less than a pixel does.
  const double mse_exact = torch::mse_loss(exact, images).item<double>();
  const double mse_fast = torch::mse_loss(fast, images).item<double>();
  EXPECT_NEAR(mse_fast, mse_exact, 1e-2 * mse_exact);
  EXPECT_EQ(
      error_of([&] {
        tokenizer.decode_values(torch::zeros({1, 8, 2, 2}), wmfc::InferencePrecision::kBFloat16);
      }),
      "native tokenizer: expected latents [B,16,h,w], got [1, 8, 2, 2]");
}

TEST(NativeTokenizer, BFloat16FeaturesAreCloseAndFloat32FeaturesAreExact) {
  NativeTokenizer tokenizer(seeded(NativeAutoencoderOptions().widths({16, 24, 32}), 6));
  const torch::Tensor images = pattern_images(2, 32, 64);
  for (std::int64_t stages : {1, 2}) {
    const std::vector<torch::Tensor> exact = tokenizer.encoder_features(images, stages);
    const auto same =
        tokenizer.encoder_feature_values(images, stages, wmfc::InferencePrecision::kFloat32);
    const auto fast =
        tokenizer.encoder_feature_values(images, stages, wmfc::InferencePrecision::kBFloat16);
    ASSERT_EQ(same.size(), exact.size());
    ASSERT_EQ(fast.size(), exact.size());
    for (std::size_t s = 0; s < exact.size(); ++s) {
      EXPECT_TRUE(torch::equal(same[s], exact[s])) << "stage " << s;
      EXPECT_EQ(fast[s].scalar_type(), torch::kFloat32);
      EXPECT_EQ(fast[s].sizes(), exact[s].sizes());
      const double scale = exact[s].abs().max().item<double>();
      const double worst = (fast[s] - exact[s]).abs().max().item<double>();
      EXPECT_GT(worst, 0.0) << "stage " << s;
      EXPECT_LT(worst, 5e-2 * scale) << "stage " << s;
    }
  }
  EXPECT_EQ(error_of([&] {
              tokenizer.encoder_feature_values(torch::zeros({1, 3, 40, 72}), 3,
                                               wmfc::InferencePrecision::kBFloat16);
            }),
            "native tokenizer features: image size 72x40 (width x height) is not divisible by 16; "
            "use a resolution whose width and height are multiples of 16, e.g. 80x48");
}

TEST(NativeTokenizer, OverfitsATinyBatch) {
  // The architecture can be fitted: a short Adam loop on four images cuts the loss 10x.
  NativeAutoencoder model = seeded(small(), 3);
  const torch::Tensor images =
      torch::cat({pattern_images(2, 32, 32), pattern_images(2, 32, 32).flip(3)});
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(3e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 150; ++step) {
    const torch::Tensor loss = torch::mse_loss(model(images).reconstruction, images);
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
  }
  EXPECT_LT(last, first / 10) << "first " << first << " last " << last;
}

TEST(NativeTokenizer, IsFrozenButPassesGradientsToInputs) {
  NativeTokenizer tokenizer(seeded(small(), 0));
  ASSERT_FALSE(tokenizer.model()->parameters().empty());
  for (const auto& p : tokenizer.model()->parameters())
    EXPECT_FALSE(p.requires_grad());
  EXPECT_FALSE(tokenizer.model()->is_training());
  const torch::Tensor z = torch::randn({1, 16, 1, 2}, torch::requires_grad());
  tokenizer.decode(z).sum().backward();
  ASSERT_TRUE(z.grad().defined());
  EXPECT_GT(z.grad().abs().sum().item<double>(), 0.0);
}

TEST(NativeTokenizer, CheckpointRoundTripIsBitIdentical) {
  TempDir dir;
  const auto file = dir.path / "tok" / "tokenizer.pt";
  NativeAutoencoder model = seeded(small(), 5);
  wmfc::save_native_tokenizer(model, file, "test run");
  NativeTokenizer original(model);

  const auto info = wmfc::read_tokenizer_checkpoint_info(file);
  EXPECT_EQ(info.format_version, wmfc::kTokenizerCheckpointVersion);
  EXPECT_EQ(info.backend, "native");
  EXPECT_EQ(info.architecture, small());
  EXPECT_EQ(info.content_hash, original.content_hash());
  EXPECT_EQ(info.metadata, "test run");

  wmfc::TokenizerOptions options;
  options.checkpoint = file;
  options.native = small();
  const auto loaded = wmfc::load_tokenizer(options);
  EXPECT_EQ(loaded->backend(), "native");
  EXPECT_EQ(loaded->content_hash(), original.content_hash());
  EXPECT_EQ(loaded->content_hash().size(), 16u);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = pattern_images(2, 32, 48);
  const torch::Tensor z = original.encode(x);
  EXPECT_TRUE(torch::equal(loaded->encode(x), z));
  EXPECT_TRUE(torch::equal(loaded->decode(z), original.decode(z)));
  for (const auto& p : dynamic_cast<NativeTokenizer&>(*loaded).model()->parameters()) {
    EXPECT_FALSE(p.requires_grad());
  }
}

TEST(NativeTokenizer, ContentHashFollowsWeightsAndArchitecture) {
  NativeAutoencoder a = seeded(small(), 5);
  const std::string hash = wmfc::native_content_hash(a);
  EXPECT_EQ(wmfc::native_content_hash(seeded(small(), 5)), hash);
  EXPECT_NE(wmfc::native_content_hash(seeded(small(), 6)), hash);
  {
    torch::NoGradGuard no_grad;
    a->decoder->conv_out->bias[0].add_(1e-3);
  }
  EXPECT_NE(wmfc::native_content_hash(a), hash);
}

TEST(NativeTokenizer, RefusesAnotherArchitecture) {
  TempDir dir;
  const auto file = dir.path / "tokenizer.pt";
  wmfc::save_native_tokenizer(seeded(small(), 0), file);
  const auto other = NativeAutoencoderOptions().widths({16, 24, 32}).blocks({1, 1, 2});
  EXPECT_EQ(
      error_of([&] { wmfc::load_native_autoencoder(file, other); }),
      file.string() +
          ": tokenizer checkpoint of another architecture: it holds "
          "{\"blocks\":[1,1,1],\"haar_levels\":2,\"latent_channels\":16,\"widths\":[16,24,32]}"
          ", the configuration asks for "
          "{\"blocks\":[1,1,2],\"haar_levels\":2,\"latent_channels\":16,\"widths\":[16,24,32]}"
          " (tokenizer.native)");
}

TEST(NativeTokenizer, RefusesNewerFormatCorruptAndMissingFiles) {
  TempDir dir;
  const auto newer = dir.path / "newer.pt";
  torch::serialize::OutputArchive archive;
  archive.write("kind", c10::IValue(std::string("wmfc-tokenizer")));
  archive.write("format_version", c10::IValue(std::int64_t{2}));
  archive.save_to(newer.string());
  EXPECT_EQ(
      error_of([&] { wmfc::load_native_autoencoder(newer, small()); }),
      newer.string() + ": tokenizer checkpoint format version 2 is newer than this wmfc reads (1)");

  const auto garbage = dir.write("garbage.pt", "not a zip archive");
  EXPECT_EQ(error_of([&] {
              wmfc::load_native_autoencoder(garbage, small());
            }).rfind(garbage.string() + ": not a readable wmfc tokenizer checkpoint: ", 0),
            0u);
  const auto missing = dir.path / "missing.pt";
  EXPECT_EQ(error_of([&] { wmfc::load_native_autoencoder(missing, small()); }),
            missing.string() +
                ": tokenizer checkpoint not found (train one with `wmfc tokenizer train`)");
}

TEST(NativeTokenizer, OptionsFromConfigAndCosmosBackend) {
  auto config = wmfc::Config::parse(
      "tokenizer:\n  backend: native\n  checkpoint: tok.pt\n  native:\n    latent_channels: 8\n"
      "    widths: [16, 32, 48]\n    blocks: [0, 1, 2]\n",
      "t.yaml");
  const auto o = wmfc::tokenizer_options_from(config.root().child("tokenizer"));
  EXPECT_EQ(o.native,
            NativeAutoencoderOptions().latent_channels(8).widths({16, 32, 48}).blocks({0, 1, 2}));
  EXPECT_NO_THROW(config.root().reject_unknown());

  auto bad = wmfc::Config::parse("tokenizer:\n  native:\n    widths: [16, 32]\n", "t.yaml");
  EXPECT_EQ(error_of([&] { wmfc::tokenizer_options_from(bad.root().child("tokenizer")); }),
            "t.yaml:3: tokenizer.native.widths: must list 3 widths (stages at H/4, H/8, H/16), got "
            "[16,32]");

  wmfc::TokenizerOptions cosmos;  // the cosmos backend without its weights key
  cosmos.backend = "cosmos";
  EXPECT_THROW(wmfc::load_tokenizer(cosmos), wmfc::ConfigError);
  EXPECT_EQ(error_of([&] {
              wmfc::load_tokenizer(cosmos);
            }).rfind("tokenizer.cosmos.weights: missing: tokenizer.backend: cosmos needs", 0),
            0u);
}
