// The HTTP server of `tuner serve`: cpp-httplib's request parsing and routing, with the
// connection handling replaced so that slow or hostile clients cannot stall the service.
//
// - One thread per connection, at most max_connections at once; a connection beyond that is
//   answered 503 (JSON body) and closed without reading it.
// - Per-request deadlines on the whole read, not on each recv(): the request line and headers
//   within header_timeout_s of the request's first byte wait, the body and the handler within
//   request_timeout_s after the headers; a client that trickles bytes (one header line every
//   few seconds) is cut off at the deadline, and its thread freed.
// - At most max_request_bytes read per request (headers and body, whatever the transfer
//   encoding), so a chunked upload cannot grow past the body limit.
// - Stopping the server (stop()) ends every connection within ~0.1 s.
// The bearer-token check runs in the pre-routing handler, after the headers and before the
// body is read (serve.cpp).
//
// Thread safety: as httplib::Server; the connection bookkeeping is internally synchronised.
#pragma once

#include <httplib.h>

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <mutex>

namespace tuner_cli {

struct HttpLimits {
  int max_connections = 256;        ///< concurrent connections served; more get 503
  double header_timeout_s = 10.0;   ///< request line + headers, from the first byte wait
  double request_timeout_s = 10.0;  ///< body + handler, after the headers
  double idle_timeout_s = 5.0;      ///< keep-alive wait for the next request
  std::size_t max_request_bytes = (1u << 20) + (64u << 10);  ///< per request, headers + body
};

/// Called from a handler (pre-routing included) of GuardedServer: the connection closes after
/// this request's response (for a request whose body was not read, so that its bytes are not
/// taken for the next request).
void close_connection_after_response();

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(const HttpLimits& limits);
  /// Connections being served now.
  int connections() const { return live_.load(); }

 private:
  bool process_and_close_socket(socket_t sock) override;

  HttpLimits limits_;
  std::atomic<int> live_{0};
};

}  // namespace tuner_cli
