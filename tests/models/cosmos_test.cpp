// The Cosmos-0.1-Tokenizer-CI16x16 port against its reference (NVIDIA/Cosmos-Tokenizer), with the
// fixtures scripts/make_cosmos_fixtures.py wrote from it: the full parameter list, and a
// reduced-width model of the same structure with seeded random weights and the reference's
// patcher output, latent and reconstruction for a seeded input, in float64 and float32.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/config.h"
#include "core/errors.h"
#include "models/cosmos_tokenizer.h"
#include "models/haar.h"
#include "models/tensor_file.h"
#include "models/tokenizer_factory.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

fs::path data(const std::string& name) {
  return fs::path(WMFC_SOURCE_DIR) / "tests" / "models" / "data" / name;
}

const wmfc::TensorFile& golden() {
  static const wmfc::TensorFile file =
      wmfc::read_tensor_file(data("cosmos_reduced_golden.safetensors"));
  return file;
}

torch::Tensor golden_tensor(const std::string& name) {
  return golden().tensors.at(name);
}

wmfc::CosmosOptions reduced_options() {
  return wmfc::CosmosOptions().channels(32).channels_mult({1, 1, 2});
}

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  EXPECT_EQ(a.sizes(), b.sizes());
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

// The reduced model's weights file rewritten with `edit` applied to its tensors.
fs::path edited_weights(const TempDir& dir, const std::function<void(wmfc::TensorFile&)>& edit) {
  wmfc::TensorFile file = wmfc::read_tensor_file(data("cosmos_reduced_weights.safetensors"));
  edit(file);
  const fs::path out = dir.path / "edited.safetensors";
  wmfc::write_tensor_file(out, file);
  return out;
}

}  // namespace

TEST(Cosmos, ParameterListIsTheReferences) {
  std::ifstream in(data("cosmos_ci16x16_parameters.txt"));
  ASSERT_TRUE(in) << "fixture missing";
  std::string line;
  std::vector<std::pair<std::string, std::string>> reference;
  std::int64_t reference_encoder = 0, reference_decoder = 0;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string name, shape;
    fields >> name >> shape;
    if (name == "#" && shape == "encoder") {
      std::string word;
      fields >> reference_encoder >> word >> reference_decoder;
    } else if (name != "#") {
      reference.emplace_back(name, shape);
    }
  }
  wmfc::CosmosAutoencoder model;  // the defaults: CI16x16
  std::vector<std::pair<std::string, std::string>> ours;
  std::int64_t encoder = 0, decoder = 0;
  for (const auto& p : model->named_parameters()) {
    std::string shape;
    for (auto s : p.value().sizes())
      shape += (shape.empty() ? "" : ",") + std::to_string(s);
    ours.emplace_back(p.key(), shape);
    const bool decoding = p.key().rfind("decoder.", 0) == 0 || p.key().rfind("post_quant", 0) == 0;
    (decoding ? decoder : encoder) += p.value().numel();
  }
  EXPECT_EQ(reference.size(), 202u);
  EXPECT_EQ(ours, reference);  // names, shapes and the reference's order
  EXPECT_EQ(reference_encoder, 33513632);
  EXPECT_EQ(reference_decoder, 47995456);
  EXPECT_EQ(encoder, reference_encoder);
  EXPECT_EQ(decoder, reference_decoder);
  EXPECT_EQ(wmfc::cosmos_architecture_name(model->options), "Cosmos-0.1-Tokenizer-CI16x16");
}

TEST(Cosmos, PatcherMatchesTheReference) {
  const torch::Tensor input = golden_tensor("input");
  EXPECT_LT(max_abs_diff(wmfc::cosmos_patch(input), golden_tensor("patched")), 1e-12);
  EXPECT_LT(
      max_abs_diff(wmfc::cosmos_patch(input.to(torch::kFloat32)), golden_tensor("patched_f32")),
      1e-6);
  // Its inverse (the reference's unpatcher) restores the input up to the reference's float32
  // filter taps s: each level of the round trip scales by 2s² (decode's golden test checks the
  // unpatcher against the reference itself).
  const double s = static_cast<float>(M_SQRT1_2);
  const double round_trip = std::pow(2 * s * s, 4);
  EXPECT_NE(round_trip, 1.0);
  EXPECT_LT(max_abs_diff(wmfc::cosmos_unpatch(golden_tensor("patched")), input * round_trip),
            1e-12);
  const torch::Tensor back = wmfc::cosmos_unpatch(golden_tensor("patched_f32"));
  EXPECT_EQ(back.scalar_type(), torch::kFloat32);
  EXPECT_LT(max_abs_diff(back, input), 1e-6);
  // The LL band of both levels at channel 0 (red): about the 4x4 block's sum / 16.
  const torch::Tensor block =
      input.index({0, 0, torch::indexing::Slice(0, 4), torch::indexing::Slice(0, 4)});
  EXPECT_NEAR(wmfc::cosmos_patch(input)[0][0][0][0].item<double>(), block.sum().item<double>() / 16,
              1e-7);
}

TEST(Cosmos, ReducedModelMatchesTheReferenceInFloat64) {
  wmfc::CosmosAutoencoder model =
      wmfc::load_cosmos_weights(data("cosmos_reduced_weights.safetensors"));
  EXPECT_EQ(model->options, reduced_options());
  model->to(torch::kFloat64);
  model->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor latent = model->encode(golden_tensor("input"));
  EXPECT_EQ(latent.sizes(), (std::vector<std::int64_t>{2, 16, 2, 3}));
  EXPECT_GT(golden_tensor("latent").abs().max().item<double>(), 0.1);  // not a degenerate answer
  EXPECT_LT(max_abs_diff(latent, golden_tensor("latent")), 1e-10);
  const torch::Tensor reconstruction = model->decode(golden_tensor("latent"));
  EXPECT_GT(golden_tensor("reconstruction").abs().max().item<double>(), 0.1);
  EXPECT_LT(max_abs_diff(reconstruction, golden_tensor("reconstruction")), 1e-10);
}

TEST(Cosmos, ReducedModelMatchesTheReferenceInFloat32) {
  wmfc::CosmosTokenizer tokenizer(
      wmfc::load_cosmos_weights(data("cosmos_reduced_weights.safetensors")));
  torch::NoGradGuard no_grad;
  const torch::Tensor latent = tokenizer.encode(golden_tensor("input").to(torch::kFloat32));
  EXPECT_EQ(latent.scalar_type(), torch::kFloat32);
  EXPECT_LT(max_abs_diff(latent, golden_tensor("latent_f32")), 1e-4);
  const torch::Tensor reconstruction = tokenizer.decode(golden_tensor("latent_f32"));
  EXPECT_LT(max_abs_diff(reconstruction, golden_tensor("reconstruction_f32")), 1e-4);
  // decode_values: float32 the same values; bfloat16 within its resolution.
  EXPECT_LT(max_abs_diff(tokenizer.decode_values(golden_tensor("latent_f32"),
                                                 wmfc::InferencePrecision::kFloat32),
                         reconstruction),
            1e-6);
  const torch::Tensor bf16 =
      tokenizer.decode_values(golden_tensor("latent_f32"), wmfc::InferencePrecision::kBFloat16);
  EXPECT_EQ(bf16.scalar_type(), torch::kFloat32);
  const double scale = reconstruction.abs().max().item<double>();
  const double bf16_error = max_abs_diff(bf16, reconstruction);
  EXPECT_LT(bf16_error, 0.1 * scale);
  EXPECT_GT(bf16_error, 0.0);  // it did run in bfloat16
}

TEST(Cosmos, TokenizerInterface) {
  wmfc::CosmosTokenizer tokenizer(
      wmfc::load_cosmos_weights(data("cosmos_reduced_weights.safetensors")));
  EXPECT_EQ(tokenizer.backend(), "cosmos");
  EXPECT_EQ(tokenizer.content_hash().size(), 16u);
  EXPECT_NE(tokenizer.description().find("Cosmos continuous image tokenizer {\"channels\":32"),
            std::string::npos);
  const wmfc::LatentShape shape = tokenizer.latent_shape(144, 256);
  EXPECT_EQ(shape.channels, 16);
  EXPECT_EQ(shape.height, 9);
  EXPECT_EQ(shape.width, 16);
  EXPECT_EQ(tokenizer.encoder_stages(), 3);
  EXPECT_EQ(tokenizer.feature_multiple(1), 4);
  EXPECT_EQ(tokenizer.feature_multiple(3), 16);
  const torch::Tensor images = golden_tensor("input").to(torch::kFloat32);
  const auto features = tokenizer.encoder_features(images, 3);
  ASSERT_EQ(features.size(), 3u);
  EXPECT_EQ(features[0].sizes(), (std::vector<std::int64_t>{2, 32, 8, 12}));
  EXPECT_EQ(features[1].sizes(), (std::vector<std::int64_t>{2, 32, 4, 6}));
  EXPECT_EQ(features[2].sizes(), (std::vector<std::int64_t>{2, 64, 2, 3}));
  const auto bf16 =
      tokenizer.encoder_feature_values(images, 2, wmfc::InferencePrecision::kBFloat16);
  ASSERT_EQ(bf16.size(), 2u);
  EXPECT_LT(max_abs_diff(bf16[1], features[1]), 0.1 * features[1].abs().max().item<double>());
  // Gradients reach the decoder's input (the world model trains through the frozen decoder).
  torch::Tensor latent = golden_tensor("latent_f32").clone().requires_grad_(true);
  tokenizer.decode(latent).square().sum().backward();
  EXPECT_GT(latent.grad().abs().sum().item<double>(), 0.0);
  EXPECT_EQ(error_of([&] {
              tokenizer.encode(torch::zeros({1, 3, 40, 48}));
            }),
            "cosmos tokenizer: image size 48x40 (width x height) is not divisible by 16; use a "
            "resolution whose width and height are multiples of 16, e.g. 48x48");
}

TEST(Cosmos, WeightsRoundTripAndHash) {
  TempDir dir;
  torch::manual_seed(3);
  wmfc::CosmosAutoencoder model(reduced_options());
  wmfc::save_cosmos_weights(model, dir.path / "w.safetensors", "test");
  wmfc::CosmosAutoencoder back = wmfc::load_cosmos_weights(dir.path / "w.safetensors");
  EXPECT_EQ(wmfc::cosmos_content_hash(back), wmfc::cosmos_content_hash(model));
  const auto original = model->named_parameters();
  for (const auto& p : back->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), original[p.key()])) << p.key();
  const wmfc::TensorFile file = wmfc::read_tensor_file(dir.path / "w.safetensors");
  EXPECT_EQ(file.metadata.at("format"), "wmfc-cosmos-weights");
  EXPECT_EQ(
      file.metadata.at("architecture"),
      "{\"channels\":32,\"channels_mult\":[1,1,2],\"latent_channels\":16,\"num_res_blocks\":2,"
      "\"patch_size\":4,\"spatial_compression\":16,\"z_channels\":16}");
  EXPECT_EQ(file.tensors.at("encoder.conv_in.weight").scalar_type(), torch::kFloat32);
  // Other weights, another hash.
  torch::manual_seed(4);
  EXPECT_NE(wmfc::cosmos_content_hash(wmfc::CosmosAutoencoder(reduced_options())),
            wmfc::cosmos_content_hash(model));
}

TEST(Cosmos, StrictLoadingNamesTheFileAndTheFirstMismatch) {
  TempDir dir;
  const std::string prefix =
      ": Cosmos weights do not fit Cosmos continuous image tokenizer "
      "{\"channels\":32,\"channels_mult\":[1,1,2],\"latent_channels\":16,"
      "\"num_res_blocks\":2,\"patch_size\":4,\"spatial_compression\":16,"
      "\"z_channels\":16}: ";
  fs::path file = edited_weights(dir, [](wmfc::TensorFile& f) {
    f.tensors.erase("decoder.up.1.block.0.norm1.bias");
    f.tensors.erase("post_quant_conv.weight");
  });
  EXPECT_EQ(error_of([&] { wmfc::load_cosmos_weights(file); }),
            file.string() + prefix + "tensor 'decoder.up.1.block.0.norm1.bias' is missing");
  file = edited_weights(dir, [](wmfc::TensorFile& f) {
    f.tensors["encoder.conv_in.weight"] = torch::zeros({32, 12, 3, 3});
  });
  EXPECT_EQ(
      error_of([&] { wmfc::load_cosmos_weights(file); }),
      file.string() + prefix +
          "tensor 'encoder.conv_in.weight' has shape [32, 12, 3, 3], expected [32, 48, 3, 3]");
  file = edited_weights(
      dir, [](wmfc::TensorFile& f) { f.tensors["encoder.patcher.wavelets"] = torch::ones({2}); });
  EXPECT_EQ(error_of([&] { wmfc::load_cosmos_weights(file); }),
            file.string() + prefix + "unexpected tensor 'encoder.patcher.wavelets' (shape [2])");
  file = edited_weights(dir, [](wmfc::TensorFile& f) { f.metadata["format_version"] = "2"; });
  EXPECT_THROW(wmfc::load_cosmos_weights(file), wmfc::DataError);
  EXPECT_NE(error_of([&] { wmfc::load_cosmos_weights(file); }).find("format version 2"),
            std::string::npos);
  file = edited_weights(dir, [](wmfc::TensorFile& f) { f.metadata["format"] = "other"; });
  EXPECT_EQ(error_of([&] { wmfc::load_cosmos_weights(file); }),
            file.string() +
                ": not a wmfc Cosmos weights file (format 'other', expected "
                "'wmfc-cosmos-weights')");
  EXPECT_EQ(error_of([&] { wmfc::load_cosmos_weights(dir.path / "absent.safetensors"); }),
            (dir.path / "absent.safetensors").string() +
                ": Cosmos weights file not found (write it from NVIDIA's encoder.jit and "
                "decoder.jit with scripts/convert_cosmos.py, docs/models.md)");
}

TEST(Cosmos, TensorFileRefusesDamage) {
  TempDir dir;
  const std::string bytes = [] {
    std::ifstream in(data("cosmos_reduced_weights.safetensors"), std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  const fs::path cut = dir.path / "cut.safetensors";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  const std::string error = error_of([&] { wmfc::read_tensor_file(cut); });
  EXPECT_EQ(error.rfind(cut.string() + ": not a readable tensor file: tensor '", 0), 0u) << error;
  EXPECT_NE(error.find("do not hold"), std::string::npos) << error;
  const fs::path tiny = dir.path / "tiny.safetensors";
  std::ofstream(tiny, std::ios::binary) << "abc";
  EXPECT_EQ(error_of([&] { wmfc::read_tensor_file(tiny); }),
            tiny.string() + ": not a readable tensor file: shorter than its 8-byte header length");
}

TEST(Cosmos, FactoryNeedsTheWeightsKey) {
  wmfc::TokenizerOptions options;
  options.backend = "cosmos";
  EXPECT_THROW(wmfc::load_tokenizer(options), wmfc::ConfigError);
  EXPECT_EQ(error_of([&] { wmfc::load_tokenizer(options); }),
            "tokenizer.cosmos.weights: missing: tokenizer.backend: cosmos needs the weights of "
            "Cosmos-0.1-Tokenizer-CI16x16 in wmfc's format; make the file from NVIDIA's "
            "encoder.jit and decoder.jit with `python3 scripts/convert_cosmos.py encoder.jit "
            "decoder.jit cosmos_ci16x16.safetensors` and set tokenizer.cosmos.weights to it "
            "(docs/models.md)");
  const auto config =
      wmfc::Config::parse("tokenizer:\n  backend: cosmos\n  cosmos: {weights: " +
                              data("cosmos_reduced_weights.safetensors").string() + "}\n",
                          "test.yaml");
  options = wmfc::tokenizer_options_from(config.root().child("tokenizer"));
  EXPECT_EQ(options.cosmos_weights, data("cosmos_reduced_weights.safetensors"));
  const auto tokenizer = wmfc::load_tokenizer(options);
  EXPECT_EQ(tokenizer->backend(), "cosmos");
  EXPECT_EQ(tokenizer->latent_shape(32, 48).width, 3);
}
