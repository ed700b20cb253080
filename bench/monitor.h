// `wmfc bench monitor`: the live runtime on this machine: `wmfc monitor` frame pairs/s and
// arrival → decision latency on a video file, `wmfc serve` /classify latency with concurrent
// clients over loopback, and peak resident memory. Untrained models of the configured size (the
// speed does not depend on the weights): the native tokenizer with its default widths and the
// WorldModelOptions defaults with `world_width` and `world_depth` (by default width 64, depth 2,
// with the bottleneck: not the world model of experiments/common.yaml).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "bench/measure.h"
#include "models/native_tokenizer.h"
#include "models/world_model.h"
#include "pipeline/live.h"

namespace wmfc::bench {

struct MonitorBenchOptions {
  FrameSize resolution;  // model resolution, divisible by 16
  std::string video;     // video to monitor; empty: a synthetic one at the resolution
  int frames = 200;      // frames of the synthetic video (at least 2 are written)
  int clients = 4;       // concurrent /classify clients
  int requests = 25;     // timed requests per client (each client sends one more to warm up)
  int workers = 2;       // server workers (serve --workers); the queue holds 2 per client
  std::int64_t world_width = WorldModelOptions().width();
  std::int64_t world_depth = WorldModelOptions().depth();
};

struct MonitorBenchResult {
  int threads = 0;                       // intra-op threads in use
  std::string tokenizer;                 // the native tokenizer's options as JSON
  std::string video;                     // the video monitored
  MonitorSummary monitor;                // pairs, seconds and per-pair latency of `wmfc monitor`
  LatencyStats serve_latency;            // /classify of 2 PNG frames, ms, warm-up requests left out
  double serve_requests_per_second = 0;  // timed requests / wall time of all clients
  int serve_failures = 0;                // requests not answered 200
  std::int64_t peak_resident_bytes = 0;  // VmHWM after both; 0 when unknown
};

// Bands no score reaches: the detectors never fire, so every frame of a video is scored.
MetricBand unreachable_band();

// A DetectorParts of untrained models (seeded with 0) deciding on latent_pred_error with
// unreachable bands, at the model resolution `width` x `height`.
DetectorParts untrained_detector(std::int64_t world_width, std::int64_t world_depth, int width,
                                 int height);

// `n` BGR frames `width` x `height` of a moving gradient with uniform noise in [0,16) (seeded):
// every frame differs, as a camera's do.
std::vector<cv::Mat> synthetic_frames(int n, int width, int height);

// Runs the monitor loop on the video (lines to /dev/null), then a LiveServer on a free loopback
// port with `clients` HTTP client threads. A synthetic video is written to and removed from a
// temporary folder. Failed requests are counted, not thrown.
MonitorBenchResult bench_monitor(const MonitorBenchOptions& options);

}  // namespace wmfc::bench
