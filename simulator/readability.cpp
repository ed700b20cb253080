#include "simulator/readability.h"

#include <algorithm>
#include <cmath>

namespace wmfc::synth {

FrameReading read_frame(const cv::Mat& frame, const FrameTruth& truth,
                        const ReadabilityOptions& options) {
  FrameReading out;
  out.reading = reading::read_gauge(frame, truth.outline, options.reader);
  if (out.reading.readable && !std::isnan(truth.needle_angle_deg)) {
    out.error_deg = reading::angle_difference_deg(out.reading.angle_deg, truth.needle_angle_deg);
    out.correct = out.error_deg <= options.tolerance * truth.scale_sweep_deg;
  }
  return out;
}

int readability_window_start(int frames, int onset_frame, double fps,
                             const ReadabilityOptions& options) {
  const int window = std::max(1, static_cast<int>(std::lround(options.window_s * fps)));
  return std::max({0, onset_frame, frames - window});
}

VideoReadability measure_readability(const std::vector<cv::Mat>& frames,
                                     const std::vector<FrameTruth>& truth, int first,
                                     const ReadabilityOptions& options) {
  VideoReadability out;
  const int n = static_cast<int>(std::min(frames.size(), truth.size()));
  for (int k = std::max(0, first); k < n; ++k) {
    const FrameReading r = read_frame(frames[static_cast<std::size_t>(k)],
                                      truth[static_cast<std::size_t>(k)], options);
    ++out.frames;
    out.correct += r.correct ? 1 : 0;
    if (r.reading.readable && !std::isnan(truth[static_cast<std::size_t>(k)].needle_angle_deg))
      out.errors.push_back(r.error_deg);
    if (k == n - 1) out.last_correct = r.correct;
  }
  return out;
}

bool label_agrees(VideoClass c, const VideoReadability& r, const ReadabilityOptions& options) {
  if (r.frames == 0) return false;
  if (c == VideoClass::kSuccess) return r.last_correct && r.share() >= options.success_min_share;
  return !r.last_correct && r.share() <= options.failure_max_share;
}

}  // namespace wmfc::synth
