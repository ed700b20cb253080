#include "serve/connection.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace wmfc {
namespace {

using Clock = std::chrono::steady_clock;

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
    closing_ = false;
    written_ = 0;
  }
  // Whether a read or write of this request gave up: silent too long, or past its deadline.
  bool timed_out() const { return timed_out_; }
  // Whether the answer to this request ends the connection (DeadlineServer::close_after_answer).
  bool closing() const { return closing_; }
  void set_closing() { closing_ = true; }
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
  bool closing_ = false;
  std::size_t written_ = 0;
  std::vector<char> buffer_;
  std::size_t buffered_ = 0;
};

// The connection the calling worker thread serves (nullptr in answer_raw): the error handler asks
// it whether a request failed because the client was too slow.
thread_local DeadlineStream* current_stream = nullptr;

// True on the accepting thread while it turns a connection away (ConnectionPool::enqueue).
thread_local bool turning_away = false;

// new_connection_pool's pool: a connection beyond the bound runs on the accepting thread with
// `turning_away` set.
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

// A small answer written outside the routes, closing the connection.
void write_answer(DeadlineStream& stream, int status, const char* reason,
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

// After an answer given before the request's body was read: the client may still be sending it.
// Closing a socket with unread bytes makes TCP send a reset, which can destroy the answer before
// the client reads it, so the write side is shut first and what arrives is read and dropped for
// at most a second (a lingering close).
void drain_and_close(int sock) {
  ::shutdown(sock, SHUT_WR);
  const auto end = Clock::now() + std::chrono::seconds(1);
  char sink[4096];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0) break;
    pollfd p{sock, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(left.count()));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) break;
    const ssize_t n = ::recv(sock, sink, sizeof sink, 0);
    if (n <= 0) break;
  }
}

}  // namespace

httplib::TaskQueue* new_connection_pool(int threads, int max_waiting) {
  return new ConnectionPool(threads, max_waiting);
}

DeadlineServer::DeadlineServer(const ServeOptions& options,
                               std::function<void(int status)> on_answer)
    : options_(options), on_answer_(std::move(on_answer)) {}

std::string DeadlineServer::answer(const std::string& request) {
  MemoryStream stream(request);
  bool closed = false;
  process_request(stream, true, closed, nullptr);
  return stream.written();
}

bool DeadlineServer::current_request_timed_out() {
  return current_stream != nullptr && current_stream->timed_out();
}

void DeadlineServer::close_after_answer() {
  if (current_stream != nullptr) current_stream->set_closing();
}

std::string DeadlineServer::timeout_message(const ServeOptions& o) {
  return fmt::format(
      "request not received in time (at most {} s of silence, --read-timeout, and {} s in "
      "all, --request-timeout)",
      o.read_timeout_s, o.request_timeout_s);
}

bool DeadlineServer::process_and_close_socket(socket_t sock) {
  DeadlineStream stream(sock, options_);
  if (turning_away) {
    // Beyond --connection-queue: answered before its request is read. The answer is small and
    // the socket new, so the write does not wait on the client.
    write_answer(stream, 503, "Service Unavailable",
                 fmt::format("busy: every connection thread is taken and the connection queue "
                             "is full (--connection-queue {}); retry later",
                             options_.connection_queue));
    on_answer_(503);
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
      write_answer(stream, 408, "Request Timeout", timeout_message(options_));
      on_answer_(408);
      break;
    }
    if (stream.closing()) {
      drain_and_close(sock);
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

}  // namespace wmfc
