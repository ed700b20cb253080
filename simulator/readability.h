// Readability of a rendered video: the gauge reader (reading/reader.h) run on the frames at the
// end of the video, checked against the ground truth's needle angle. The labels of the
// simulator are defined by it (docs/simulator.md): a success can be read accurately at the end;
// a known failure or an OOD case cannot.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "core/manifest.h"
#include "simulator/scenario.h"
#include "reading/reader.h"

namespace wmfc::synth {

struct ReadabilityOptions {
  double tolerance = 0.02;         // angle error allowed, as a fraction of the scale's sweep
  double window_s = 1.0;           // the end of the video that is read (after the onset)
  double success_min_share = 0.8;  // a success: at least this share of those frames read right
  double failure_max_share = 0.2;  // a failure / OOD case: at most this share read right
  bool enforce = true;             // redraw videos whose label and readability disagree
  reading::ReaderOptions reader;
};

struct FrameReading {
  reading::GaugeReading reading;
  bool correct = false;  // read, and within tolerance of the true angle
  double error_deg = 0;  // |read - true| when read and the truth is known
};

// Reads one frame with the truth's outline and checks it.
FrameReading read_frame(const cv::Mat& frame, const FrameTruth& truth,
                        const ReadabilityOptions& options);

struct VideoReadability {
  int frames = 0;              // frames read (the window at the end, after the onset)
  int correct = 0;             // of them, read within tolerance
  bool last_correct = false;   // the last frame was read within tolerance
  std::vector<double> errors;  // angle errors of the frames read (degrees)
  double share() const { return frames > 0 ? static_cast<double>(correct) / frames : 0.0; }
};

// The first frame of the window: max(onset, last frame − window_s · fps + 1).
int readability_window_start(int frames, int onset_frame, double fps,
                             const ReadabilityOptions& options);

// Reads frames [first, frames.size()) of a video. `frames` and `truth` have one entry per frame
// (frames may be empty for frames not read, before `first`).
VideoReadability measure_readability(const std::vector<cv::Mat>& frames,
                                     const std::vector<FrameTruth>& truth, int first,
                                     const ReadabilityOptions& options);

// Whether a video of class `c` reads as its class should: a success reads right on at least
// success_min_share of the window and on its last frame; a failure or OOD case on at most
// failure_max_share and not on its last frame.
bool label_agrees(VideoClass c, const VideoReadability& r, const ReadabilityOptions& options);

}  // namespace wmfc::synth
