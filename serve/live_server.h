// The HTTP front of the live detector (`wmfc serve`, cpp-httplib): POST /classify with two or more
// frames of one inspection answers the decision `wmfc monitor` prints as its final line;
// GET /healthz, GET /metrics (Prometheus text). API and limits: docs/runtime.md.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "pipeline/live.h"

namespace wmfc {

struct ServeOptions {
  std::string host = "127.0.0.1";  // loopback unless asked otherwise
  int port = 8080;                 // 0 = any free port
  int workers = 2;                 // classifications that run at the same time
  int queue = 8;                   // requests waiting for a worker; more are answered 503
  // Connections are served by workers + queue + 4 threads; at most connection_queue accepted
  // connections wait for one of them, and one more is answered 503 without being read.
  int connection_queue = 16;
  std::size_t max_body_bytes = std::size_t{64} << 20;  // larger request bodies: 413
  int max_frames = 1000;                               // frames per request; more: 413
  double fps = 10;  // frame rate of the posted frames unless the request gives one
  // Slow clients. A connection may stay silent at most read_timeout_s at a time while it sends
  // a request and write_timeout_s while it takes the answer; and whatever its pace (a byte a
  // second passes both), the whole request must arrive within request_timeout_s of the first
  // byte awaited, and the whole answer be taken within request_timeout_s: else it is answered
  // 408 (when the answer can still be written) and closed. Seconds, > 0.
  double read_timeout_s = 5;
  double write_timeout_s = 5;
  double request_timeout_s = 30;
  // Keep-alive: an idle connection is closed after keep_alive_timeout_s, and after
  // keep_alive_max requests.
  double keep_alive_timeout_s = 2;
  int keep_alive_max = 5;
};

class LiveServer {
 public:
  // `detector` must outlive the server. UsageError for options out of range.
  LiveServer(const DetectorParts& detector, ServeOptions options);
  ~LiveServer();
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  // Binds host:port and returns the port (the free one chosen when port is 0). UsageError naming
  // the address when it cannot bind.
  int bind();
  // Serves until stop() (from another thread or a signal watcher). After stop() no connection is
  // accepted; the request in progress on each connection already accepted (or its first, when it
  // waited for a thread) is answered and the connection closed before listen() returns.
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

}  // namespace wmfc
