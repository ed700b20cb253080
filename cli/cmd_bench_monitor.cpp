// `wmfc bench monitor`: the live runtime on this machine (bench/monitor.h): `wmfc monitor`
// frame pairs/s and arrival → decision latency, `wmfc serve` /classify latency with concurrent
// clients, and peak resident memory, on untrained models of the configured size.
#include <fmt/format.h>

#include <cstdio>
#include <string>

#include "bench/monitor.h"
#include "cli/bench_options.h"
#include "cli/commands.h"
#include "core/errors.h"

namespace wmfc::cli {
namespace {

struct MonitorBenchArgs {
  std::string resolution = "256x144";
  bench::MonitorBenchOptions options;  // all but the resolution
};

void run_bench_monitor(const MonitorBenchArgs& args) {
  bench::MonitorBenchOptions options = args.options;
  options.resolution = frame_size(args.resolution, "--resolution");
  const bench::MonitorBenchResult r = bench::bench_monitor(options);

  std::printf(
      "wmfc bench monitor: %d threads, model resolution %s, native tokenizer %s, "
      "world model width %d depth %d, untrained\n",
      r.threads, args.resolution.c_str(), r.tokenizer.c_str(),
      static_cast<int>(options.world_width), static_cast<int>(options.world_depth));
  const MonitorSummary& m = r.monitor;
  std::printf("monitor  %s: %lld frame pairs in %.2f s = %.1f pairs/s (target >= 30)\n",
              r.video.c_str(), static_cast<long long>(m.pairs), m.seconds,
              static_cast<double>(m.pairs) / m.seconds);
  std::printf("monitor  latency frame arrival -> decision line: %s (target p99 < 100 ms)\n",
              m.latency.summary().c_str());
  std::printf("monitor  by stage, ms   %8s %8s %8s %8s %8s\n", "mean", "p50", "p95", "p99", "max");
  for (const auto& [name, stats] : m.stages.named()) {
    std::printf("monitor    %-13s %8.2f %8.2f %8.2f %8.2f %8.2f%s\n", name, stats->mean(),
                stats->percentile(0.50), stats->percentile(0.95), stats->percentile(0.99),
                stats->percentile(1.0),
                stats == &m.stages.read ? "  (before arrival: not in the latency)" : "");
  }
  std::printf(
      "serve    /classify of 2 frames, %d concurrent clients, %d workers: %s, %.1f "
      "requests/s, %d failed (target p99 < 150 ms)\n",
      options.clients, options.workers, r.serve_latency.summary().c_str(),
      r.serve_requests_per_second, r.serve_failures);
  std::printf("memory   peak resident %.0f MiB (VmHWM; target < 1024 MiB)\n",
              static_cast<double>(r.peak_resident_bytes) / (1 << 20));
  if (r.serve_failures > 0)
    throw RuntimeError(fmt::format("{} /classify requests failed", r.serve_failures));
}

}  // namespace

void add_bench_monitor_command(CLI::App& app, Registry& registry) {
  static MonitorBenchArgs args;
  bench::MonitorBenchOptions& o = args.options;
  CLI::App* command = registry.add(
      *bench_command(app, registry), "monitor",
      "live runtime: monitor pairs/s and latency, serve /classify latency, peak memory",
      [] { run_bench_monitor(args); }, kLive);
  command->add_option("--resolution", args.resolution, "model resolution WIDTHxHEIGHT");
  command->add_option("--video", o.video,
                      "video to monitor (default: a synthetic one at the resolution)");
  command->add_option("--frames", o.frames, "frames of the synthetic video")
      ->check(CLI::Range(2, 100000));
  command->add_option("--clients", o.clients, "concurrent /classify clients")
      ->check(CLI::PositiveNumber);
  command->add_option("--requests", o.requests, "timed requests per client")
      ->check(CLI::PositiveNumber);
  command->add_option("--workers", o.workers, "server workers (serve --workers)")
      ->check(CLI::PositiveNumber);
  command->add_option("--world-width", o.world_width, "world model width")
      ->check(CLI::PositiveNumber);
  command->add_option("--world-depth", o.world_depth, "world model depth")
      ->check(CLI::PositiveNumber);
}

}  // namespace wmfc::cli
