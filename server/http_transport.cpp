#include "http_transport.hpp"
#include "request_origin.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <optional>

#include <nlohmann/json.hpp>

#include "job_submission.hpp"

namespace magalign {

using Clock = std::chrono::steady_clock;

namespace {

const char* reason(int status) {
  switch (status) {
    case 400: return "Bad Request";
    case 408: return "Request Timeout";
    case 411: return "Length Required";
    case 431: return "Request Header Fields Too Large";
    case 503: return "Service Unavailable";
    default: return "Error";
  }
}

// A whole answer written by the transport itself (the request never reaches httplib);
// the connection is closed after it.
std::string refusal(int status, const RequestError& e, const std::string& extra_headers = "") {
  const std::string body = e.body().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  return "HTTP/1.1 " + std::to_string(status) + " " + reason(status) +
         "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\nConnection: close\r\nX-Content-Type-Options: nosniff\r\n" + extra_headers + "\r\n" + body;
}

// Writes all of data within timeout; false when the peer is gone or too slow.
bool write_all(int fd, const char* data, std::size_t size, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (size > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd, POLLOUT, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// How the bytes at the start of a connection's buffer frame one request.
struct Framing {
  enum Kind { incomplete, complete, refused } kind = incomplete;
  std::size_t length = 0;        // complete: head plus body
  bool wants_continue = false;   // incomplete body after "Expect: 100-continue"
  std::string answer;            // refused: the whole answer
};

// Frames the request at the start of buf, which it may edit: leading empty lines go, and an
// "Expect: 100-continue" header is answered here (so httplib does not answer it again).
// scanned: how far earlier calls looked for the end of the head (each byte is looked at once).
Framing frame(std::string& buf, const TransportOptions& o, std::size_t& scanned) {
  Framing f;
  if (scanned == 0) {
    std::size_t lead = 0;
    while (lead < buf.size() && (buf[lead] == '\r' || buf[lead] == '\n')) ++lead;
    buf.erase(0, lead);
  }
  const auto end = buf.find("\r\n\r\n", scanned > 3 ? scanned - 3 : 0);
  scanned = end == std::string::npos ? buf.size() : 0;
  if (end == std::string::npos || end + 4 > o.max_head_bytes) {
    if (buf.size() <= o.max_head_bytes && end == std::string::npos) return f;
    f.kind = Framing::refused;
    f.answer = refusal(431, RequestError("the request line and headers are larger than " +
                                         std::to_string(o.max_head_bytes) + " bytes")
                                .with_limit("max_head_bytes", o.max_head_bytes));
    return f;
  }
  const std::size_t head = end + 4;
  auto refuse = [&](int status, const std::string& message) {
    f.kind = Framing::refused;
    f.answer = refusal(status, RequestError(message));
    return f;
  };
  const std::string method = buf.substr(0, buf.find(' '));
  std::optional<unsigned long long> length;
  std::size_t expect_begin = std::string::npos, expect_end = 0;
  std::size_t pos = buf.find("\r\n") + 2;
  while (pos < end + 2) {
    const std::size_t eol = buf.find("\r\n", pos);
    const std::string line = buf.substr(pos, eol - pos);
    if (line.empty() || line[0] == ' ' || line[0] == '\t')
      return refuse(400, "a header line is empty or folded (obsolete line folding is not accepted)");
    const auto colon = line.find(':');
    if (colon == std::string::npos) return refuse(400, "a header line has no colon: \"" + line.substr(0, 80) + "\"");
    const std::string name = header_lower(line.substr(0, colon)), value = header_trim(line.substr(colon + 1));
    if (name.find_first_of(" \t") != std::string::npos) return refuse(400, "a header name contains white space");
    if (name == "transfer-encoding")
      return refuse(411, "request bodies with Transfer-Encoding (" + value.substr(0, 40) +
                             ") are not accepted: send the body with a Content-Length");
    if (name == "content-length") {
      if (value.empty() || value.size() > 18 || value.find_first_not_of("0123456789") != std::string::npos)
        return refuse(400, "Content-Length must be a decimal number of bytes, got \"" + value.substr(0, 40) + "\"");
      const unsigned long long n = std::stoull(value);
      if (length && *length != n) return refuse(400, "the request has two different Content-Length headers");
      length = n;
    }
    if (name == "expect") {
      if (header_lower(value) != "100-continue") return refuse(400, "Expect supports only 100-continue");
      expect_begin = pos;
      expect_end = eol + 2;
    }
    pos = eol + 2;
  }
  const unsigned long long body = length.value_or(0);
  if ((method == "GET" || method == "HEAD") && body > 0)
    return refuse(400, "a " + method + " request must not carry a body (Content-Length " + std::to_string(body) + ")");
  if (body > o.max_body_bytes) {
    f.kind = Framing::refused;
    f.answer = refusal(400, RequestError("the body is larger than max_body_bytes = " + std::to_string(o.max_body_bytes) +
                                         " bytes")
                                .with_limit("max_body_bytes", o.max_body_bytes));
    return f;
  }
  std::size_t head_len = head;
  if (expect_begin != std::string::npos) {
    buf.erase(expect_begin, expect_end - expect_begin);
    head_len -= expect_end - expect_begin;
    f.wants_continue = buf.size() < head_len + body;
  }
  f.length = head_len + static_cast<std::size_t>(body);
  if (buf.size() >= f.length) {
    f.kind = Framing::complete;
    f.wants_continue = false;
  }
  return f;
}

std::string address_text(const sockaddr_storage& a, int& port) {
  char host[NI_MAXHOST] = "", serv[NI_MAXSERV] = "";
  if (getnameinfo(reinterpret_cast<const sockaddr*>(&a), sizeof a, host, sizeof host, serv, sizeof serv,
                  NI_NUMERICHOST | NI_NUMERICSERV) != 0)
    return "";
  port = std::atoi(serv);
  return host;
}

}  // namespace

struct HttpServer::Connection {
  int fd = -1;
  std::string buf;            // received, not yet answered
  Clock::time_point deadline;  // of the current wait
  bool idle = true;           // between requests (keep-alive), else inside a request's head or body
  bool sent_continue = false;
  bool body_phase = false;
  std::size_t scanned = 0;    // of the head so far
  std::size_t length = 0;     // of the request, once its head is in
  std::size_t requests = 0;
};

namespace {

// One request of a connection as httplib reads it: its bytes from memory, answers to the socket.
class RequestStream : public httplib::Stream {
 public:
  RequestStream(int fd, const std::string& bytes, std::chrono::milliseconds write_timeout)
      : fd_(fd), bytes_(bytes), write_timeout_(write_timeout) {}
  bool is_readable() const override { return at_ < bytes_.size(); }
  bool is_writable() const override {
    pollfd p{fd_, POLLOUT, 0};
    return ::poll(&p, 1, static_cast<int>(write_timeout_.count())) > 0 && !(p.revents & (POLLERR | POLLHUP));
  }
  ssize_t read(char* ptr, std::size_t size) override {
    const std::size_t n = std::min(size, bytes_.size() - at_);
    std::copy_n(bytes_.data() + at_, n, ptr);
    at_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, std::size_t size) override {
    return write_all(fd_, ptr, size, write_timeout_) ? static_cast<ssize_t>(size) : -1;
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (getpeername(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0) ip = address_text(a, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0) ip = address_text(a, port);
  }
  socket_t socket() const override { return fd_; }

 private:
  int fd_;
  const std::string& bytes_;
  std::size_t at_ = 0;
  std::chrono::milliseconds write_timeout_;
};

// Runs every task on the thread that enqueues it: httplib's accept loop, whose task (handing
// the socket to the poll thread) is short.
class InlineQueue : public httplib::TaskQueue {
 public:
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override {}
};

constexpr std::chrono::milliseconds kWriteTimeout{5000};

}  // namespace

HttpServer::HttpServer(TransportOptions options) : options_(options) {
  pool_ = std::make_unique<httplib::ThreadPool>(static_cast<std::size_t>(std::max(1, options_.threads)));
  own_pool_ = std::make_unique<httplib::ThreadPool>(1);
  new_task_queue = [] { return new InlineQueue; };
  // As httplib announces them in Keep-Alive.
  keep_alive_timeout_sec_ = std::max<time_t>(1, options_.keep_alive.count() / 1000);
  keep_alive_max_count_ = options_.max_requests_per_connection;
  if (::pipe2(wake_fd_, O_NONBLOCK | O_CLOEXEC) != 0) throw std::runtime_error("cannot create a pipe");
  poller_ = std::thread([this] { poll_loop(); });
}

HttpServer::~HttpServer() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake();
  poller_.join();
  pool_->shutdown();  // the answers under way end (event streams end with the hub)
  own_pool_->shutdown();
  for (auto& c : waiting_) ::close(c->fd);
  for (auto& c : incoming_) ::close(c->fd);
  ::close(wake_fd_[0]);
  ::close(wake_fd_[1]);
}

void HttpServer::wake() {
  const char c = 1;
  [[maybe_unused]] const auto n = ::write(wake_fd_[1], &c, 1);
}

bool HttpServer::process_and_close_socket(socket_t sock) {
  auto conn = std::make_shared<Connection>();
  conn->fd = sock;
  conn->deadline = Clock::now() + options_.header_timeout;
  conn->idle = false;
  {
    std::lock_guard lock(mutex_);
    if (!stopping_ && open_ < options_.max_connections) {
      ++open_;
      incoming_.push_back(std::move(conn));
      conn = nullptr;
    }
  }
  if (conn) {
    const std::string answer =
        refusal(503, RequestError("the server has " + std::to_string(options_.max_connections) +
                                  " connections open, its most; try again in a moment")
                         .with_limit("max_connections", options_.max_connections),
                "Retry-After: 1\r\n");
    write_all(sock, answer.data(), answer.size(), std::chrono::milliseconds(200));
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
    return false;
  }
  wake();
  return true;
}

void HttpServer::close_connection(const std::shared_ptr<Connection>& conn) {
  ::shutdown(conn->fd, SHUT_RDWR);
  ::close(conn->fd);
  std::lock_guard lock(mutex_);
  --open_;
}

void HttpServer::back_to_poll(std::shared_ptr<Connection> conn) {
  {
    std::lock_guard lock(mutex_);
    if (!stopping_) {
      incoming_.push_back(std::move(conn));
      conn = nullptr;
    }
  }
  if (conn) close_connection(conn);
  else wake();
}

void HttpServer::dispatch(std::shared_ptr<Connection> conn) {
  const std::string& b = conn->buf;
  const auto method_end = b.find(' ');
  const auto target_end = method_end == std::string::npos ? method_end : b.find(' ', method_end + 1);
  bool own = false;
  if (target_end != std::string::npos && (b.compare(0, method_end, "GET") == 0 || b.compare(0, method_end, "HEAD") == 0)) {
    const std::string target = b.substr(method_end + 1, target_end - method_end - 1);
    own = std::find(options_.own_thread_paths.begin(), options_.own_thread_paths.end(), target) !=
          options_.own_thread_paths.end();
  }
  (own ? own_pool_ : pool_)->enqueue([this, conn] { serve(conn); });
}

void HttpServer::poll_loop() {
  std::vector<pollfd> fds;
  char chunk[16384];
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return;
      for (auto& c : incoming_) waiting_.push_back(std::move(c));
      incoming_.clear();
    }
    const auto now = Clock::now();
    auto next = now + std::chrono::seconds(1);
    fds.assign(1, pollfd{wake_fd_[0], POLLIN, 0});
    for (const auto& c : waiting_) {
      fds.push_back(pollfd{c->fd, POLLIN, 0});
      next = std::min(next, c->deadline);
    }
    const auto wait_ms = std::max<long>(0, std::chrono::duration_cast<std::chrono::milliseconds>(next - now).count() + 1);
    const int r = ::poll(fds.data(), fds.size(), static_cast<int>(wait_ms));
    if (r < 0 && errno != EINTR) return;
    if (fds[0].revents & POLLIN)
      while (::read(wake_fd_[0], chunk, sizeof chunk) > 0) {
      }
    std::vector<std::shared_ptr<Connection>> keep;
    const auto t = Clock::now();
    // Reads what c has sent; false when c left the poll (closed, refused, or handed to the pool).
    auto receive = [&](const std::shared_ptr<Connection>& c, Clock::time_point at) {
      const ssize_t n = ::recv(c->fd, chunk, sizeof chunk, MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return true;
      if (n <= 0) {
        close_connection(c);
        return false;
      }
      if (c->idle) {
        c->idle = false;
        c->deadline = at + options_.header_timeout;
      }
      c->buf.append(chunk, static_cast<std::size_t>(n));
      if (c->length > 0) {  // the head was framed: only the rest of the body is awaited
        if (c->buf.size() < c->length) return true;
        dispatch(c);
        return false;
      }
      const Framing f = frame(c->buf, options_, c->scanned);
      if (f.kind == Framing::refused) {
        write_all(c->fd, f.answer.data(), f.answer.size(), std::chrono::milliseconds(200));
        close_connection(c);
        return false;
      }
      if (f.kind == Framing::complete) {
        dispatch(c);
        return false;
      }
      if (f.length > 0) {  // the head is in: the body has its own deadline
        c->body_phase = true;
        c->length = f.length;
        c->deadline = at + options_.body_timeout;
      }
      if (f.wants_continue && !c->sent_continue) {
        c->sent_continue = true;
        static const std::string cont = "HTTP/1.1 100 Continue\r\n\r\n";
        write_all(c->fd, cont.data(), cont.size(), std::chrono::milliseconds(200));
      }
      return true;
    };
    for (std::size_t i = 0; i < waiting_.size(); ++i) {
      auto& c = waiting_[i];
      const short ev = r > 0 ? fds[i + 1].revents : 0;
      if ((ev & (POLLIN | POLLHUP | POLLERR)) && !receive(c, t)) continue;  // closed, or a request is in
      if (t >= c->deadline) {
        if (!c->idle && !c->buf.empty()) {
          const std::string answer =
              refusal(408, RequestError(std::string("the request was not received in time: its ") +
                                        (c->body_phase ? "body within " + std::to_string(options_.body_timeout.count())
                                                       : "head within " + std::to_string(options_.header_timeout.count())) +
                                        " ms"));
          write_all(c->fd, answer.data(), answer.size(), std::chrono::milliseconds(200));
        }
        close_connection(c);
        continue;
      }
      keep.push_back(std::move(c));
    }
    waiting_ = std::move(keep);
  }
}

// Answers the request at the start of conn's buffer; then a pipelined one that is complete
// goes through dispatch() again (it may belong on the other pool), a partial one back to
// the poll thread.
void HttpServer::serve(const std::shared_ptr<Connection>& conn) {
  for (bool first = true;; first = false) {
    conn->scanned = 0;
    conn->length = 0;
    const Framing f = frame(conn->buf, options_, conn->scanned);
    if (f.kind == Framing::refused) {
      write_all(conn->fd, f.answer.data(), f.answer.size(), std::chrono::milliseconds(200));
      return close_connection(conn);
    }
    if (f.kind == Framing::incomplete) {
      conn->body_phase = f.length > 0;
      conn->length = f.length;
      conn->sent_continue = f.wants_continue;
      if (f.wants_continue) {
        static const std::string cont = "HTTP/1.1 100 Continue\r\n\r\n";
        write_all(conn->fd, cont.data(), cont.size(), std::chrono::milliseconds(200));
      }
      if (conn->buf.empty()) {
        conn->idle = true;
        conn->deadline = Clock::now() + options_.keep_alive;
      } else {  // the start of a pipelined request
        conn->idle = false;
        conn->deadline = Clock::now() + (conn->body_phase ? options_.body_timeout : options_.header_timeout);
      }
      return back_to_poll(conn);
    }
    if (!first) return dispatch(conn);
    const std::string request = conn->buf.substr(0, f.length);
    conn->buf.erase(0, f.length);
    RequestStream strm(conn->fd, request, kWriteTimeout);
    bool closed = false;
    const bool last = ++conn->requests >= options_.max_requests_per_connection;
    const bool ok = process_request(strm, last, closed, nullptr);
    if (!ok || closed || last) return close_connection(conn);
  }
}

}  // namespace magalign
