// The HTTP front of the live detector (`wmfc serve`, cpp-httplib): POST /classify with two or more
// frames of one inspection answers the decision `wmfc monitor` prints as its final line;
// GET /healthz, GET /metrics (Prometheus text). API and limits: docs/runtime.md.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "cli/live.h"

namespace wmfc::cli {

struct ServeOptions {
  std::string host = "127.0.0.1";  // loopback unless asked otherwise
  int port = 8080;                 // 0 = any free port
  int workers = 2;                 // classifications that run at the same time
  int queue = 8;                   // requests waiting for a worker; more are answered 503
  std::size_t max_body_bytes = std::size_t{64} << 20;  // larger request bodies: 413
  int max_frames = 1000;                               // frames per request; more: 413
  double fps = 10;  // frame rate of the posted frames unless the request gives one
};

class LiveServer {
 public:
  // `detector` must outlive the server. UsageError for options out of range.
  LiveServer(const LiveDetector& detector, ServeOptions options);
  ~LiveServer();
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  // Binds host:port and returns the port (the free one chosen when port is 0). UsageError naming
  // the address when it cannot bind.
  int bind();
  // Serves until stop() (from another thread or a signal watcher). Requests in progress finish.
  void listen();
  void stop();

  // Prometheus text exposition of the counters (what GET /metrics returns).
  std::string metrics_text() const;

  // Answers one raw HTTP/1.1 request held in memory as a connection would be answered (same
  // parser, limits, routes and counters, no socket): the raw response bytes. For the fuzz target
  // (fuzz/fuzz_http.cpp) and tests; needs no bind().
  std::string answer_raw(const std::string& request);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wmfc::cli
