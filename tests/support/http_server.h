// A small HTTP/1.1 server on 127.0.0.1 for network tests: it answers each connection, in the
// order they are accepted, with the next scripted reply (status, headers, body, optional delay,
// or a dropped connection) on a thread of its own, and records what it was sent.
#pragma once

#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace mira::test {

struct HttpReply {
  int status = 200;
  std::vector<std::string> headers;  // "Name: value"
  std::string body;
  int delay_ms = 0;    // wait before answering (a hang past the client's timeout)
  bool drop = false;   // close the connection without answering
};

class HttpServer {
 public:
  // Listens on an ephemeral port; replies are used in order, the last one repeats.
  explicit HttpServer(std::vector<HttpReply> replies);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int Port() const { return port_; }
  std::string BaseUrl() const;  // "http://127.0.0.1:<port>/v1"
  // Requests received so far: headers and body as sent.
  std::vector<std::string> Requests() const;

 private:
  void Serve();
  void Handle(int fd, size_t index);

  std::vector<HttpReply> replies_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::vector<std::string> requests_;
  std::thread thread_;
  std::vector<std::thread> workers_;  // one per connection, so a hang delays no other request
};

// A chat-completions body with one choice of `content`, with token log-probs `logprob` per
// token (whitespace-separated) unless `with_logprobs` is false.
std::string ChatBody(const std::string& content, bool with_logprobs, double logprob = -0.05);

}  // namespace mira::test
