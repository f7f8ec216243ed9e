#include "serve_http.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <functional>
#include <string>
#include <system_error>
#include <thread>

namespace tuner_cli {

namespace {

using Clock = std::chrono::steady_clock;

thread_local bool t_close_after_response = false;
thread_local bool t_inline = false;  // a task run on the accepting thread (ConnectionThreads)

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// Waits until `fd` is ready for `events`, `until` passes or the server stops (checked every
// 100 ms). True when ready.
bool wait_for(int fd, short events, Clock::time_point until, const std::atomic<socket_t>& server) {
  for (;;) {
    if (server.load() == INVALID_SOCKET) return false;
    const auto left = until - Clock::now();
    if (left <= Clock::duration::zero()) return false;
    const int ms = static_cast<int>(std::clamp<long long>(
        std::chrono::duration_cast<std::chrono::milliseconds>(left).count() + 1, 1, 100));
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, ms);
    if (r > 0) return true;
    if (r < 0 && errno != EINTR) return false;
  }
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage a{};
  socklen_t len = sizeof a;
  const int r = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &len)
                     : ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ip.clear();
  port = 0;
  if (r != 0) return;
  char buf[INET6_ADDRSTRLEN] = {};
  if (a.ss_family == AF_INET) {
    const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
    ::inet_ntop(AF_INET, &v4->sin_addr, buf, sizeof buf);
    port = ntohs(v4->sin_port);
  } else if (a.ss_family == AF_INET6) {
    const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
    ::inet_ntop(AF_INET6, &v6->sin6_addr, buf, sizeof buf);
    port = ntohs(v6->sin6_port);
  }
  ip = buf;
}

// A socket stream whose reads share one deadline per request phase and one byte budget per
// request (HttpLimits); writes wait at most request_timeout_s each.
class DeadlineStream final : public httplib::Stream {
 public:
  DeadlineStream(int fd, const std::atomic<socket_t>& server, const HttpLimits& limits)
      : fd_(fd), server_(server), limits_(limits) {}

  bool buffered() const { return off_ < size_; }
  /// A read of this connection hit its deadline or byte budget: no further request is read.
  bool cut_off() const { return cut_off_; }
  void begin_request() {
    deadline_ = Clock::now() + seconds(limits_.header_timeout_s);
    bytes_ = 0;
    writing_ = false;
  }
  void begin_body() { deadline_ = Clock::now() + seconds(limits_.request_timeout_s); }

  bool is_readable() const override {
    return buffered() || wait_for(fd_, POLLIN, deadline_, server_);
  }
  bool is_writable() const override {
    return wait_for(fd_, POLLOUT, writing_ ? write_deadline_ : Clock::now() + write_window(),
                    server_);
  }

  ssize_t read(char* ptr, size_t size) override {
    if (!buffered()) {
      if (bytes_ >= limits_.max_request_bytes || !wait_for(fd_, POLLIN, deadline_, server_)) {
        cut_off_ = true;
        return -1;
      }
      const size_t want = std::min(sizeof buf_, limits_.max_request_bytes - bytes_);
      const ssize_t n = ::recv(fd_, buf_, want, 0);
      if (n <= 0) return n;
      bytes_ += static_cast<size_t>(n);
      off_ = 0;
      size_ = static_cast<size_t>(n);
    }
    const size_t n = std::min(size, size_ - off_);
    std::memcpy(ptr, buf_ + off_, n);
    off_ += n;
    return static_cast<ssize_t>(n);
  }

  // The whole response within request_timeout_s of its first byte: a client that reads
  // slowly is cut off like one that writes slowly. Sends do not block (a partial send is
  // fine: httplib writes the rest).
  ssize_t write(const char* ptr, size_t size) override {
    if (!writing_) {
      writing_ = true;
      write_deadline_ = Clock::now() + write_window();
    }
    if (!wait_for(fd_, POLLOUT, write_deadline_, server_)) {
      cut_off_ = true;
      return -1;
    }
    const ssize_t n = ::send(fd_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return 0;
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_of(fd_, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_of(fd_, false, ip, port);
  }
  socket_t socket() const override { return fd_; }

 private:
  const int fd_;
  const std::atomic<socket_t>& server_;
  const HttpLimits& limits_;
  Clock::duration write_window() const { return seconds(limits_.request_timeout_s); }
  Clock::time_point deadline_{};
  Clock::time_point write_deadline_{};
  bool writing_ = false;
  size_t bytes_ = 0;
  char buf_[4096];
  size_t off_ = 0, size_ = 0;
  bool cut_off_ = false;
};

// One thread per connection (httplib's ThreadPool would queue a new client behind slow ones).
// Beyond `cap` threads the task runs on the accepting thread, where it is answered 503 at once.
class ConnectionThreads final : public httplib::TaskQueue {
 public:
  explicit ConnectionThreads(int cap) : cap_(cap) {}
  void enqueue(std::function<void()> fn) override {
    bool inline_run = false;
    {
      std::lock_guard<std::mutex> lock(m_);
      inline_run = running_ >= cap_;
      if (!inline_run) ++running_;
    }
    if (!inline_run) {
      try {
        std::thread([this, fn] {
          fn();
          std::lock_guard<std::mutex> lock(m_);
          --running_;
          done_.notify_all();
        }).detach();
        return;
      } catch (const std::system_error&) {  // no thread to be had: answer 503 here
        std::lock_guard<std::mutex> lock(m_);
        --running_;
      }
    }
    t_inline = true;
    fn();
    t_inline = false;
  }
  void shutdown() override {
    std::unique_lock<std::mutex> lock(m_);
    done_.wait(lock, [this] { return running_ == 0; });
  }

 private:
  const int cap_;
  std::mutex m_;
  std::condition_variable done_;
  int running_ = 0;
};

void refuse_busy(int fd) {
  static const std::string body =
      "{\"error\": \"the server has too many connections; retry later\"}\n";
  const std::string response =
      "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nConnection: "
      "close\r\nRetry-After: 1\r\nContent-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body;
  ::send(fd, response.data(), response.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

// Closes after the peer has had the response: the write side first, then what the peer still
// sends (an unread body) is drained for a moment, so that closing with unread bytes does not
// reset the connection and discard the response on the way.
void lingering_close(int fd, int ms) {
  ::shutdown(fd, SHUT_WR);
  char buf[4096];
  const auto until = Clock::now() + std::chrono::milliseconds(ms);
  size_t drained = 0;
  while (drained < (256u << 10)) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n <= 0) break;
    drained += static_cast<size_t>(n);
  }
  ::close(fd);
}

}  // namespace

GuardedServer::GuardedServer(const HttpLimits& limits) : limits_(limits) {
  const int cap = limits_.max_connections + 16;  // the extra threads only answer 503
  new_task_queue = [cap] { return new ConnectionThreads(cap); };
}

void close_connection_after_response() {
  t_close_after_response = true;
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  bool ret = false;
  // On the accepting thread (no connection thread left) a connection is only ever refused:
  // serving it there would stop every accept while it lasts.
  if (live_.fetch_add(1) >= limits_.max_connections || t_inline) {
    refuse_busy(sock);
  } else {
    DeadlineStream strm(sock, svr_sock_, limits_);
    for (size_t left = keep_alive_max_count_; left > 0; --left) {
      // Keep-alive: wait for the next request (or its pipelined bytes).
      if (!strm.buffered() &&
          !wait_for(sock, POLLIN, Clock::now() + seconds(limits_.idle_timeout_s), svr_sock_))
        break;
      strm.begin_request();
      bool closed = false;
      t_close_after_response = false;
      ret = process_request(strm, left == 1, closed,
                            [&strm](httplib::Request&) { strm.begin_body(); });
      if (!ret || closed || strm.cut_off() || t_close_after_response) break;
    }
  }
  live_.fetch_sub(1);
  lingering_close(sock, t_inline ? 20 : 200);
  return ret;
}

}  // namespace tuner_cli
