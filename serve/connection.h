// The connections of `wmfc serve` below cpp-httplib's routes (docs/runtime.md, "Slow clients"):
// a deadline for each whole request and answer on top of the idle timeouts, a bound on the
// accepted connections that wait for a thread, and one request answered from memory (the fuzz
// target). The routes themselves are serve/live_server.cpp's.
#pragma once

#include <httplib.h>

#include <functional>
#include <string>

#include "serve/live_server.h"

namespace wmfc {

// cpp-httplib's thread pool, `threads` strong, with at most `max_waiting` accepted connections
// waiting for a thread beyond those an idle thread will take. Its own pool queues every
// connection, so a flood of slow clients would make a new client wait up to --request-timeout;
// here a connection beyond the bound is run at once on the accepting thread, and the server
// answers it 503 without reading it. For httplib::Server::new_task_queue.
httplib::TaskQueue* new_connection_pool(int threads, int max_waiting);

// httplib::Server whose connections read and write under ServeOptions' deadlines.
class DeadlineServer : public httplib::Server {
 public:
  // `options` must outlive the server; `on_answer` is called with the status of each answer
  // written here, outside cpp-httplib's routes (408, 503).
  DeadlineServer(const ServeOptions& options, std::function<void(int status)> on_answer);

  // One raw HTTP/1.1 request held in memory, answered as a connection's would be: the raw
  // response bytes.
  std::string answer(const std::string& request);

  // Whether the request the calling connection thread serves gave up on its client (silent too
  // long, or past its deadline); false on any other thread. cpp-httplib answers 400 to a request
  // it could not read to the end; the error handler turns that into a 408 with this.
  static bool current_request_timed_out();
  // The 408 message: the limits a client must keep to.
  static std::string timeout_message(const ServeOptions& options);
  // Asks the connection the calling thread serves to close once its answer is written (a request
  // answered before its body was read: the body is drained for at most a second, then closed).
  // No effect on other threads.
  static void close_after_answer();

 private:
  // The keep-alive loop of cpp-httplib's own, over a deadline stream. The first request of a
  // connection is served even after stop() (it was accepted before: draining); later ones only
  // while the server runs.
  bool process_and_close_socket(socket_t sock) override;

  const ServeOptions& options_;
  std::function<void(int status)> on_answer_;
};

}  // namespace wmfc
