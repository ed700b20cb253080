// `wmfc bench monitor`: the live runtime on this machine: `wmfc monitor` frame pairs/s and
// arrival → decision latency on a video file, `wmfc serve` /classify latency with concurrent
// clients over loopback, and peak resident memory. Untrained models of the configured size (the
// speed does not depend on the weights): native tokenizer with its default widths and the
// world model of experiments/common.yaml (the WorldModelOptions defaults: width 48, depth 2).
#include <fmt/format.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "cli/bench.h"
#include "cli/commands.h"
#include "core/errors.h"
#include "core/runtime.h"
#include "core/video.h"
#include "detect/frame_source.h"
#include "detect/live.h"
#include "models/native_tokenizer.h"
#include "models/world_model.h"
#include "serve/live_server.h"

namespace wmfc::cli {
namespace fs = std::filesystem;
namespace {

struct MonitorBenchArgs {
  std::string resolution = "256x144";
  std::string video;  // empty: a synthetic video at the resolution
  int frames = 200;
  int clients = 4;
  int requests = 25;  // per client
  int workers = 2;
  std::int64_t world_width = WorldModelOptions().width();
  std::int64_t world_depth = WorldModelOptions().depth();
};

// Bands no score reaches: the detectors never fire, so every frame of the video is scored.
MetricBand unreachable_band() {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 0; i < 45; ++i)
    scores.emplace_back("calib" + std::to_string(i), 1e30 + i);
  return make_band("latent_pred_error", std::move(scores), QuantileMethod::kConformal);
}

LiveDetector untrained_detector(const MonitorBenchArgs& args, int width, int height) {
  torch::manual_seed(0);
  NativeAutoencoderOptions native;
  auto tokenizer = std::make_shared<NativeTokenizer>(NativeAutoencoder(native));
  LiveDetector d;
  d.tokenizer = tokenizer;
  for (auto* scorer : {&d.success, &d.failure}) {
    WorldModel model(WorldModelOptions()
                         .latent_channels(native.latent_channels())
                         .width(args.world_width)
                         .depth(args.world_depth));
    *scorer = std::make_shared<const PairScorer>(model, tokenizer,
                                                 CompositeLoss(LossOptions(), tokenizer),
                                                 std::vector<std::string>{"latent_pred_error"}, 8);
  }
  d.function =
      std::make_shared<const DecisionFunction>(unreachable_band(), unreachable_band(), 0.9);
  d.width = width;
  d.height = height;
  return d;
}

// A moving gradient with noise: every frame differs, as a camera's do.
std::vector<cv::Mat> synthetic_frames(int n, int width, int height) {
  std::vector<cv::Mat> frames;
  cv::RNG rng(0);
  for (int t = 0; t < n; ++t) {
    cv::Mat f(height, width, CV_8UC3);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x)
        f.at<cv::Vec3b>(y, x) =
            cv::Vec3b(static_cast<uchar>((x + 3 * t) % 256), static_cast<uchar>((y + t) % 256),
                      static_cast<uchar>((x + y) % 256));
    }
    cv::Mat noise(height, width, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 16);
    frames.push_back(f + noise);
  }
  return frames;
}

void bench_monitor(const MonitorBenchArgs& args) {
  const auto [width, height] = parse_resolution(args.resolution, "--resolution");
  const LiveDetector detector =
      untrained_detector(args, static_cast<int>(width), static_cast<int>(height));
  const fs::path dir = fs::temp_directory_path() / fmt::format("wmfc-bench-monitor-{}", ::getpid());
  fs::create_directories(dir);
  const std::vector<cv::Mat> frames =
      synthetic_frames(std::max(args.frames, 2), static_cast<int>(width), static_cast<int>(height));
  std::string video = args.video;
  if (video.empty()) {
    video = (dir / "bench.avi").string();
    write_video(video, frames, 10.0);
  }
  std::printf(
      "wmfc bench monitor: %d threads, model resolution %s, native tokenizer %s, "
      "world model width %d depth %d, untrained\n",
      threads_in_use(), args.resolution.c_str(), NativeAutoencoderOptions().to_json().c_str(),
      static_cast<int>(args.world_width), static_cast<int>(args.world_depth));

  // Monitor: the loop `wmfc monitor --source VIDEO` runs, lines discarded.
  std::FILE* sink = std::fopen("/dev/null", "w");
  const std::unique_ptr<FrameSource> source = open_frame_source(video, {});
  MonitorOptions options;
  options.fps = source->fps() > 0 ? 0 : 10.0;
  options.trim_frames = 0;
  const MonitorSummary m = run_monitor(detector, *source, options, sink);
  std::fclose(sink);
  std::printf("monitor  %s: %lld frame pairs in %.2f s = %.1f pairs/s (target >= 30)\n",
              video.c_str(), static_cast<long long>(m.pairs), m.seconds,
              static_cast<double>(m.pairs) / m.seconds);
  std::printf("monitor  latency frame arrival -> decision line: %s (target p99 < 100 ms)\n",
              m.latency.summary().c_str());

  // Serve: /classify of two PNG frames from `clients` threads over loopback.
  ServeOptions serve;
  serve.port = 0;
  serve.workers = args.workers;
  serve.queue = args.clients * 2;
  LiveServer server(detector, serve);
  const int port = server.bind();
  std::thread listener([&] { server.listen(); });
  std::vector<std::string> pngs(2);
  for (int i = 0; i < 2; ++i) {
    std::vector<uchar> bytes;
    cv::imencode(".png", frames[static_cast<std::size_t>(i)], bytes);
    pngs[static_cast<std::size_t>(i)].assign(bytes.begin(), bytes.end());
  }
  const httplib::MultipartFormDataItems items{{"frame", pngs[0], "0.png", "image/png"},
                                              {"frame", pngs[1], "1.png", "image/png"}};
  LatencyStats latency;
  std::mutex mutex;
  int failures = 0;
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> clients;
  for (int c = 0; c < args.clients; ++c) {
    clients.emplace_back([&] {
      httplib::Client client("127.0.0.1", port);
      for (int r = 0; r < args.requests + 1; ++r) {
        const auto sent = std::chrono::steady_clock::now();
        const auto res = client.Post("/classify", items);
        const double ms = milliseconds_since(sent);
        std::lock_guard<std::mutex> lock(mutex);
        if (!res || res->status != 200) {
          ++failures;
        } else if (r > 0) {  // the first request of each client warms up
          latency.add(ms);
        }
      }
    });
  }
  for (auto& c : clients)
    c.join();
  const double seconds = milliseconds_since(start) / 1e3;
  server.stop();
  listener.join();
  std::printf(
      "serve    /classify of 2 frames, %d concurrent clients, %d workers: %s, %.1f "
      "requests/s, %d failed (target p99 < 150 ms)\n",
      args.clients, args.workers, latency.summary().c_str(),
      static_cast<double>(latency.count()) / seconds, failures);
  std::printf("memory   peak resident %.0f MiB (VmHWM; target < 1024 MiB)\n",
              static_cast<double>(peak_resident_bytes()) / (1 << 20));
  fs::remove_all(dir);
  if (failures > 0) throw RuntimeError(fmt::format("{} /classify requests failed", failures));
}

}  // namespace

void add_bench_monitor_command(CLI::App& app, Registry& registry) {
  static MonitorBenchArgs args;
  CLI::App* command = registry.add(
      *bench_command(app, registry), "monitor",
      "live runtime: monitor pairs/s and latency, serve /classify latency, peak memory",
      [] { bench_monitor(args); });
  command->add_option("--resolution", args.resolution, "model resolution WIDTHxHEIGHT");
  command->add_option("--video", args.video,
                      "video to monitor (default: a synthetic one at the resolution)");
  command->add_option("--frames", args.frames, "frames of the synthetic video")
      ->check(CLI::Range(2, 100000));
  command->add_option("--clients", args.clients, "concurrent /classify clients")
      ->check(CLI::PositiveNumber);
  command->add_option("--requests", args.requests, "timed requests per client")
      ->check(CLI::PositiveNumber);
  command->add_option("--workers", args.workers, "server workers (serve --workers)")
      ->check(CLI::PositiveNumber);
  command->add_option("--world-width", args.world_width, "world model width")
      ->check(CLI::PositiveNumber);
  command->add_option("--world-depth", args.world_depth, "world model depth")
      ->check(CLI::PositiveNumber);
}

}  // namespace wmfc::cli
