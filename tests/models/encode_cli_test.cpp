// `wmfc encode` end to end: a two-video manifest, a saved tokenizer, a run that encodes and a
// second run that only hits the cache; the cosmos backend encodes with a weights file (the
// reduced random-weight model of tests/models/data) and fails with its clear message without.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <torch/torch.h>

#include <array>
#include <cstdio>

#include <opencv2/core.hpp>

#include "core/video.h"
#include "models/native_tokenizer.h"
#include "tests/cli/run_wmfc.h"
#include "tests/core/test_util.h"

using wmfc::test::run_wmfc;
using wmfc::test::TempDir;

namespace {

struct Fixture {
  TempDir dir;
  Fixture() {
    for (int v = 0; v < 2; ++v) {
      std::vector<cv::Mat> frames(4, cv::Mat(64, 96, CV_8UC3, cv::Scalar(30 + 90 * v, 100, 160)));
      wmfc::write_video(dir.path / "videos" / ("v" + std::to_string(v)), frames, 10);
    }
    dir.write(
        "manifest.yaml",
        "format_version: 1\nvideos:\n"
        "  - {id: v0, path: videos/v0, class: success, split: train, fps: 10, onset_s: 0.1}\n"
        "  - {id: v1, path: videos/v1, class: failure, split: test, fps: 10, onset_s: 0.2}\n");
    torch::manual_seed(0);
    const auto architecture =
        wmfc::NativeAutoencoderOptions().latent_channels(4).widths({8, 8, 8}).blocks({0, 1, 0});
    wmfc::save_native_tokenizer(wmfc::NativeAutoencoder(architecture), dir.path / "tok.pt");
  }
  std::string config(const std::string& backend, const std::string& extra = "") const {
    return dir
        .write("encode.yaml",
               "data: {manifest: manifest.yaml, resolution: [64, 32]}\n"
               "cache: {dir: cache, fp16: true}\n"
               "tokenizer:\n  backend: " +
                   backend +
                   "\n  checkpoint: tok.pt\n"
                   "  native: {latent_channels: 4, widths: [8, 8, 8], blocks: [0, 1, 0]}\n" +
                   extra +
                   "train: {epochs: 3}  # another command's section: not this one's to judge\n")
        .string();
  }
};

}  // namespace

TEST(EncodeCommand, EncodesOnceThenHits) {
  Fixture f;
  const auto first = run_wmfc("--quiet encode --config " + f.config("native"));
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_NE(first.output.find("videos 2: 0 hits, 2 misses, 0 rebuilt"), std::string::npos)
      << first.output;
  EXPECT_NE(first.output.find("encoded 8 frames"), std::string::npos) << first.output;
  const auto second = run_wmfc("--quiet encode --config " + f.config("native"));
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_NE(second.output.find("videos 2: 2 hits, 0 misses, 0 rebuilt"), std::string::npos)
      << second.output;
  EXPECT_NE(second.output.find("encoded 0 frames"), std::string::npos) << second.output;
}

TEST(EncodeCommand, CosmosBackendNeedsItsWeightsFile) {
  Fixture f;
  const auto r = run_wmfc("--quiet encode --config " + f.config("cosmos"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("wmfc: error: tokenizer.cosmos.weights: missing: tokenizer.backend: "
                          "cosmos needs the weights of Cosmos-0.1-Tokenizer-CI16x16"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("scripts/convert_cosmos.py encoder.jit decoder.jit"), std::string::npos)
      << r.output;
}

TEST(EncodeCommand, CosmosBackendEncodesWithAWeightsFile) {
  Fixture f;
  const std::string weights =
      std::string(WMFC_SOURCE_DIR) + "/tests/models/data/cosmos_reduced_weights.safetensors";
  const auto r = run_wmfc("--quiet encode --config " +
                          f.config("cosmos", "  cosmos: {weights: " + weights + "}\n"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("encoded 8 frames"), std::string::npos) << r.output;
}
