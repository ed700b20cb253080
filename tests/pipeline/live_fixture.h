// A complete, tiny, untrained detector on disk for the `wmfc monitor` / `wmfc serve` tests:
// a native tokenizer checkpoint, the success and failure runs' best.pt written by the Trainer,
// the experiment config, and bands.json files with chosen thresholds — everything
// `wmfc calibrate` would leave, in a second instead of minutes. Scores of a video through the
// offline (`wmfc eval`) path give the decisions the binary must reproduce.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "calibration/bands.h"
#include "core/tensor.h"
#include "core/video.h"
#include "eval/decision.h"
#include "models/checkpoint.h"
#include "models/native_tokenizer.h"
#include "pipeline/detector.h"
#include "pipeline/experiment.h"
#include "tests/core/test_util.h"
#include "tests/eval/live_frames.h"
#include "training/trainer.h"
#include "training/world_model_task.h"

namespace wmfc::test {
namespace fs = std::filesystem;

constexpr const char* kMetric = "latent_pred_error";

// Runs the world model on random latents for one step, so that best.pt is a real checkpoint.
class OneStepTask : public TrainingTask {
 public:
  explicit OneStepTask(WorldModel model) : model_(std::move(model)) {
    z_ = torch::randn({2, model_->options.latent_channels(), 2, 4});
  }
  torch::nn::Module& module() override { return *model_; }
  std::int64_t size(Phase) const override { return 2; }
  Batch load(Phase, const std::vector<std::int64_t>& indices) const override {
    Batch b;
    b.tensors["z"] = z_.index_select(0, torch::tensor(indices));
    b.size = static_cast<std::int64_t>(indices.size());
    return b;
  }
  StepLoss loss(const Batch& b, Phase) override {
    const torch::Tensor l = model_(b.at("z")).next_latent.pow(2).mean();
    return {l, {{"latent", l}}};
  }
  std::string describe() const override { return "one step"; }
  void to(torch::Device) override {}

 private:
  WorldModel model_;
  torch::Tensor z_;
};

struct LiveFixture {
  TempDir tmp;
  fs::path dir = tmp.path;
  fs::path config;  // the experiment (absolute paths)
  wmfc::Experiment experiment;
  wmfc::DetectorModels models;

  LiveFixture() {
    torch::manual_seed(5);
    NativeAutoencoderOptions native;
    native.latent_channels(4).widths({8, 8, 8}).blocks({1, 1, 1});
    save_native_tokenizer(NativeAutoencoder(native), dir / "tok/tokenizer.pt", "live fixture");
    const std::string yaml = fmt::format(
        "seed: 0\n"
        "data:\n  manifest: {0}/manifest.yaml\n  resolution: [64, 32]\n  skip: 1\n"
        "  trim_frames: 0\n"
        "cache:\n  dir: {0}/cache\n"
        "tokenizer:\n  backend: native\n  checkpoint: {0}/tok/tokenizer.pt\n"
        "  native: {{latent_channels: 4, widths: [8, 8, 8], blocks: [1, 1, 1]}}\n"
        "world_model: {{width: 8, depth: 1, bottleneck_width: 8, history: 1, residual: true}}\n"
        "calibration:\n  success_run: {0}/success\n  failure_run: {0}/failure\n"
        "  bands: {0}/bands.json\n  metrics: [latent_pred_error]\n",
        dir.string());
    config = tmp.write("experiment.yaml", yaml);
    experiment = wmfc::load_experiment(config, {});
    const auto tokenizer = load_tokenizer(experiment.tokenizer);
    int seed = 11;
    for (const char* name : {"success", "failure"}) {
      torch::manual_seed(seed++);
      WorldModel model(experiment.world_model);
      OneStepTask task(model);
      Trainer trainer(
          TrainerOptions()
              .epochs(1)
              .batch_size(2)
              .lr(1e-3)
              .train_workers(1)
              .val_workers(1)
              .architecture(world_model_architecture(experiment.world_model, *tokenizer))
              .resolved_config(std::string("train:\n  class: ") + name + "\n"));
      trainer.fit(task);
      fs::create_directories(dir / name);
      trainer.save_checkpoint(dir / name / "best.pt");
    }
    models = wmfc::load_detector_models(experiment, {kMetric});
  }

  // bands.json whose thresholds at q = 0.9 are η_s and η_f (nine equal calibration scores).
  fs::path write_bands(const std::string& name, double eta_success, double eta_failure) const {
    return write_bands_of(name, {kMetric}, experiment.config.resolved_yaml(), eta_success,
                          eta_failure);
  }

  // The same with bands of latent_pred_error and latent_std, recording an experiment whose
  // eval.detector is `combination` of them: the detector monitor decides by default.
  fs::path write_combination_bands(const std::string& name, const std::string& combination,
                                   double eta_success, double eta_failure) const {
    const wmfc::Experiment e = wmfc::load_experiment(
        config, {"eval.combinations=[" + combination + "]", "eval.detector=" + combination});
    return write_bands_of(name, {kMetric, "latent_std"}, e.config.resolved_yaml(), eta_success,
                          eta_failure);
  }

  fs::path write_bands_of(const std::string& name, const std::vector<std::string>& metrics,
                          const std::string& recorded_experiment, double eta_success,
                          double eta_failure) const {
    Bands bands;
    bands.quantiles = {0.9};
    bands.provenance = models.provenance;
    bands.experiment = recorded_experiment;
    for (auto [mb, eta] :
         {std::pair{&bands.success, eta_success}, std::pair{&bands.failure, eta_failure}}) {
      std::vector<std::pair<std::string, double>> scores;
      for (int i = 0; i < 9; ++i)
        scores.emplace_back("calib" + std::to_string(i), eta);
      mb->calibration = "live fixture";
      mb->stats_split = "train";
      for (const std::string& metric : metrics)
        mb->metrics[metric] = make_band(metric, scores, QuantileMethod::kConformal);
    }
    const fs::path file = dir / name;
    wmfc::write_bands(bands, file);
    return file;
  }

  // bands.json whose thresholds lie midway between two of the offline scores of `frames` (the
  // 6th and 7th of the success model's, the 10th and 11th of the failure model's, so the success
  // detector fires within the video): live and offline scores agree to ~1e-7, not bit for bit, and
  // a threshold on a score would make the decision a coin toss. Also the per-pair offline scores
  // and the decision the offline path gives at 10 fps.
  struct MidwayBands {
    fs::path file;
    std::vector<double> success, failure;
    VideoDecision expected;
  };
  MidwayBands write_midway_bands(const std::string& name,
                                 const std::vector<cv::Mat>& frames) const {
    MidwayBands m;
    std::tie(m.success, m.failure) = offline_scores(frames);
    std::vector<double> s = m.success, f = m.failure;
    std::sort(s.begin(), s.end());
    std::sort(f.begin(), f.end());
    m.file = write_bands(name, (s[5] + s[6]) / 2, (f[9] + f[10]) / 2);
    const Bands read = read_bands(m.file);
    const DecisionFunction function(
        {read.band(VideoClass::kSuccess, kMetric), read.band(VideoClass::kFailure, kMetric)}, 0.9);
    m.expected = function.decide({m.success, m.failure}, PairTiming{10.0, 1});
    return m;
  }

  // Per-pair scores of `frames` (source frames, any size) through the offline path: resized as
  // read_video does, encoded in one batch, PairScorer::score_video.
  std::pair<std::vector<double>, std::vector<double>> offline_scores(
      const std::vector<cv::Mat>& frames) const {
    torch::NoGradGuard no_grad;
    std::vector<cv::Mat> resized;
    for (const cv::Mat& f : frames)
      resized.push_back(compress_frame(f, experiment.data.width, experiment.data.height));
    const torch::Tensor latents = models.tokenizer->encode(bytes_to_unit(frames_to_bytes(resized)));
    return {models.success->score_video(latents, {}, {}).at(kMetric),
            models.failure->score_video(latents, {}, {}).at(kMetric)};
  }
};

inline std::vector<cv::Mat> fixture_frames(int n, int width = 96, int height = 48) {
  return moving_bar_frames(n, width, height);
}

// The JSON objects of the lines of `text` that parse as JSON objects.
inline std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line.front() != '{') continue;
    out.push_back(nlohmann::json::parse(line));
  }
  return out;
}

// `lines` without the field that measures wall-clock time (latency_ms): what two runs on the
// same frames must agree on.
inline std::vector<nlohmann::json> without_latency(std::vector<nlohmann::json> lines) {
  for (nlohmann::json& j : lines)
    j.erase("latency_ms");
  return lines;
}

// `frames` as lossless PNG files 0000.png, 0001.png, … in `folder` (created).
inline void write_png_frames(const std::vector<cv::Mat>& frames, const fs::path& folder) {
  fs::create_directories(folder);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%04zu.png", i);
    ASSERT_TRUE(cv::imwrite((folder / name).string(), frames[i])) << folder / name;
  }
}

inline std::string read_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace wmfc::test
