#include "bench/monitor.h"

#include <fmt/format.h>
#include <httplib.h>

#include <opencv2/imgcodecs.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>

#include "core/errors.h"
#include "core/runtime.h"
#include "core/video.h"
#include "pipeline/frame_source.h"
#include "serve/live_server.h"

namespace wmfc::bench {
namespace fs = std::filesystem;

MetricBand unreachable_band() {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 0; i < 45; ++i)
    scores.emplace_back("calib" + std::to_string(i), 1e30 + i);
  return make_band("latent_pred_error", std::move(scores), QuantileMethod::kConformal);
}

DetectorParts untrained_detector(std::int64_t world_width, std::int64_t world_depth, int width,
                                 int height) {
  torch::manual_seed(0);
  NativeAutoencoderOptions native;
  auto tokenizer = std::make_shared<NativeTokenizer>(NativeAutoencoder(native));
  DetectorParts d;
  d.tokenizer = tokenizer;
  for (auto* scorer : {&d.success, &d.failure}) {
    WorldModel model(WorldModelOptions()
                         .latent_channels(native.latent_channels())
                         .width(world_width)
                         .depth(world_depth));
    *scorer = std::make_shared<const PairScorer>(model, tokenizer,
                                                 CompositeLoss(LossOptions(), tokenizer),
                                                 std::vector<std::string>{"latent_pred_error"}, 8);
  }
  d.decider = std::make_shared<const Decider>(
      DecisionFunction(PerClass<MetricBand>{unreachable_band(), unreachable_band()}, 0.9));
  d.width = width;
  d.height = height;
  return d;
}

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

namespace {

// The temporary folder of the synthetic video, removed however the benchmark ends.
struct ScratchFolder {
  fs::path path;
  ScratchFolder()
      : path(fs::temp_directory_path() / fmt::format("wmfc-bench-monitor-{}", ::getpid())) {
    fs::create_directories(path);
  }
  ~ScratchFolder() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
};

// `wmfc monitor --source video`: every pair line written to /dev/null.
MonitorSummary monitor_video(const DetectorParts& detector, const std::string& video) {
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> sink(std::fopen("/dev/null", "w"),
                                                             &std::fclose);
  if (!sink) throw RuntimeError("cannot open /dev/null");
  const std::unique_ptr<FrameSource> source = open_frame_source(video, {});
  MonitorOptions options;
  options.fps = source->fps() > 0 ? 0 : 10.0;
  options.trim_frames = 0;
  return run_monitor(detector, *source, options, sink.get());
}

// /classify of the first two `frames` as PNG from `options.clients` threads over loopback.
void serve_clients(const DetectorParts& detector, const std::vector<cv::Mat>& frames,
                   const MonitorBenchOptions& options, MonitorBenchResult& result) {
  ServeOptions serve;
  serve.port = 0;
  serve.workers = options.workers;
  serve.queue = options.clients * 2;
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
  std::mutex mutex;
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> clients;
  for (int c = 0; c < options.clients; ++c) {
    clients.emplace_back([&] {
      httplib::Client client("127.0.0.1", port);
      for (int r = 0; r < options.requests + 1; ++r) {
        const auto sent = std::chrono::steady_clock::now();
        const auto res = client.Post("/classify", items);
        const double ms = milliseconds_since(sent);
        std::lock_guard<std::mutex> lock(mutex);
        if (!res || res->status != 200) {
          ++result.serve_failures;
        } else if (r > 0) {  // the first request of each client warms up
          result.serve_latency.add(ms);
        }
      }
    });
  }
  for (auto& c : clients)
    c.join();
  const double seconds = milliseconds_since(start) / 1e3;
  server.stop();
  listener.join();
  result.serve_requests_per_second = static_cast<double>(result.serve_latency.count()) / seconds;
}

}  // namespace

MonitorBenchResult bench_monitor(const MonitorBenchOptions& options) {
  const int width = static_cast<int>(options.resolution.width);
  const int height = static_cast<int>(options.resolution.height);
  const DetectorParts detector =
      untrained_detector(options.world_width, options.world_depth, width, height);
  const ScratchFolder dir;
  const std::vector<cv::Mat> frames = synthetic_frames(std::max(options.frames, 2), width, height);
  MonitorBenchResult result;
  result.threads = threads_in_use();
  result.tokenizer = NativeAutoencoderOptions().to_json();
  result.video = options.video;
  if (result.video.empty()) {
    result.video = (dir.path / "bench.avi").string();
    write_video(result.video, frames, 10.0);
  }
  result.monitor = monitor_video(detector, result.video);
  serve_clients(detector, frames, options, result);
  result.peak_resident_bytes = peak_resident_bytes();
  return result;
}

}  // namespace wmfc::bench
