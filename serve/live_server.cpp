#include "serve/live_server.h"

#include <fmt/format.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/image.h"
#include "serve/connection.h"

namespace wmfc {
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

// cpp-httplib reads Content-Length with strtoull and then waits for that many bytes: "-1" and a
// 20-digit length both read as ~1.8e19, so such a request held its connection until
// --read-timeout and was answered 408. Checked here before any of the body is read: the status
// (400 for a length that is not a decimal number or two different lengths, 413 for one above the
// body limit) and, for 400, the message; nothing for a request without a bad length.
std::optional<std::pair<int, std::string>> content_length_problem(const httplib::Request& req,
                                                                  std::size_t max_body_bytes) {
  const auto [first, last] = req.headers.equal_range("Content-Length");
  std::optional<std::string> length;
  for (auto it = first; it != last; ++it) {
    const std::string& value = it->second;
    const bool digits = !value.empty() && std::all_of(value.begin(), value.end(), [](char c) {
      return c >= '0' && c <= '9';
    });
    if (!digits) {
      return std::pair{400, "Content-Length: expected a number of bytes, got '" + value + "'"};
    }
    if (length && *length != value) {
      return std::pair{400, "Content-Length: two different lengths, " + *length + " and " + value};
    }
    length = value;
  }
  if (!length) return std::nullopt;
  const std::string_view significant =
      std::string_view(*length).substr(std::min(length->find_first_not_of('0'), length->size()));
  // 19 digits fit in 64 bits; a longer length is above any body limit.
  if (significant.size() > 19 || std::stoull(std::string(significant.empty() ? "0" : significant)) >
                                     max_body_bytes) {
    return std::pair{413, std::string()};
  }
  return std::nullopt;
}

std::string path_label(const std::string& path) {
  return path == "/classify" || path == "/healthz" || path == "/metrics" ? path : "other";
}

}  // namespace

struct LiveServer::Impl {
  const DetectorParts& detector;
  ServeOptions options;
  DeadlineServer server;
  Admission admission;
  mutable std::mutex mutex;
  Counters counters;
  Clock::time_point started = Clock::now();

  Impl(const DetectorParts& d, ServeOptions o)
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
      cv::Mat frame;
      try {
        frame = decode_image(part.content, what);  // a torn or tiny frame is never scored
      } catch (const DataError& e) {
        throw HttpError{400, e.what()};
      }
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
    const std::unique_ptr<InspectionEngine> engine = detector.engine(fps);
    const std::int64_t limit = detector.source_frames_for(detector.trim_frames);
    std::int64_t used = 0;
    for (const cv::Mat& frame : frames) {
      if (limit > 0 && used == limit) break;
      engine->push(frame);
      ++used;
    }
    return final_json(engine->finish(), used, frames[static_cast<std::size_t>(used - 1)]);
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
    server.new_task_queue = [threads, waiting] { return new_connection_pool(threads, waiting); };
    server.set_payload_max_length(options.max_body_bytes);
    server.set_keep_alive_timeout(static_cast<time_t>(std::ceil(options.keep_alive_timeout_s)));
    server.set_keep_alive_max_count(static_cast<std::size_t>(options.keep_alive_max));
    server.Post("/classify", [this](const httplib::Request& req, httplib::Response& res) {
      handle_classify(req, res);
    });
    server.Get("/healthz", [this](const httplib::Request&, httplib::Response& res) {
      set_json(res, 200,
               {{"status", "ok"},
                {"metric", detector.decider->key()},
                {"quantile", detector.decider->quantile()},
                {"resolution", {detector.width, detector.height}},
                {"skip", detector.skip},
                {"uptime_s", std::chrono::duration<double>(Clock::now() - started).count()}});
    });
    server.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(metrics_text(), "text/plain; version=0.0.4");
    });
    server.set_pre_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) {
          const auto problem = content_length_problem(req, options.max_body_bytes);
          if (!problem) return httplib::Server::HandlerResponse::Unhandled;
          // The body is not read: the connection cannot carry another request.
          DeadlineServer::close_after_answer();
          res.status = problem->first;  // 413: the error handler gives the limit
          if (!problem->second.empty()) {
            set_error(res, problem->first,
                      fmt::format("{} {}: {}", req.method, req.path, problem->second));
          }
          return httplib::Server::HandlerResponse::Handled;
        });
    // Every status >= 400 that a handler did not answer itself (413 body too large, 404, 405,
    // malformed multipart) gets a JSON error too.
    server.set_error_handler(httplib::Server::HandlerWithResponse(
        [this](const httplib::Request& req, httplib::Response& res) {
          if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
          // cpp-httplib answers 400 to a request it could not read to the end.
          if (DeadlineServer::current_request_timed_out()) {
            set_error(res, 408,
                      fmt::format("{} {}: {}", req.method, req.path,
                                  DeadlineServer::timeout_message(options)));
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

LiveServer::LiveServer(const DetectorParts& detector, ServeOptions options)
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

}  // namespace wmfc
