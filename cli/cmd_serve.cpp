// `wmfc serve`: the live detector over HTTP (cpp-httplib). POST /classify answers the decision on
// the posted frames, GET /healthz and GET /metrics report the server (docs/runtime.md).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/interrupt.h"
#include "pipeline/live.h"
#include "serve/live_server.h"

namespace wmfc::cli {
namespace {

struct ServeArgs {
  DetectorArgs detector;
  ServeOptions server;
  double max_body_mb = 64;
};

void serve(ServeArgs args) {
  install_stop_signals();
  const DetectorParts detector = load_detector_parts(args.detector.bands, args.detector.options);
  args.server.max_body_bytes = static_cast<std::size_t>(args.max_body_mb * (1 << 20));
  LiveServer server(detector, args.server);
  const int port = server.bind();
  // The address on stdout, so that a caller that asked for port 0 learns the port.
  std::printf("%s\n", nlohmann::json({{"event", "listening"},
                                      {"host", args.server.host},
                                      {"port", port},
                                      {"url", fmt::format("http://{}:{}", args.server.host, port)}})
                          .dump()
                          .c_str());
  std::fflush(stdout);
  spdlog::info(
      "serving {} on http://{}:{} ({} workers, queue {}); SIGINT or SIGTERM stops after the "
      "requests in progress are answered, a second signal at once",
      args.detector.bands, args.server.host, port, args.server.workers, args.server.queue);

  // stop() is only heard once listen() runs, so the watcher repeats it until listen() returns.
  std::atomic<bool> done{false};
  std::thread watcher([&] {
    while (!done.load()) {
      if (stop_signal_received()) server.stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  server.listen();
  done.store(true);
  watcher.join();
  std::fprintf(stderr, "wmfc serve: stopped%s; peak resident memory %.0f MiB\n",
               stop_signal_received() ? " on a stop signal" : "",
               static_cast<double>(peak_resident_bytes()) / (1 << 20));
}

}  // namespace

void add_serve_command(CLI::App& app, Registry& registry) {
  static ServeArgs args;
  CLI::App* command = registry.add(
      app, "serve", "classify posted inspections over HTTP (POST /classify)", [] { serve(args); },
      kLive);
  add_detector_options(command, args.detector);
  command->add_option("--host", args.server.host, "address to bind (loopback by default)");
  command->add_option("--port", args.server.port, "TCP port (0 = any free port)")
      ->check(CLI::Range(0, 65535));
  command->add_option("--workers", args.server.workers, "classifications run in parallel")
      ->check(CLI::PositiveNumber);
  command
      ->add_option("--queue", args.server.queue,
                   "requests that wait for a worker; beyond it /classify answers 503")
      ->check(CLI::NonNegativeNumber);
  command
      ->add_option("--connection-queue", args.server.connection_queue,
                   "connections that wait for a connection thread (there are workers + queue + "
                   "4); beyond it a connection is answered 503 unread")
      ->check(CLI::NonNegativeNumber);
  command->add_option("--max-body-mb", args.max_body_mb, "largest request body (MiB); beyond: 413")
      ->check(CLI::PositiveNumber);
  command
      ->add_option("--max-frames", args.server.max_frames, "most frames per request; beyond: 413")
      ->check(CLI::Range(2, 1 << 20));
  const struct {
    const char* name;
    double* seconds;
    const char* help;
  } timeouts[] = {
      {"--read-timeout", &args.server.read_timeout_s,
       "longest silence (s) while a client sends a request"},
      {"--write-timeout", &args.server.write_timeout_s,
       "longest wait (s) for a client to take more of its answer"},
      {"--request-timeout", &args.server.request_timeout_s,
       "time (s) a client has to send a whole request, and again to take the whole answer, "
       "however steadily it trickles; beyond: 408 and closed"},
      {"--keep-alive-timeout", &args.server.keep_alive_timeout_s,
       "an idle keep-alive connection is closed after this many seconds"},
  };
  for (const auto& t : timeouts)
    command->add_option(t.name, *t.seconds, t.help)->check(CLI::Range(1e-3, 86400.0));
  command
      ->add_option("--keep-alive-max", args.server.keep_alive_max,
                   "requests per connection before it is closed")
      ->check(CLI::Range(1, 1 << 20));
  command
      ->add_option("--fps", args.server.fps,
                   "frame rate of posted frames when the request gives none (?fps=)")
      ->check(CLI::PositiveNumber);
}

}  // namespace wmfc::cli
