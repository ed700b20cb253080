#include "cli/live_server.h"

#include <fmt/format.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <opencv2/imgcodecs.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace wmfc::cli {
namespace {

using Clock = std::chrono::steady_clock;

// A 4xx/5xx answer that carries its status.
struct HttpError {
  int status;
  std::string message;
};

// Invalid UTF-8 that a client sent (a path, a part's file name) and an error message quotes is
// replaced by U+FFFD: nlohmann::json would throw on it, from the error handler, and end the server.
void set_json(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n",
                  "application/json");
}

void set_error(httplib::Response& res, int status, const std::string& message) {
  set_json(res, status, {{"error", message}, {"status", status}});
}

// At most `workers` classifications at once, at most `queue` waiting for one; the rest are
// turned away (503) instead of piling up.
class Admission {
 public:
  Admission(int workers, int queue) : workers_(workers), queue_(queue) {}

  bool enter() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (running_ >= workers_) {
      if (waiting_ >= queue_) return false;
      ++waiting_;
      free_.wait(lock, [&] { return running_ < workers_; });
      --waiting_;
    }
    ++running_;
    return true;
  }
  void leave() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --running_;
    }
    free_.notify_one();
  }
  std::pair<int, int> load() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return {running_, waiting_};
  }

 private:
  const int workers_, queue_;
  mutable std::mutex mutex_;
  std::condition_variable free_;
  int running_ = 0, waiting_ = 0;
};

// Upper bounds (seconds) of the /classify latency histogram.
constexpr std::array<double, 11> kBuckets{0.01, 0.025, 0.05, 0.075, 0.1, 0.15,
                                          0.25, 0.5,   1.0,  2.5,   10.0};

struct Counters {
  std::map<std::pair<std::string, int>, std::int64_t> responses;  // (path, status) → count
  std::array<std::int64_t, kBuckets.size() + 1> buckets{};        // last: +Inf
  double latency_sum_s = 0;
  std::int64_t latency_count = 0;
  std::int64_t rejected = 0;
};

const char* reason(int status) {
  switch (status) {
    case 400:
      return "bad request";
    case 404:
      return "no such endpoint (POST /classify, GET /healthz, GET /metrics)";
    case 405:
      return "method not allowed";
    case 413:
      return "request body too large";
    case 408:
      return "request timeout";
    case 414:
      return "URI too long";
    case 415:
      return "unsupported media type";
    default:
      return "HTTP error";
  }
}

std::string path_label(const std::string& path) {
  return path == "/classify" || path == "/healthz" || path == "/metrics" ? path : "other";
}

// A connection whose bytes come from memory (LiveServer::answer_raw).
class MemoryStream final : public httplib::Stream {
 public:
  explicit MemoryStream(const std::string& in) : in_(in) {}
  bool is_readable() const override { return true; }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, std::size_t size) override {
    const std::size_t n = std::min(size, in_.size() - read_);
    std::copy_n(in_.data() + read_, n, ptr);
    read_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, std::size_t size) override {
    out_.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  const std::string& written() const { return out_; }

 private:
  const std::string& in_;
  std::size_t read_ = 0;
  std::string out_;
};

// A connection's socket, with deadlines on top of the idle timeouts (docs/runtime.md): cpp-httplib
// times out each read and write alone, so a client that sends a byte every second would hold a
// worker for as long as it likes. Here the whole request must arrive by one deadline and the
// whole answer be taken by another.
class DeadlineStream final : public httplib::Stream {
 public:
  DeadlineStream(int sock, const ServeOptions& options) : sock_(sock), options_(options) {}

  // Called before each request of the connection: its deadline starts now.
  void start_request() {
    read_deadline_ = Clock::now() + seconds(options_.request_timeout_s);
    write_started_ = false;
    timed_out_ = false;
    written_ = 0;
  }
  // Whether a read or write of this request gave up: silent too long, or past its deadline.
  bool timed_out() const { return timed_out_; }
  std::size_t written() const { return written_; }
  // Bytes received and not read yet (a pipelined next request).
  bool has_buffered() const { return buffered_ < buffer_.size(); }

  bool is_readable() const override {
    return buffered_ < buffer_.size() || wait(POLLIN, options_.read_timeout_s, read_deadline_);
  }
  bool is_writable() const override {
    if (!write_started_) {
      write_deadline_ = Clock::now() + seconds(options_.request_timeout_s);
      write_started_ = true;
    }
    return wait(POLLOUT, options_.write_timeout_s, write_deadline_);
  }
  ssize_t read(char* ptr, std::size_t size) override {
    if (buffered_ == buffer_.size()) {
      if (!is_readable()) return -1;
      buffer_.resize(kReadChunk);
      ssize_t n;
      do {
        n = ::recv(sock_, buffer_.data(), buffer_.size(), 0);
      } while (n < 0 && errno == EINTR);
      buffer_.resize(static_cast<std::size_t>(std::max<ssize_t>(n, 0)));
      buffered_ = 0;
      if (n <= 0) return n;
    }
    const std::size_t n = std::min(size, buffer_.size() - buffered_);
    std::copy_n(buffer_.data() + buffered_, n, ptr);
    buffered_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, std::size_t size) override {
    if (!is_writable()) return -1;
    ssize_t n;
    do {
      n = ::send(sock_, ptr, size, MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    if (n > 0) written_ += static_cast<std::size_t>(n);
    return n;
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address(::getpeername, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address(::getsockname, ip, port);
  }
  socket_t socket() const override { return sock_; }

 private:
  static constexpr std::size_t kReadChunk = 4096;

  static Clock::duration seconds(double s) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  }
  // Waits until the socket is ready for `events`, at most `idle_s` and not past `deadline`.
  bool wait(short events, double idle_s, Clock::time_point deadline) const {
    for (;;) {
      const auto now = Clock::now();
      if (now >= deadline) {
        timed_out_ = true;
        return false;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
      const int timeout_ms =
          static_cast<int>(std::min<std::int64_t>(left.count() + 1, std::llround(idle_s * 1000)));
      pollfd p{sock_, events, 0};
      const int ready = ::poll(&p, 1, timeout_ms);
      if (ready < 0 && errno == EINTR) continue;
      if (ready > 0) return true;
      if (ready == 0) timed_out_ = true;
      return false;
    }
  }
  template <class GetName>
  void address(GetName get_name, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof(a);
    ip.clear();
    port = 0;
    if (get_name(sock_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return;
    char text[INET6_ADDRSTRLEN] = {};
    if (a.ss_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
      ::inet_ntop(AF_INET, &v4->sin_addr, text, sizeof(text));
      port = ntohs(v4->sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
      ::inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof(text));
      port = ntohs(v6->sin6_port);
    }
    ip = text;
  }

  int sock_;
  const ServeOptions& options_;
  Clock::time_point read_deadline_ = Clock::time_point::max();
  mutable Clock::time_point write_deadline_;
  mutable bool write_started_ = false;
  mutable bool timed_out_ = false;
  std::size_t written_ = 0;
  std::vector<char> buffer_;
  std::size_t buffered_ = 0;
};

// The connection the calling worker thread serves (nullptr in answer_raw): the error handler asks
// it whether a request failed because the client was too slow.
thread_local const DeadlineStream* current_stream = nullptr;

// True on the accepting thread while it turns a connection away (ConnectionPool::enqueue).
thread_local bool turning_away = false;

// cpp-httplib's thread pool with a bound on the connections that wait for a thread. Its own pool
// queues every accepted connection, so a flood of slow clients would make a new client wait for
// a thread up to --request-timeout; here a connection beyond `max_waiting` is run at once on the
// accepting thread with `turning_away` set, and the server answers it 503 without reading it.
class ConnectionPool final : public httplib::TaskQueue {
 public:
  ConnectionPool(int threads, int max_waiting) : max_waiting_(max_waiting), idle_(threads) {
    for (int i = 0; i < threads; ++i)
      threads_.emplace_back([this] { work(); });
  }
  ~ConnectionPool() override { shutdown(); }

  void enqueue(std::function<void()> connection) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // Connections that an idle thread will take do not wait.
      if (!stopping_ && static_cast<int>(waiting_.size()) < idle_ + max_waiting_) {
        waiting_.push_back(std::move(connection));
        ready_.notify_one();
        return;
      }
    }
    turning_away = true;
    connection();
    turning_away = false;
  }

  // Serves the connections still waiting, then ends the threads (as httplib::ThreadPool does).
  void shutdown() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return;
      stopping_ = true;
    }
    ready_.notify_all();
    for (std::thread& t : threads_)
      t.join();
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> connection;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [this] { return stopping_ || !waiting_.empty(); });
        if (waiting_.empty()) return;  // stopping, nothing left
        connection = std::move(waiting_.front());
        waiting_.pop_front();
        --idle_;
      }
      connection();
      std::lock_guard<std::mutex> lock(mutex_);
      ++idle_;
    }
  }

  const int max_waiting_;
  int idle_;  // threads not serving a connection
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> waiting_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

// httplib::Server whose connections are DeadlineStreams, with its one-request entry point
// reachable for answer_raw.
class Server : public httplib::Server {
 public:
  // `options` must outlive the server; `on_answer` is called with the status of each answer
  // written here, outside cpp-httplib's routes (408, 503).
  Server(const ServeOptions& options, std::function<void(int status)> on_answer)
      : options_(options), on_answer_(std::move(on_answer)) {}

  std::string answer(const std::string& request) {
    MemoryStream stream(request);
    bool closed = false;
    process_request(stream, true, closed, nullptr);
    return stream.written();
  }

 private:
  // The keep-alive loop of cpp-httplib's own, over a DeadlineStream. The first request of a
  // connection is served even after stop() (it was accepted before: draining); later ones only
  // while the server runs.
  bool process_and_close_socket(socket_t sock) override {
    DeadlineStream stream(sock, options_);
    if (turning_away) {
      write_busy_answer(stream);
      ::shutdown(sock, SHUT_RDWR);
      ::close(sock);
      return true;
    }
    current_stream = &stream;
    const int keep_alive_ms = static_cast<int>(std::llround(options_.keep_alive_timeout_s * 1000));
    for (int served = 0; served < options_.keep_alive_max; ++served) {
      if (served > 0 && svr_sock_ == INVALID_SOCKET) break;
      if (!stream.has_buffered()) {
        pollfd p{sock, POLLIN, 0};
        int ready;
        do {
          ready = ::poll(&p, 1, keep_alive_ms);
        } while (ready < 0 && errno == EINTR);
        if (ready <= 0) break;  // idle: closed without an answer, as cpp-httplib does
      }
      stream.start_request();
      const bool last = served + 1 == options_.keep_alive_max || svr_sock_ == INVALID_SOCKET;
      bool closed = false;
      const bool ok = process_request(stream, last, closed, nullptr);
      // cpp-httplib does not answer a request line that did not arrive in time.
      if (!ok && stream.timed_out() && stream.written() == 0) {
        write_timeout_answer(stream);
        break;
      }
      // A client too slow for one request is not waited for a second time.
      if (!ok || closed || stream.timed_out()) break;
    }
    current_stream = nullptr;
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
    return true;
  }

  void write_timeout_answer(DeadlineStream& stream) {
    write_answer(stream, 408, "Request Timeout", timeout_message(options_));
    on_answer_(408);
  }

  // A connection beyond --connection-queue: answered before its request is read. The answer is
  // small and the socket new, so the write does not wait on the client.
  void write_busy_answer(DeadlineStream& stream) {
    write_answer(stream, 503, "Service Unavailable",
                 fmt::format("busy: every connection thread is taken and the connection queue "
                             "is full (--connection-queue {}); retry later",
                             options_.connection_queue));
    on_answer_(503);
  }

  static void write_answer(DeadlineStream& stream, int status, const char* reason,
                           const std::string& message) {
    const std::string body = nlohmann::json({{"error", message}, {"status", status}}).dump() + "\n";
    const std::string answer = fmt::format(
        "HTTP/1.1 {} {}\r\nConnection: close\r\nContent-Type: "
        "application/json\r\nContent-Length: {}\r\n\r\n{}",
        status, reason, body.size(), body);
    stream.start_request();  // a fresh write deadline
    for (std::size_t sent = 0; sent < answer.size();) {
      const ssize_t n = stream.write(answer.data() + sent, answer.size() - sent);
      if (n <= 0) break;
      sent += static_cast<std::size_t>(n);
    }
  }

 public:
  static std::string timeout_message(const ServeOptions& o) {
    return fmt::format(
        "request not received in time (at most {} s of silence, --read-timeout, and {} s in "
        "all, --request-timeout)",
        o.read_timeout_s, o.request_timeout_s);
  }

 private:
  const ServeOptions& options_;
  std::function<void(int status)> on_answer_;
};

}  // namespace

struct LiveServer::Impl {
  const LiveDetector& detector;
  ServeOptions options;
  Server server;
  Admission admission;
  mutable std::mutex mutex;
  Counters counters;
  Clock::time_point started = Clock::now();

  Impl(const LiveDetector& d, ServeOptions o)
      : detector(d),
        options(std::move(o)),
        server(options,
               [this](int status) {
                 std::lock_guard<std::mutex> lock(mutex);
                 ++counters.responses[{"other", status}];
               }),
        admission(options.workers, options.queue) {}

  // The posted frames, decoded, in request order (see docs/runtime.md), and the frame rate.
  std::vector<cv::Mat> decode_frames(const httplib::Request& req, double& fps) const {
    if (!req.is_multipart_form_data()) {
      throw HttpError{415, "expected a multipart/form-data body with two or more image parts " +
                               std::string("(curl -F frame=@a.png -F frame=@b.png)")};
    }
    if (req.has_param("fps")) fps = parse_fps(req.get_param_value("fps"));
    std::vector<cv::Mat> frames;
    int index = 0;
    for (const auto& [field, part] : req.files) {
      if (field == "fps" && part.filename.empty()) {
        fps = parse_fps(part.content);
        continue;
      }
      if (static_cast<int>(frames.size()) >= options.max_frames) {
        throw HttpError{413, fmt::format("more than {} frames in one request (--max-frames)",
                                         options.max_frames)};
      }
      const std::string what =
          fmt::format("part {} ('{}'{})", index++, field,
                      part.filename.empty() ? "" : ", file '" + part.filename + "'");
      if (part.content.empty()) throw HttpError{400, what + ": empty"};
      const cv::Mat bytes(1, static_cast<int>(part.content.size()), CV_8UC1,
                          const_cast<char*>(part.content.data()));
      cv::Mat frame;
      try {
        frame = cv::imdecode(bytes, cv::IMREAD_COLOR);
      } catch (const cv::Exception&) {
        frame.release();
      }
      if (frame.empty()) throw HttpError{400, what + ": not a decodable JPEG or PNG image"};
      if (!frames.empty() && frame.size() != frames.front().size()) {
        throw HttpError{400, fmt::format("{}: {}x{} frame, but the first frame is {}x{}; all "
                                         "frames of an inspection must have one size",
                                         what, frame.cols, frame.rows, frames.front().cols,
                                         frames.front().rows)};
      }
      frames.push_back(std::move(frame));
    }
    if (frames.size() < 2) {
      throw HttpError{400,
                      fmt::format("a decision needs two or more frames, got {}", frames.size())};
    }
    return frames;
  }

  static double parse_fps(const std::string& text) {
    try {
      std::size_t used = 0;
      const double fps = std::stod(text, &used);
      if (used == text.size() && fps > 0 && std::isfinite(fps)) return fps;
    } catch (const std::exception&) {
    }
    throw HttpError{400, "fps: expected a number > 0, got '" + text + "'"};
  }

  nlohmann::json classify(const httplib::Request& req) const {
    double fps = options.fps;
    const std::vector<cv::Mat> frames = decode_frames(req, fps);
    const std::unique_ptr<LiveClassifier> classifier = detector.classifier(fps);
    const std::int64_t limit = detector.source_frames_for(detector.trim_frames);
    std::int64_t used = 0;
    for (const cv::Mat& frame : frames) {
      if (limit > 0 && used == limit) break;
      classifier->push(frame);
      ++used;
    }
    return final_json(classifier->finish(), used, frames[static_cast<std::size_t>(used - 1)]);
  }

  void handle_classify(const httplib::Request& req, httplib::Response& res) {
    const auto start = Clock::now();
    if (!admission.enter()) {
      const auto [running, waiting] = admission.load();
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++counters.rejected;
      }
      set_error(res, 503,
                fmt::format("busy: {} classifications running and {} queued (--workers {}, "
                            "--queue {}); retry later",
                            running, waiting, options.workers, options.queue));
      return;
    }
    try {
      set_json(res, 200, classify(req));
    } catch (const HttpError& e) {
      set_error(res, e.status, e.message);
    } catch (const DataError& e) {
      set_error(res, 400, e.what());
    } catch (const UsageError& e) {
      set_error(res, 400, e.what());
    } catch (const std::exception& e) {
      spdlog::error("/classify: {}", e.what());
      set_error(res, 500, std::string("internal error: ") + e.what());
    }
    admission.leave();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    std::lock_guard<std::mutex> lock(mutex);
    std::size_t b = 0;
    while (b < kBuckets.size() && seconds > kBuckets[b])
      ++b;
    ++counters.buckets[b];
    counters.latency_sum_s += seconds;
    ++counters.latency_count;
  }

  std::string metrics_text() const {
    std::lock_guard<std::mutex> lock(mutex);
    std::string out;
    out += "# HELP wmfc_http_requests_total HTTP responses by path and status code.\n";
    out += "# TYPE wmfc_http_requests_total counter\n";
    std::int64_t errors = 0;
    for (const auto& [key, n] : counters.responses) {
      out += fmt::format("wmfc_http_requests_total{{path=\"{}\",code=\"{}\"}} {}\n", key.first,
                         key.second, n);
      if (key.second >= 400) errors += n;
    }
    out += "# HELP wmfc_http_errors_total HTTP responses with a 4xx or 5xx status.\n";
    out += "# TYPE wmfc_http_errors_total counter\n";
    out += fmt::format("wmfc_http_errors_total {}\n", errors);
    out +=
        "# HELP wmfc_classify_seconds Time from a /classify request's arrival to its answer "
        "(queueing included).\n";
    out += "# TYPE wmfc_classify_seconds histogram\n";
    std::int64_t cumulative = 0;
    for (std::size_t b = 0; b <= kBuckets.size(); ++b) {
      cumulative += counters.buckets[b];
      const std::string le = b < kBuckets.size() ? fmt::format("{}", kBuckets[b]) : "+Inf";
      out += fmt::format("wmfc_classify_seconds_bucket{{le=\"{}\"}} {}\n", le, cumulative);
    }
    out += fmt::format("wmfc_classify_seconds_sum {}\n", counters.latency_sum_s);
    out += fmt::format("wmfc_classify_seconds_count {}\n", counters.latency_count);
    const auto [running, waiting] = admission.load();
    out += "# TYPE wmfc_classify_running gauge\n";
    out += fmt::format("wmfc_classify_running {}\n", running);
    out += "# TYPE wmfc_classify_queued gauge\n";
    out += fmt::format("wmfc_classify_queued {}\n", waiting);
    out += "# HELP wmfc_classify_rejected_total /classify requests answered 503 (queue full).\n";
    out += "# TYPE wmfc_classify_rejected_total counter\n";
    out += fmt::format("wmfc_classify_rejected_total {}\n", counters.rejected);
    out += "# TYPE wmfc_uptime_seconds gauge\n";
    out += fmt::format("wmfc_uptime_seconds {:.3f}\n",
                       std::chrono::duration<double>(Clock::now() - started).count());
    return out;
  }

  void routes() {
    const int threads = options.workers + options.queue + 4;  // + room for /healthz, /metrics
    const int waiting = options.connection_queue;
    server.new_task_queue = [threads, waiting] { return new ConnectionPool(threads, waiting); };
    server.set_payload_max_length(options.max_body_bytes);
    server.set_keep_alive_timeout(static_cast<time_t>(std::ceil(options.keep_alive_timeout_s)));
    server.set_keep_alive_max_count(static_cast<std::size_t>(options.keep_alive_max));
    server.Post("/classify", [this](const httplib::Request& req, httplib::Response& res) {
      handle_classify(req, res);
    });
    server.Get("/healthz", [this](const httplib::Request&, httplib::Response& res) {
      set_json(res, 200,
               {{"status", "ok"},
                {"metric", detector.function->metric()},
                {"quantile", detector.function->quantile()},
                {"resolution", {detector.width, detector.height}},
                {"skip", detector.skip},
                {"uptime_s", std::chrono::duration<double>(Clock::now() - started).count()}});
    });
    server.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(metrics_text(), "text/plain; version=0.0.4");
    });
    // Every status >= 400 that a handler did not answer itself (413 body too large, 404, 405,
    // malformed multipart) gets a JSON error too.
    server.set_error_handler(httplib::Server::HandlerWithResponse(
        [this](const httplib::Request& req, httplib::Response& res) {
          if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
          // cpp-httplib answers 400 to a request it could not read to the end.
          if (current_stream != nullptr && current_stream->timed_out()) {
            set_error(
                res, 408,
                fmt::format("{} {}: {}", req.method, req.path, Server::timeout_message(options)));
            return httplib::Server::HandlerResponse::Handled;
          }
          std::string message = fmt::format("{} {}: {}", req.method, req.path, reason(res.status));
          if (res.status == 413) {
            message +=
                fmt::format(" (the body limit is {} bytes, --max-body-mb)", options.max_body_bytes);
          }
          set_error(res, res.status, message);
          return httplib::Server::HandlerResponse::Handled;
        }));
    server.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          std::string message = "internal error";
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            message += std::string(": ") + e.what();
          } catch (...) {
          }
          set_error(res, 500, message);
        });
    server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.responses[{path_label(req.path), res.status}];
    });
  }
};

LiveServer::LiveServer(const LiveDetector& detector, ServeOptions options)
    : impl_(std::make_unique<Impl>(detector, std::move(options))) {
  const ServeOptions& o = impl_->options;
  if (o.workers < 1) throw UsageError("--workers: must be >= 1, got " + std::to_string(o.workers));
  if (o.queue < 0) throw UsageError("--queue: must be >= 0, got " + std::to_string(o.queue));
  if (o.max_frames < 2) {
    throw UsageError("--max-frames: must be >= 2, got " + std::to_string(o.max_frames));
  }
  for (const auto& [name, value] : {std::pair{"--read-timeout", o.read_timeout_s},
                                    std::pair{"--write-timeout", o.write_timeout_s},
                                    std::pair{"--request-timeout", o.request_timeout_s},
                                    std::pair{"--keep-alive-timeout", o.keep_alive_timeout_s}}) {
    if (!(value > 0) || value > 86400) {
      throw UsageError(fmt::format("{}: must be in (0, 86400] seconds, got {}", name, value));
    }
  }
  if (o.connection_queue < 0) {
    throw UsageError("--connection-queue: must be >= 0, got " + std::to_string(o.connection_queue));
  }
  if (o.keep_alive_max < 1) {
    throw UsageError("--keep-alive-max: must be >= 1, got " + std::to_string(o.keep_alive_max));
  }
  impl_->routes();
}

LiveServer::~LiveServer() = default;

int LiveServer::bind() {
  ServeOptions& o = impl_->options;
  if (o.port == 0) {
    o.port = impl_->server.bind_to_any_port(o.host);
    if (o.port < 0) throw UsageError(o.host + ": cannot bind any port on this address");
  } else if (!impl_->server.bind_to_port(o.host, o.port)) {
    throw UsageError(
        fmt::format("{}:{}: cannot bind (port in use, or not an address of this "
                    "machine?)",
                    o.host, o.port));
  }
  return o.port;
}

void LiveServer::listen() {
  impl_->server.listen_after_bind();
}

void LiveServer::stop() {
  impl_->server.stop();
}

std::string LiveServer::answer_raw(const std::string& request) {
  return impl_->server.answer(request);
}

std::string LiveServer::metrics_text() const {
  return impl_->metrics_text();
}

}  // namespace wmfc::cli
