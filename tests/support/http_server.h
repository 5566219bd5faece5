// A small HTTP/1.1 server on 127.0.0.1 for network tests: it answers each connection, in the
// order they are accepted, with the next scripted reply (status, headers, body, optional delay,
// a slow trickle, a cut-off response, or a dropped connection) on a thread of its own, and
// records what it was sent. The reply can also be chosen per request by a function.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace mira::test {

struct HttpReply {
  int status = 200;
  std::vector<std::string> headers;  // "Name: value"
  std::string body;
  int delay_ms = 0;                      // wait before answering (a hang past the client's timeout)
  bool drop = false;                     // close the connection without answering
  size_t trickle_bytes = 0;              // > 0: send the response this many bytes at a time,
  int trickle_ms = 0;                    // waiting this long before each piece
  size_t cut_after = std::string::npos;  // close after this many bytes of the response
};

// Chooses the reply to the request number `index` (0 = first accepted) from its headers and
// body as sent. Called on the connection's thread, one call at a time.
using HttpResponder = std::function<HttpReply(size_t index, const std::string& request)>;

class HttpServer {
 public:
  // Listens on an ephemeral port; replies are used in order, the last one repeats.
  explicit HttpServer(std::vector<HttpReply> replies);
  // Listens on an ephemeral port and answers each request with what `responder` returns.
  explicit HttpServer(HttpResponder responder);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int Port() const { return port_; }
  std::string BaseUrl() const;  // "http://127.0.0.1:<port>/v1"
  // Requests received so far: headers and body as sent.
  std::vector<std::string> Requests() const;

 private:
  void Listen();
  void Serve();
  void Handle(int fd, size_t index);

  std::vector<HttpReply> replies_;
  HttpResponder responder_;  // set: used instead of replies_
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::mutex responder_mutex_;
  std::vector<std::string> requests_;
  std::thread thread_;
  std::vector<std::thread> workers_;  // one per connection, so a hang delays no other request
};

// The request body of `request` (what follows the headers).
std::string RequestBody(const std::string& request);

// A chat-completions body with one choice of `content`, with token log-probs `logprob` per
// token (whitespace-separated) unless `with_logprobs` is false.
std::string ChatBody(const std::string& content, bool with_logprobs, double logprob = -0.05);

// A port on 127.0.0.1 that refuses connections: a socket bound to it without listening, held
// until destruction, so no other test's server can take the port meanwhile (a port merely
// closed can be handed to a server of a test running in parallel).
class RefusingPort {
 public:
  RefusingPort();                   // an ephemeral port
  explicit RefusingPort(int port);  // that port (e.g. one a server just closed); throws if taken
  ~RefusingPort();
  RefusingPort(const RefusingPort&) = delete;
  RefusingPort& operator=(const RefusingPort&) = delete;
  int Port() const { return port_; }
  std::string BaseUrl() const;  // "http://127.0.0.1:<port>/v1"

 private:
  int fd_ = -1;
  int port_ = 0;
};

}  // namespace mira::test
