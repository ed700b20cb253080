#include "eval/inspection_engine.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <utility>

#include "calibration/frame_stats.h"
#include "calibration/scores.h"
#include "calibration/statistics.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/tensor.h"
#include "core/video.h"

namespace wmfc {

struct InspectionEngine::Kept {
  std::deque<torch::Tensor> latents;  // [C,h,w], the newest last
  torch::Tensor frame;                // the newest kept frame, [1,3,H,W] uint8 RGB
  std::deque<double> readings;        // the reader's per-frame score of the newest kept frames
};

namespace {

// Milliseconds since the previous call (or construction): consecutive stages of one pair.
class StageClock {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace

const char* live_state_name(const std::optional<VideoClass>& decided) {
  return decided ? to_string(*decided) : "pending";
}

Decider::Decider(DecisionFunction function)
    : single_(std::make_shared<const DecisionFunction>(std::move(function))),
      metrics_{single_->metric()} {}

Decider::Decider(CombinedDecisionFunction combination)
    : combined_(std::make_shared<const CombinedDecisionFunction>(std::move(combination))),
      metrics_(combined_->combination().metrics) {}

const std::string& Decider::key() const {
  return combined_ ? combined_->key() : single_->metric();
}

double Decider::quantile() const {
  return combined_ ? combined_->quantile() : single_->quantile();
}

const DecisionFunction& Decider::function(std::size_t i) const {
  return combined_ ? combined_->functions().at(i) : *single_;
}

InspectionEngine::InspectionEngine(std::shared_ptr<Tokenizer> tokenizer,
                                   PerClass<std::shared_ptr<const PairScorer>> scorers,
                                   Decider decider, InspectionOptions options)
    : tokenizer_(std::move(tokenizer)),
      scorers_(std::move(scorers)),
      decider_(std::move(decider)),
      options_(options),
      kept_(std::make_shared<Kept>()) {
  check_tokenizer_size(options_.height, options_.width, "live classifier");
  if (decider_.combined()) {
    running_combined_ =
        std::make_unique<RunningCombination>(decider_.combination(), options_.timing);
  } else {
    running_ = std::make_unique<RunningDecision>(decider_.function(0), options_.timing);
  }
}

const VideoDecision& InspectionEngine::current() const {
  return running_ ? running_->current() : running_combined_->current();
}

bool InspectionEngine::decided() const {
  return running_ ? running_->decided() : running_combined_->decided();
}

std::optional<InspectionUpdate> InspectionEngine::push(const cv::Mat& frame) {
  if (frame.empty() || frame.type() != CV_8UC3) {
    throw DataError("frame " + std::to_string(frames_seen_) +
                    ": expected an 8-bit 3-channel image, got " +
                    (frame.empty() ? std::string("an empty image")
                                   : "OpenCV type " + std::to_string(frame.type())));
  }
  check_frame_size(frame, "frame " + std::to_string(frames_seen_));
  const std::int64_t index = frames_seen_++;
  if ((index - skip_origin_) % options_.timing.skip != 0) return std::nullopt;

  torch::NoGradGuard no_grad;
  StageClock clock;
  PairStageTimes stages;
  const cv::Mat resized = frame.cols == options_.width && frame.rows == options_.height
                              ? frame
                              : compress_frame(frame, options_.width, options_.height);
  const torch::Tensor bytes = frames_to_bytes({resized});
  const torch::Tensor unit = bytes_to_unit(bytes).to(tokenizer_->device());
  stages.prepare = clock.lap();
  const torch::Tensor latent = tokenizer_->encode(unit).to(torch::kCPU).squeeze(0);
  stages.encode = clock.lap();
  Kept& kept = *kept_;
  const torch::Tensor previous_frame = kept.frame;
  kept.latents.push_back(latent);
  kept.frame = bytes;
  const PairScorer& first = *scorers_[kModelClasses.front()];
  bool needs_frames = false, needs_frame_features = false, needs_readings = false;
  std::int64_t history = 0;
  for (const auto& [c, scorer] : scorers_) {
    needs_frames = needs_frames || scorer->needs_frames();
    needs_frame_features = needs_frame_features || scorer->needs_frame_features();
    needs_readings = needs_readings || scorer->needs_readings();
    history = std::max(history, scorer->history());
  }
  // Enough latents for every model's history and the latent_std window.
  const std::size_t keep =
      static_cast<std::size_t>(std::max(history, first.latent_std_window()) + 1);
  while (kept.latents.size() > keep)
    kept.latents.pop_front();
  if (needs_readings) {
    // The frames of latent_std's window, as windowed_reader_scores averages them offline; at the
    // camera's resolution or the models' (calibration.reader_resolution).
    kept.readings.push_back(
        first.reader_resolution() == ReaderResolution::kSource
            ? reader_scores(std::vector<cv::Mat>{frame}, first.reader_rim()).front()
            : reader_scores(bytes, first.reader_rim()).front());
    while (static_cast<std::int64_t>(kept.readings.size()) > first.latent_std_window())
      kept.readings.pop_front();
  }
  if (!previous_frame.defined()) return std::nullopt;

  // The pair (previous kept frame, this frame), exactly as score_video builds it.
  const torch::Tensor window =
      torch::stack(std::vector<torch::Tensor>(kept.latents.begin(), kept.latents.end()));
  const std::int64_t last = window.size(0) - 1;  // z_{t+1}
  PairBatch batch = first.pair_batch(window, last - 1, last);
  if (needs_frames) {
    batch.current_frame = bytes_to_unit(previous_frame);
    batch.next_frame = bytes_to_unit(bytes);
  }
  if (needs_frame_features) batch.next_frame_features = frame_stats_features({resized});
  const std::int64_t w = first.latent_std_window();
  const std::int64_t n = std::min<std::int64_t>(w, window.size(0));
  batch.latent_std = {latent_std_scores(window.slice(0, window.size(0) - n), w).back()};
  if (needs_readings) {
    batch.reader = {windowed_reader_scores({kept.readings.begin(), kept.readings.end()},
                                           first.latent_std_window())
                        .back()};
  }

  stages.prepare += clock.lap();  // the pair's batch is preparation too

  const std::vector<std::string>& metrics = decider_.metrics();
  std::vector<PerClass<double>> scores(metrics.size());
  std::int64_t batch_history = first.history();
  for (const auto& [c, scorer] : scorers_) {
    if (scorer->history() != batch_history) {  // the history of this model's own length
      batch.history = scorer->pair_batch(window, last - 1, last).history;
      batch_history = scorer->history();
    }
    const PairScores pair = scorer->score_pairs(batch);
    for (std::size_t i = 0; i < metrics.size(); ++i)
      scores[i][c] = pair.at(metrics[i]).at(0);
    stages.score[c] = clock.lap();
  }
  if (running_) {
    running_->push(scores.front());
  } else {
    running_combined_->push(scores);
  }
  ++pairs_;
  last_metric_scores_.clear();
  for (std::size_t i = 0; i < metrics.size(); ++i) {
    last_metric_scores_.emplace_back(
        metrics[i], running_ ? running_->banded() : running_combined_->metric(i).banded());
  }
  if (running_) {
    last_scores_ = running_->banded();
  } else {
    for (auto [c, s] : last_scores_)
      s = current().classes[c].score;
  }
  InspectionUpdate u = update();
  stages.decide = clock.lap();
  u.stages = stages;
  return u;
}

void InspectionEngine::restart_pairs() {
  kept_ = std::make_shared<Kept>();
  skip_origin_ = frames_seen_;
}

InspectionUpdate InspectionEngine::update() const {
  InspectionUpdate u;
  u.decision = current();
  u.pair = u.decision.pairs - 1;
  u.frame = options_.timing.frame_of_pair(u.pair);
  u.seconds = options_.timing.seconds_of_pair(u.pair);
  u.scores = last_scores_;
  u.metric_scores = last_metric_scores_;
  std::optional<VideoClass> decided;
  if (this->decided()) decided = u.decision.at_end;
  u.state = live_state_name(decided);
  if (decided) u.action = action_for(*decided);
  return u;
}

InspectionUpdate InspectionEngine::finish() const {
  if (pairs_ == 0) {
    throw DataError("live classification needs at least two kept frames, got " +
                    std::to_string(kept_->latents.size()));
  }
  InspectionUpdate u = update();
  u.state = to_string(u.decision.at_end);
  u.action = action_for(u.decision.at_end);
  return u;
}

}  // namespace wmfc
