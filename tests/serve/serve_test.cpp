// `wmfc serve` end to end with curl on loopback: the decision `wmfc monitor` prints as its final
// line, malformed requests answered 4xx with a JSON error while the server stays up, a burst of
// concurrent requests, the 503 bound, /healthz, /metrics, and a clean stop on SIGINT.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <thread>

#include "serve/live_server.h"
#include "tests/cli/spawn.h"
#include "tests/pipeline/live_fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::test::Child;
using wmfc::test::fixture_frames;
using wmfc::test::json_lines;
using wmfc::test::LiveFixture;
using wmfc::test::read_file;
using wmfc::test::shell_output;
using wmfc::test::wait_until;

namespace {

struct Reply {
  int status = 0;
  std::string body;
  json body_json() const { return json::parse(body); }
};

// A started `wmfc serve`, stopped with SIGINT at the end of its scope.
struct Server {
  Child child;
  int port = 0;
  Server(const LiveFixture& fixture, const fs::path& bands, const std::string& name,
         const std::vector<std::string>& extra) {
    std::vector<std::string> args{"serve", "--bands", bands.string(), "--port", "0"};
    args.insert(args.end(), extra.begin(), extra.end());
    child = wmfc::test::spawn_wmfc(args, -1, fixture.dir / (name + ".out"),
                                   fixture.dir / (name + ".err"));
    const bool up = wait_until([&] { return !json_lines(read_file(child.out)).empty(); }, 60);
    EXPECT_TRUE(up) << read_file(child.err);
    if (up) port = json_lines(read_file(child.out)).front().at("port");
  }
  // Sends `signal`; the exit code.
  int stop(int signal = SIGINT) {
    if (child.pid < 0) return -1;
    ::kill(child.pid, signal);
    const int code = wmfc::test::wait_exit(child, 20);
    child.pid = -1;
    return code;
  }
  ~Server() { stop(); }

  std::string url(const std::string& path) const {
    return "http://127.0.0.1:" + std::to_string(port) + path;
  }
  // curl with `arguments` against `path`.
  Reply curl(const std::string& path, const std::string& arguments = "") const {
    const std::string out =
        shell_output("curl -s -S -w '\\n%{http_code}' " + arguments + " '" + url(path) + "'");
    Reply r;
    const auto cut = out.rfind('\n');
    if (cut == std::string::npos) return r;
    r.body = out.substr(0, cut);
    r.status = std::atoi(out.c_str() + cut + 1);
    return r;
  }
};

// A client on a bare socket, for requests curl will not send: slowly, in pieces.
struct RawClient {
  int fd = -1;
  explicit RawClient(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ~RawClient() {
    if (fd >= 0) ::close(fd);
  }
  bool send(const std::string& bytes) const {
    return ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) ==
           static_cast<ssize_t>(bytes.size());
  }
  // Everything the server sends until it closes the connection or `seconds` pass.
  std::string receive(double seconds) const {
    std::string in;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    char buffer[4096];
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      in.append(buffer, static_cast<std::size_t>(n));
    }
    return in;
  }
};

// The status code and body of a raw HTTP response.
Reply parse_response(const std::string& raw) {
  Reply r;
  if (raw.rfind("HTTP/1.1 ", 0) != 0) return r;
  r.status = std::atoi(raw.c_str() + 9);
  const auto cut = raw.find("\r\n\r\n");
  if (cut != std::string::npos) r.body = raw.substr(cut + 4);
  while (!r.body.empty() && r.body.back() == '\n')
    r.body.pop_back();
  return r;
}

constexpr const char* kBoundary = "wmfcBoundary7MA4YWxk";

// A multipart/form-data body with one `frame` part per file.
std::string multipart_body(const std::vector<fs::path>& files) {
  std::string body;
  for (const fs::path& file : files) {
    body += std::string("--") + kBoundary + "\r\nContent-Disposition: form-data; name=\"frame\"; " +
            "filename=\"" + file.filename().string() + "\"\r\nContent-Type: image/png\r\n\r\n" +
            read_file(file) + "\r\n";
  }
  return body + "--" + kBoundary + "--\r\n";
}

std::string classify_request(const std::string& body) {
  return std::string("POST /classify HTTP/1.1\r\nHost: x\r\n") +
         "Content-Type: multipart/form-data; boundary=" + kBoundary + "\r\n" +
         "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

class Serve : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fixture_ = new LiveFixture();
    const fs::path& dir = fixture_->dir;
    frames_ = dir / "frames";
    fs::create_directories(frames_);
    const auto frames = fixture_frames(6);
    for (std::size_t i = 0; i < frames.size(); ++i)
      cv::imwrite((frames_ / ("frame" + std::to_string(i) + ".png")).string(), frames[i]);
    cv::imwrite((dir / "small.png").string(), fixture_frames(1, 64, 32).front());
    fixture_->tmp.write("notes.txt", "not an image\n");
    // The new user's cases (docs/reliability.md §5): a JPEG cut at 500 bytes, 1x1 PNGs.
    std::vector<uchar> jpeg;
    cv::imencode(".jpg", frames[1], jpeg);
    fixture_->tmp.write("torn.jpg", std::string(jpeg.begin(), jpeg.begin() + 500));
    cv::imwrite((dir / "one.png").string(), cv::Mat(1, 1, CV_8UC3, cv::Scalar(90, 90, 90)));
    // 2 MiB of incompressible noise: above the 1 MiB body limit the servers run with.
    cv::Mat noise(1024, 1024, CV_8UC3);
    cv::RNG(1).fill(noise, cv::RNG::UNIFORM, 0, 255);
    cv::imwrite((dir / "large.png").string(), noise);
    bands_ = new fs::path(fixture_->write_bands("bands.json", 0.0, 1e9));
    server_ = new Server(*fixture_, *bands_, "serve",
                         {"--workers", "2", "--queue", "16", "--max-body-mb", "1"});
  }
  static void TearDownTestSuite() {
    delete server_;
    delete bands_;
    delete fixture_;
  }

  static std::string frame_args(int n) {
    std::string args;
    for (int i = 0; i < n; ++i)
      args += " -F frame=@" + (frames_ / ("frame" + std::to_string(i) + ".png")).string();
    return args;
  }

  static void expect_error(const Reply& r, int status, const std::string& message) {
    EXPECT_EQ(r.status, status) << r.body;
    json j;
    ASSERT_NO_THROW(j = r.body_json()) << r.body;
    EXPECT_EQ(j.at("status"), status);
    EXPECT_NE(j.at("error").get<std::string>().find(message), std::string::npos) << r.body;
    EXPECT_EQ(server_->curl("/healthz").status, 200) << "the server went down";
  }

  static LiveFixture* fixture_;
  static fs::path frames_;
  static fs::path* bands_;
  static Server* server_;
};

LiveFixture* Serve::fixture_ = nullptr;
fs::path Serve::frames_;
fs::path* Serve::bands_ = nullptr;
Server* Serve::server_ = nullptr;

TEST_F(Serve, ClassifyAnswersTheFinalLineOfMonitor) {
  ASSERT_GT(server_->port, 0);
  const Reply r = server_->curl("/classify?fps=10", frame_args(6));
  ASSERT_EQ(r.status, 200) << r.body;
  const std::string monitored =
      shell_output(std::string(WMFC_BINARY) + " --quiet monitor --bands " + bands_->string() +
                   " --source " + frames_.string() + " --fps 10 2>/dev/null");
  const auto lines = json_lines(monitored);
  ASSERT_EQ(lines.size(), 6u) << monitored;
  EXPECT_EQ(r.body_json(), lines.back());
  EXPECT_EQ(r.body_json().at("decision"), "failure");
  EXPECT_EQ(r.body_json().at("action"), "revisit_later");
  // Two frames are enough; the frame rate defaults to the server's --fps (10).
  const Reply two = server_->curl("/classify", frame_args(2));
  ASSERT_EQ(two.status, 200) << two.body;
  EXPECT_EQ(two.body_json().at("pairs"), 1);
  EXPECT_DOUBLE_EQ(two.body_json().at("detection").at("time_s").get<double>(), 0.1);
}

TEST_F(Serve, MalformedRequestsGetJsonErrorsAndTheServerStaysUp) {
  expect_error(server_->curl("/classify", frame_args(1)), 400,
               "a decision needs two or more frames, got 1");
  expect_error(server_->curl("/classify", frame_args(1) + " -F frame=@" +
                                              (fixture_->dir / "notes.txt").string()),
               400, "part 1 ('frame', file 'notes.txt'): not a JPEG or PNG image");
  expect_error(server_->curl("/classify", frame_args(1) + " -F frame=@" +
                                              (fixture_->dir / "small.png").string()),
               400, "64x32 frame, but the first frame is 96x48");
  expect_error(server_->curl("/classify", frame_args(1) + " -F frame=@" +
                                              (fixture_->dir / "large.png").string()),
               413, "request body too large");
  expect_error(server_->curl("/classify", "--data-binary @" + (frames_ / "frame0.png").string() +
                                              " -H 'Content-Type: image/png'"),
               415, "expected a multipart/form-data body");
  expect_error(server_->curl("/classify?fps=-3", frame_args(2)), 400,
               "fps: expected a number > 0, got '-3'");
  expect_error(server_->curl("/nothing"), 404, "no such endpoint");
}

// A torn frame is refused, never scored; a frame too small to hold a dial is named by its size
// (both were answered 200 with a decision and 500 "!dsize.empty()" before).
TEST_F(Serve, TornAndTinyFramesAreAnswered400) {
  expect_error(server_->curl("/classify", frame_args(1) + " -F frame=@" +
                                              (fixture_->dir / "torn.jpg").string()),
               400,
               "part 1 ('frame', file 'torn.jpg'): torn JPEG: the data ends inside a segment, "
               "before its image data (500 bytes; the file was cut off)");
  const std::string one = (fixture_->dir / "one.png").string();
  expect_error(server_->curl("/classify", " -F frame=@" + one + " -F frame=@" + one), 400,
               "part 0 ('frame', file 'one.png') is 1x1: a frame smaller than 16x16 pixels "
               "cannot show a gauge's dial");
}

// A Content-Length that is not a number of bytes, or one far above the body limit, is answered
// at once, before the body (cpp-httplib waited for 1.8e19 bytes until --read-timeout: 408).
TEST_F(Serve, BadContentLengthIsAnsweredAtOnce) {
  const auto ask = [](const std::string& length) {
    RawClient client(server_->port);
    const auto start = std::chrono::steady_clock::now();
    EXPECT_TRUE(client.send("POST /classify HTTP/1.1\r\nHost: x\r\nContent-Type: "
                            "multipart/form-data; boundary=b\r\nContent-Length: " +
                            length + "\r\n\r\n"));
    const std::string raw = client.receive(0.5);  // the read timeout is 5 s
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(took, 1.0);
    return parse_response(raw);
  };
  const Reply huge = ask("12345678901234567890");
  EXPECT_EQ(huge.status, 413);
  EXPECT_EQ(json::parse(huge.body),
            json({{"status", 413},
                  {"error",
                   "POST /classify: request body too large (the body limit is 1048576 bytes, "
                   "--max-body-mb)"}}));
  EXPECT_EQ(ask("99999999999999999999999").status, 413);
  EXPECT_EQ(ask("1048577").status, 413);
  const Reply negative = ask("-1");
  EXPECT_EQ(negative.status, 400);
  EXPECT_EQ(json::parse(negative.body),
            json({{"status", 400},
                  {"error", "POST /classify: Content-Length: expected a number of bytes, got "
                            "'-1'"}}));
  EXPECT_EQ(ask("12x").status, 400);
  // In memory too (the fuzz target's path), and two different lengths.
  const wmfc::DetectorParts detector =
      wmfc::load_detector_parts(*bands_, {wmfc::test::kMetric, 0.9});
  wmfc::LiveServer server(detector, {});
  const Reply two = parse_response(server.answer_raw(
      "POST /classify HTTP/1.1\r\nHost: x\r\nContent-Length: 4\r\nContent-Length: 5\r\n\r\n"
      "abcde"));
  EXPECT_EQ(two.status, 400);
  EXPECT_EQ(json::parse(two.body),
            json({{"status", 400},
                  {"error", "POST /classify: Content-Length: two different lengths, 4 and 5"}}));
  EXPECT_EQ(server_->curl("/healthz").status, 200);
}

TEST_F(Serve, BurstOfConcurrentRequestsIsServed) {
  const int n = 10;
  std::vector<Reply> replies(n);
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i) {
    threads.emplace_back([&, i] {
      replies[static_cast<std::size_t>(i)] = server_->curl("/classify?fps=10", frame_args(6));
    });
  }
  for (auto& t : threads)
    t.join();
  const Reply single = server_->curl("/classify?fps=10", frame_args(6));
  for (const Reply& r : replies) {
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.body_json(), single.body_json());
  }
}

TEST_F(Serve, HealthzAndPrometheusMetrics) {
  const Reply health = server_->curl("/healthz");
  ASSERT_EQ(health.status, 200);
  EXPECT_EQ(health.body_json().at("status"), "ok");
  EXPECT_EQ(health.body_json().at("metric"), "latent_pred_error");
  server_->curl("/classify", frame_args(2));
  server_->curl("/classify", frame_args(1));
  const Reply metrics = server_->curl("/metrics");
  ASSERT_EQ(metrics.status, 200);
  for (const char* line :
       {"wmfc_http_requests_total{path=\"/classify\",code=\"200\"}",
        "wmfc_http_requests_total{path=\"/classify\",code=\"400\"}",
        "wmfc_classify_seconds_bucket{le=\"+Inf\"}", "wmfc_classify_seconds_count",
        "wmfc_http_errors_total", "wmfc_classify_rejected_total 0"}) {
    EXPECT_NE(metrics.body.find(line), std::string::npos) << line << "\n" << metrics.body;
  }
}

TEST_F(Serve, RequestsBeyondTheQueueAreTurnedAway) {
  // One worker, no queue, requests of 60 frames that take a while: of a concurrent burst, some
  // are answered 503 and the rest are decided.
  Server narrow(*fixture_, *bands_, "narrow", {"--workers", "1", "--queue", "0"});
  ASSERT_GT(narrow.port, 0);
  std::string args;
  for (int i = 0; i < 60; ++i)
    args += " -F frame=@" + (frames_ / ("frame" + std::to_string(i % 6) + ".png")).string();
  const int n = 6;
  std::vector<Reply> replies(n);
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i)
    threads.emplace_back(
        [&, i] { replies[static_cast<std::size_t>(i)] = narrow.curl("/classify", args); });
  for (auto& t : threads)
    t.join();
  int ok = 0, busy = 0;
  for (const Reply& r : replies) {
    if (r.status == 200) ++ok;
    if (r.status == 503) {
      ++busy;
      EXPECT_EQ(r.body_json(),
                json({{"status", 503},
                      {"error",
                       "busy: 1 classifications running and 0 queued (--workers 1, --queue 0); "
                       "retry later"}}));
    }
  }
  EXPECT_EQ(ok + busy, n);
  EXPECT_GE(ok, 1);
  EXPECT_GE(busy, 1);
  EXPECT_NE(
      narrow.curl("/metrics").body.find("wmfc_classify_rejected_total " + std::to_string(busy)),
      std::string::npos);
  EXPECT_EQ(narrow.stop(), 0);
}

TEST_F(Serve, SigintStopsTheServerCleanly) {
  Server s(*fixture_, *bands_, "sigint", {});
  ASSERT_GT(s.port, 0);
  ASSERT_EQ(s.curl("/classify", frame_args(3)).status, 200);
  EXPECT_EQ(s.stop(), 0);
  EXPECT_NE(read_file(s.child.err).find("stopped on a stop signal"), std::string::npos)
      << read_file(s.child.err);
  // Nothing listens any more.
  int code = 0;
  shell_output("curl -s -o /dev/null '" + s.url("/healthz") + "'", &code);
  EXPECT_NE(code, 0);
}

}  // namespace

// LiveServer::answer_raw (the fuzz target's entry point) parses a request held in memory through
// the same routes and counters as a connection.
TEST_F(Serve, AnswerRawAnswersARequestHeldInMemory) {
  const wmfc::DetectorParts detector =
      wmfc::load_detector_parts(*bands_, {wmfc::test::kMetric, 0.9});
  wmfc::LiveServer server(detector, {});
  const std::string health = server.answer_raw("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(health.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << health;
  EXPECT_NE(health.find("\"status\":\"ok\""), std::string::npos) << health;
  const std::string wrong_type = server.answer_raw(
      "POST /classify HTTP/1.1\r\nHost: x\r\nContent-Type: text/plain\r\n"
      "Content-Length: 3\r\n\r\nabc");
  EXPECT_EQ(wrong_type.rfind("HTTP/1.1 415 ", 0), 0u) << wrong_type;
  EXPECT_NE(wrong_type.find("multipart/form-data"), std::string::npos) << wrong_type;
  EXPECT_NE(
      server.metrics_text().find("wmfc_http_requests_total{path=\"/classify\",code=\"415\"} 1\n"),
      std::string::npos)
      << server.metrics_text();
  // Found by fuzz_http (fuzz/regressions/fuzz_http): a path that is not UTF-8, quoted in the
  // JSON error, made nlohmann::json throw from the error handler, which ended the server. The
  // byte is now replaced by U+FFFD.
  const std::string odd = server.answer_raw("GET /clas\xBEsify HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(odd.rfind("HTTP/1.1 404 ", 0), 0u) << odd;
  EXPECT_NE(odd.find("GET /clas\xEF\xBF\xBDsify: no such endpoint"), std::string::npos) << odd;
}

// The limits on what one request may be, answered in memory with their exact JSON bodies.
TEST_F(Serve, RequestLimitsAnswerTheirStatusAndExactError) {
  const wmfc::DetectorParts detector =
      wmfc::load_detector_parts(*bands_, {wmfc::test::kMetric, 0.9});
  wmfc::ServeOptions options;
  options.max_frames = 2;
  options.max_body_bytes = 100000;
  wmfc::LiveServer server(detector, options);
  const std::vector<fs::path> three{frames_ / "frame0.png", frames_ / "frame1.png",
                                    frames_ / "frame2.png"};
  const std::string body3 = multipart_body(three);
  ASSERT_LT(body3.size(), options.max_body_bytes);
  const Reply frames = parse_response(server.answer_raw(classify_request(body3)));
  EXPECT_EQ(frames.status, 413);
  EXPECT_EQ(json::parse(frames.body),
            json({{"status", 413}, {"error", "more than 2 frames in one request (--max-frames)"}}));
  const Reply two =
      parse_response(server.answer_raw(classify_request(multipart_body({three[0], three[1]}))));
  EXPECT_EQ(two.status, 200) << two.body;

  const Reply large = parse_response(server.answer_raw(classify_request(std::string(100001, 'x'))));
  EXPECT_EQ(large.status, 413);
  EXPECT_EQ(json::parse(large.body),
            json({{"status", 413},
                  {"error",
                   "POST /classify: request body too large (the body limit is 100000 bytes, "
                   "--max-body-mb)"}}));
  // A multipart body that breaks off inside a part.
  const Reply torn =
      parse_response(server.answer_raw(classify_request(body3.substr(0, body3.size() / 2))));
  EXPECT_EQ(torn.status, 400);
  EXPECT_EQ(json::parse(torn.body),
            json({{"status", 400}, {"error", "POST /classify: bad request"}}));
}

TEST_F(Serve, OutOfRangeTimeoutsAreUsageErrors) {
  const wmfc::DetectorParts detector =
      wmfc::load_detector_parts(*bands_, {wmfc::test::kMetric, 0.9});
  wmfc::ServeOptions options;
  options.request_timeout_s = 0;
  try {
    wmfc::LiveServer server(detector, options);
    FAIL() << "no error";
  } catch (const wmfc::UsageError& e) {
    EXPECT_STREQ(e.what(), "--request-timeout: must be in (0, 86400] seconds, got 0");
  }
}

// A client that trickles its request (a byte every 0.4 s, under the 1 s of silence allowed) is
// answered 408 at the 2 s deadline and let go; the server answers others meanwhile.
TEST_F(Serve, TricklingClientIsAnswered408AtTheRequestDeadline) {
  Server s(*fixture_, *bands_, "slow", {"--read-timeout", "1", "--request-timeout", "2"});
  ASSERT_GT(s.port, 0);
  const std::string expected =
      "request not received in time (at most 1 s of silence, --read-timeout, and 2 s in all, "
      "--request-timeout)";
  const std::string request = classify_request(multipart_body({frames_ / "frame0.png"}));
  // Headers at once, then the body a byte at a time.
  {
    RawClient client(s.port);
    ASSERT_GE(client.fd, 0);
    const auto start = std::chrono::steady_clock::now();
    const auto body_at = request.find("\r\n\r\n") + 4;
    ASSERT_TRUE(client.send(request.substr(0, body_at)));
    std::string raw;
    // Another client is answered meanwhile; from its own thread, so that the trickle goes on
    // while it waits (a slow answer must not make this client fall silent).
    std::thread other;
    int other_status = 0;
    for (std::size_t i = body_at; i < request.size() && raw.empty(); ++i) {
      if (!client.send(request.substr(i, 1))) break;
      if (i == body_at + 1) other = std::thread([&] { other_status = s.curl("/healthz").status; });
      raw = client.receive(0.4);
    }
    raw += client.receive(2);
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (other.joinable()) other.join();
    EXPECT_EQ(other_status, 200);
    const Reply r = parse_response(raw);
    EXPECT_EQ(r.status, 408) << raw;
    EXPECT_EQ(json::parse(r.body),
              json({{"status", 408}, {"error", "POST /classify: " + expected}}));
    EXPECT_GT(took, 1.9);
    EXPECT_LT(took, 4.0);
  }
  // The request line itself a byte at a time: cpp-httplib would close without a word.
  {
    RawClient client(s.port);
    std::string raw;
    for (std::size_t i = 0; i < 20 && raw.empty(); ++i) {
      if (!client.send(request.substr(i, 1))) break;
      raw = client.receive(0.4);
    }
    raw += client.receive(2);
    const Reply r = parse_response(raw);
    EXPECT_EQ(r.status, 408) << raw;
    EXPECT_EQ(json::parse(r.body), json({{"status", 408}, {"error", expected}}));
  }
  // Silent after the headers: the 1 s of silence ends it.
  {
    RawClient client(s.port);
    const auto start = std::chrono::steady_clock::now();
    ASSERT_TRUE(client.send(request.substr(0, request.find("\r\n\r\n") + 10)));
    const Reply r = parse_response(client.receive(3));
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(r.status, 408);
    EXPECT_LT(took, 1.9);
  }
  EXPECT_NE(
      s.curl("/metrics").body.find("wmfc_http_requests_total{path=\"/classify\",code=\"408\"} 2"),
      std::string::npos);
  EXPECT_EQ(s.stop(), 0);
}

// Connections beyond the threads (workers + queue + 4 = 5 here) and the one that may wait for a
// thread are answered 503 at once, unread; the waiting one is served when a thread frees.
TEST_F(Serve, ConnectionsBeyondTheConnectionQueueAreAnswered503AtOnce) {
  Server s(
      *fixture_, *bands_, "connections",
      {"--workers", "1", "--queue", "0", "--connection-queue", "1", "--keep-alive-timeout", "20"});
  ASSERT_GT(s.port, 0);
  std::vector<std::unique_ptr<RawClient>> silent;
  for (int i = 0; i < 5; ++i) {
    silent.push_back(std::make_unique<RawClient>(s.port));
    ASSERT_GE(silent.back()->fd, 0);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // each has a thread now
  const std::string healthz = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  RawClient waiting(s.port);
  ASSERT_TRUE(waiting.send(healthz));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  RawClient turned_away(s.port);
  ASSERT_TRUE(turned_away.send(healthz));
  const Reply busy = parse_response(turned_away.receive(2));
  EXPECT_EQ(busy.status, 503) << busy.body;
  EXPECT_EQ(json::parse(busy.body),
            json({{"status", 503},
                  {"error",
                   "busy: every connection thread is taken and the connection queue is full "
                   "(--connection-queue 1); retry later"}}));
  EXPECT_EQ(waiting.receive(0.3), "") << "served before a thread was free";
  silent.clear();  // their threads see the connections close and take the waiting one
  EXPECT_EQ(parse_response(waiting.receive(5)).status, 200);
  EXPECT_NE(s.curl("/metrics").body.find("wmfc_http_requests_total{path=\"other\",code=\"503\"} 1"),
            std::string::npos);
  EXPECT_EQ(s.stop(), 0);
}

// SIGTERM while a request is half sent: no new connection is accepted, the request in progress
// is answered, then the server exits 0.
TEST_F(Serve, SigtermDrainsTheRequestInProgress) {
  Server s(*fixture_, *bands_, "drain", {});
  ASSERT_GT(s.port, 0);
  const std::string request = classify_request(
      multipart_body({frames_ / "frame0.png", frames_ / "frame1.png", frames_ / "frame2.png"}));
  RawClient client(s.port);
  ASSERT_GE(client.fd, 0);
  ASSERT_TRUE(client.send(request.substr(0, request.size() / 2)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(s.child.pid, SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  int code = 0;
  shell_output("curl -s -m 2 -o /dev/null '" + s.url("/healthz") + "'", &code);
  EXPECT_NE(code, 0) << "a new connection was accepted after SIGTERM";
  ASSERT_TRUE(client.send(request.substr(request.size() / 2)));
  const Reply r = parse_response(client.receive(10));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body).at("pairs"), 2);
  const int exit_code = wmfc::test::wait_exit(s.child, 20);
  s.child.pid = -1;
  EXPECT_EQ(exit_code, 0);
  EXPECT_NE(read_file(s.child.err).find("stopped on a stop signal"), std::string::npos)
      << read_file(s.child.err);
}
