#pragma once
// A cache server for the tests: Bazel's HTTP cache protocol (GET, HEAD and PUT of
// /PREFIX/ac/KEY and /PREFIX/cas/SHA256) on 127.0.0.1, at a port the kernel picks, kept in memory
// and served on a thread per connection (it counts how many are open at once). Written from the
// protocol's description, not from kiln's client, so that the two can disagree.
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace kiln::clitest {

class CacheTestServer {
 public:
  CacheTestServer() {
    listener_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t size = sizeof a;
    if (listener_ < 0 || ::bind(listener_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(listener_, 16) != 0 || ::getsockname(listener_, reinterpret_cast<sockaddr*>(&a), &size) != 0 ||
        ::pipe2(stop_, O_CLOEXEC) != 0)
      throw std::runtime_error(std::string("test server: ") + std::strerror(errno));
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~CacheTestServer() {
    [[maybe_unused]] const ssize_t n = ::write(stop_[1], "x", 1);
    thread_.join();
    for (auto& c : connections_) c.join();
    ::close(listener_);
    ::close(stop_[0]);
    ::close(stop_[1]);
  }
  CacheTestServer(const CacheTestServer&) = delete;
  CacheTestServer& operator=(const CacheTestServer&) = delete;

  int port() const { return port_; }
  std::string url(const std::string& prefix = "/team") const {
    return "http://127.0.0.1:" + std::to_string(port_) + prefix;
  }

  // What it holds, by path ("/team/cas/..."), and every request it was sent ("PUT /team/ac/...").
  std::map<std::string, std::string> objects() const {
    std::lock_guard l(lock_);
    return objects_;
  }
  std::vector<std::string> requests() const {
    std::lock_guard l(lock_);
    return requests_;
  }
  void put(const std::string& path, const std::string& bytes) {
    std::lock_guard l(lock_);
    objects_[path] = bytes;
  }

  std::atomic<int> put_status{200};     // what every PUT gets: 403 makes a read-only cache (and stores nothing)
  std::atomic<int> get_status{0};       // where not 0, what every GET and HEAD gets (500: a broken server)
  std::atomic<bool> chunked{false};     // replies in chunks (Transfer-Encoding: chunked), not Content-Length
  std::atomic<bool> basic_auth{false};  // requests without "Authorization: Basic a2lsbjpzM2NyZXQ=" get 401
  std::atomic<bool> web_page{false};    // a web server, not a cache: 200 and a page for every GET and HEAD
  // GETs of cas/ paths holding this text (a SHA-256): 200 and the whole length said, then half the
  // body, then closed (bazel-remote's answer where a stored copy fails its checksum).
  std::string cut_short;
  std::atomic<std::size_t> max_put_bytes{0};          // where not 0, a PUT of a larger body gets 413
  std::atomic<int> latency_ms{0};                     // each reply waits this long (a server across a WAN)
  int most_at_once() const { return most_at_once_; }  // requests it was answering at one time

 private:
  void serve() {
    for (;;) {
      pollfd p[2] = {{listener_, POLLIN, 0}, {stop_[0], POLLIN, 0}};
      if (::poll(p, 2, -1) < 0 && errno == EINTR) continue;
      if (p[1].revents) return;
      const int fd = ::accept4(listener_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) continue;
      timeval t{10, 0};  // a test that hangs fails instead
      ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &t, sizeof t);
      std::lock_guard l(lock_);
      connections_.emplace_back([this, fd] {
        const int now = ++at_once_;
        for (int most = most_at_once_; now > most && !most_at_once_.compare_exchange_weak(most, now);) {
        }
        answer(fd);
        --at_once_;
        ::close(fd);
      });
    }
  }

  void answer(int fd) {
    std::string in;
    char chunk[65536];
    std::size_t head_end;
    while ((head_end = in.find("\r\n\r\n")) == std::string::npos) {
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n <= 0) return;
      in.append(chunk, std::size_t(n));
    }
    const std::string head = in.substr(0, head_end);
    std::string body = in.substr(head_end + 4);
    const std::string method = head.substr(0, head.find(' '));
    const std::size_t target_start = method.size() + 1;
    const std::string path = head.substr(target_start, head.find(' ', target_start) - target_start);
    std::size_t length = 0;
    for (const char* name : {"\r\nContent-Length:", "\r\ncontent-length:"})
      if (const auto at = head.find(name); at != std::string::npos)
        length = std::stoul(head.substr(at + std::strlen(name)));
    const bool authorised = !basic_auth || head.find("\r\nAuthorization: Basic a2lsbjpzM2NyZXQ=") != std::string::npos;
    while (method == "PUT" && body.size() < length) {
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n <= 0) return;
      body.append(chunk, std::size_t(n));
    }
    int status = 404;
    std::string reply;
    {
      std::lock_guard l(lock_);
      requests_.push_back(method + " " + path);
      if (!authorised) {
        status = 401;
      } else if (method == "PUT") {
        status = max_put_bytes && body.size() > max_put_bytes ? 413 : int(put_status);
        if (status == 200) objects_[path] = body;
      } else if (get_status != 0) {
        status = get_status;
      } else if (web_page) {
        status = 200;
        reply = "<!doctype html><title>Not a cache</title>";
      } else if (auto o = objects_.find(path); o != objects_.end()) {
        status = 200;
        reply = o->second;
      }
    }
    if (latency_ms) std::this_thread::sleep_for(std::chrono::milliseconds(int(latency_ms)));
    std::string out = "HTTP/1.1 " + std::to_string(status) + (status == 200 ? " OK" : " Not OK") + "\r\n";
    const bool with_body = status == 200 && method == "GET";
    if (with_body && !cut_short.empty() && path.find("/cas/" + cut_short) != std::string::npos) {
      out += "Content-Length: " + std::to_string(reply.size()) + "\r\nConnection: close\r\n\r\n" +
             reply.substr(0, reply.size() / 2);
      [[maybe_unused]] const ssize_t n = ::send(fd, out.data(), out.size(), MSG_NOSIGNAL);
      return;
    }
    if (web_page && status == 200) out += "Content-Type: text/html; charset=utf-8\r\n";
    if (with_body && chunked) {
      out += "Transfer-Encoding: chunked\r\n\r\n";
      for (std::size_t i = 0; i < reply.size(); i += 1000) {
        const std::string piece = reply.substr(i, 1000);
        char size[32];
        std::snprintf(size, sizeof size, "%zx\r\n", piece.size());
        out += size + piece + "\r\n";
      }
      out += "0\r\n\r\n";
    } else {
      out += "Content-Length: " +
             std::to_string(method == "HEAD" && status == 200 ? reply.size()
                            : with_body                       ? reply.size()
                                                              : 0) +
             "\r\nConnection: close\r\n\r\n";
      if (with_body) out += reply;
    }
    for (std::size_t sent = 0; sent < out.size();) {
      const ssize_t n = ::send(fd, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return;
      sent += std::size_t(n);
    }
  }

  int listener_ = -1, port_ = 0;
  int stop_[2] = {-1, -1};
  std::thread thread_;
  std::vector<std::thread> connections_;  // under lock_
  std::atomic<int> at_once_{0}, most_at_once_{0};
  mutable std::mutex lock_;
  std::map<std::string, std::string> objects_;
  std::vector<std::string> requests_;
};

}  // namespace kiln::clitest
