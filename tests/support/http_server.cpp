#include "support/http_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace mira::test {

HttpServer::HttpServer(std::vector<HttpReply> replies) : replies_(std::move(replies)) {
  if (replies_.empty()) throw std::invalid_argument("HttpServer needs at least one reply");
  Listen();
}

HttpServer::HttpServer(HttpResponder responder) : responder_(std::move(responder)) { Listen(); }

namespace {

// A TCP socket bound to 127.0.0.1:`port` (0: an ephemeral one); sets `bound` to the port it got.
int BoundLoopbackSocket(int port, int& bound) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("socket");
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    throw std::runtime_error("bind 127.0.0.1:" + std::to_string(port));
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  bound = ntohs(addr.sin_port);
  return fd;
}

}  // namespace

void HttpServer::Listen() {
  listen_fd_ = BoundLoopbackSocket(0, port_);
  if (::listen(listen_fd_, 16) != 0) throw std::runtime_error("listen");
  thread_ = std::thread([this] { Serve(); });
}

HttpServer::~HttpServer() {
  stop_ = true;
  thread_.join();
  ::close(listen_fd_);
}

std::string HttpServer::BaseUrl() const {
  return "http://127.0.0.1:" + std::to_string(port_) + "/v1";
}

std::vector<std::string> HttpServer::Requests() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return requests_;
}

void HttpServer::Serve() {
  size_t next = 0;
  while (!stop_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    const int fd = ::accept(listen_fd_, nullptr, nullptr);
    if (fd < 0) continue;
    workers_.emplace_back([this, fd, index = next++] { Handle(fd, index); });
  }
  for (std::thread& t : workers_) t.join();
}

void HttpServer::Handle(int fd, size_t index) {
  // Read the headers, then Content-Length bytes of body.
  std::string data;
  char buf[4096];
  size_t header_end = std::string::npos;
  size_t want = 0;
  while (true) {
    pollfd q{fd, POLLIN, 0};
    if (::poll(&q, 1, 2000) <= 0) break;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    data.append(buf, static_cast<size_t>(n));
    if (header_end == std::string::npos) {
      header_end = data.find("\r\n\r\n");
      if (header_end != std::string::npos) {
        std::string lower = data.substr(0, header_end);
        for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        const size_t cl = lower.find("content-length:");
        want = cl == std::string::npos ? 0 : std::stoul(lower.substr(cl + 15));
      }
    }
    if (header_end != std::string::npos && data.size() >= header_end + 4 + want) break;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    requests_.push_back(data);
  }
  HttpReply reply;
  if (responder_) {
    std::lock_guard<std::mutex> lock(responder_mutex_);
    reply = responder_(index, data);
  } else {
    reply = replies_[std::min(index, replies_.size() - 1)];
  }
  if (reply.delay_ms > 0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(reply.delay_ms);
    while (!stop_ && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  if (!reply.drop) {
    std::ostringstream out;
    out << "HTTP/1.1 " << reply.status << " Scripted\r\n";
    out << "Content-Type: application/json\r\n";
    for (const std::string& h : reply.headers) out << h << "\r\n";
    out << "Content-Length: " << reply.body.size() << "\r\nConnection: close\r\n\r\n" << reply.body;
    const std::string text = out.str();
    const size_t total = std::min(text.size(), reply.cut_after);
    const size_t piece = reply.trickle_bytes > 0 ? reply.trickle_bytes : total;
    size_t sent = 0;
    while (sent < total && !stop_) {
      if (reply.trickle_bytes > 0 && reply.trickle_ms > 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(reply.trickle_ms));
      }
      const size_t end = std::min(total, sent + piece);
      bool failed = false;
      while (sent < end) {
        const ssize_t n = ::send(fd, text.data() + sent, end - sent, MSG_NOSIGNAL);
        if (n <= 0) {
          failed = true;
          break;
        }
        sent += static_cast<size_t>(n);
      }
      if (failed) break;
    }
  }
  ::close(fd);
}

std::string RequestBody(const std::string& request) {
  const size_t at = request.find("\r\n\r\n");
  return at == std::string::npos ? "" : request.substr(at + 4);
}

std::string ChatBody(const std::string& content, bool with_logprobs, double logprob) {
  nlohmann::json choice = {{"index", 0},
                           {"message", {{"role", "assistant"}, {"content", content}}},
                           {"finish_reason", "stop"}};
  if (with_logprobs) {
    nlohmann::json tokens = nlohmann::json::array();
    std::istringstream words(content);
    std::string w;
    while (words >> w) tokens.push_back({{"token", w}, {"logprob", logprob}});
    choice["logprobs"] = {{"content", tokens}};
  }
  return nlohmann::json{{"id", "x"},
                        {"model", "served-model"},
                        {"choices", nlohmann::json::array({choice})},
                        {"usage", {{"prompt_tokens", 11}, {"completion_tokens", 7}}}}
      .dump();
}

RefusingPort::RefusingPort() : RefusingPort(0) {}

RefusingPort::RefusingPort(int port) { fd_ = BoundLoopbackSocket(port, port_); }

RefusingPort::~RefusingPort() { ::close(fd_); }

std::string RefusingPort::BaseUrl() const {
  return "http://127.0.0.1:" + std::to_string(port_) + "/v1";
}

}  // namespace mira::test
