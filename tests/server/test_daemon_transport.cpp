// magalignd end to end as an attacker (or an unlucky proxy) talks to it over raw sockets:
// slow and never-ending requests, more event streams than threads, chunked and huge
// requests, a body smuggling a second request, pipelining, foreign Host and Origin
// headers, a flood of bad tokens through a proxy. Each test failed on the daemon before
// the fix it covers (issue 15).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <atomic>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

// A plain TCP connection to the daemon.
class Raw {
 public:
  explicit Raw(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~Raw() {
    if (fd_ >= 0) ::close(fd_);
  }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;
  bool ok() const { return fd_ >= 0; }

  // False once the peer has closed or reset.
  bool send(const std::string& s) {
    std::size_t at = 0;
    while (at < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + at, s.size() - at, MSG_NOSIGNAL);
      if (n <= 0) return false;
      at += static_cast<std::size_t>(n);
    }
    return true;
  }

  // Everything until the peer closes, or until timeout, or until until(text) holds.
  std::string read(std::chrono::milliseconds timeout, const std::function<bool(const std::string&)>& until = {}) {
    std::string out;
    const auto deadline = Clock::now() + timeout;
    closed_ = false;
    for (;;) {
      if (until && until(out)) return out;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) return out;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) return out;
      char buf[65536];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        closed_ = true;
        return out;
      }
      out.append(buf, static_cast<std::size_t>(n));
    }
  }
  // Whether the last read ended because the peer closed the connection.
  bool closed() const { return closed_; }

 private:
  int fd_ = -1;
  bool closed_ = false;
};

int count_answers(const std::string& text) {
  int n = 0;
  for (auto at = text.find("HTTP/1.1 "); at != std::string::npos; at = text.find("HTTP/1.1 ", at + 1)) ++n;
  return n;
}

int status_of(const std::string& answer) {
  return answer.rfind("HTTP/1.1 ", 0) == 0 ? std::atoi(answer.c_str() + 9) : 0;
}

// GET /api/v1/health with a fresh connection and a short client timeout; the seconds it
// took, or a negative number without an answer.
double health_seconds(const Daemon& d) {
  const auto t0 = Clock::now();
  auto c = d.client(3);
  c->set_connection_timeout(3, 0);
  const auto r = c->Get(kApi + "/health");
  if (!r || r->status != 200) return -1;
  return seconds_since(t0);
}

std::string request(const std::string& head_lines) { return head_lines + "\r\n"; }

long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

// 40 connections send their request heads a byte at a time (slowloris): with 4 HTTP
// threads, /health still answers at once, and a head not finished within
// --http-header-timeout is answered 408 and closed.
TEST(DaemonTransport, SlowClientsHoldNoThread) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--http-threads", "4", "--http-header-timeout", "2"};
  Daemon d(o);
  d.start();
  std::vector<std::unique_ptr<Raw>> slow;
  for (int i = 0; i < 40; ++i) {
    slow.push_back(std::make_unique<Raw>(d.port()));
    ASSERT_TRUE(slow.back()->ok());
    slow.back()->send("GET /api/v1/health HTTP/1.1\r\n");
  }
  const std::string rest = "Host: 127.0.0.1\r\nX-Slow: 1\r\n";
  double worst = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    for (auto& s : slow) s->send(rest.substr(k, 1));
    const double t = health_seconds(d);
    ASSERT_GE(t, 0) << "/health did not answer while 40 clients sent slowly";
    worst = std::max(worst, t);
    std::this_thread::sleep_for(150ms);
  }
  EXPECT_LT(worst, 1.0);
  // The 2 s for the head run out: 408, then closed.
  const std::string answer = slow.front()->read(5s);
  EXPECT_EQ(status_of(answer), 408) << answer.substr(0, 300);
  EXPECT_TRUE(slow.front()->closed());
}

// A body sent slowly holds no thread either, and is timed out by --http-body-timeout.
TEST(DaemonTransport, SlowBodyHoldsNoThread) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--http-threads", "2", "--http-body-timeout", "1"};
  Daemon d(o);
  d.start();
  std::vector<std::unique_ptr<Raw>> slow;
  for (int i = 0; i < 10; ++i) {
    slow.push_back(std::make_unique<Raw>(d.port()));
    slow.back()->send("POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                      "Content-Length: 100\r\n\r\n{");
  }
  EXPECT_GE(health_seconds(d), 0);
  EXPECT_LT(health_seconds(d), 1.0);
  const std::string answer = slow.front()->read(4s);
  EXPECT_EQ(status_of(answer), 408) << answer.substr(0, 300);
}

// Event streams are capped in all and per client, answering 503 with Retry-After and the
// limit's name; the threads left answer /health whatever the streams do.
TEST(DaemonTransport, EventStreamsAreCapped) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--http-threads", "6", "--max-event-streams-per-user", "2"};
  Daemon d(o);
  d.start();
  d.submit(long_spec("runs", 200));
  const std::int64_t queued = d.submit(long_spec("waits", 200));
  const std::string path = kApi + "/jobs/" + std::to_string(queued) + "/events";
  std::vector<std::unique_ptr<Raw>> streams;
  auto open_stream = [&] {
    auto s = std::make_unique<Raw>(d.port());
    s->send(request("GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
    const std::string head = s->read(3s, [](const std::string& t) { return t.find("\r\n\r\n") != std::string::npos; });
    streams.push_back(std::move(s));
    return head;
  };
  EXPECT_EQ(status_of(open_stream()), 200);
  EXPECT_EQ(status_of(open_stream()), 200);
  const std::string third = open_stream();
  EXPECT_EQ(status_of(third), 503) << third.substr(0, 400);
  EXPECT_NE(third.find("Retry-After:"), std::string::npos);
  // Whatever the answer, a body follows: read it whole.
  const std::string body = third + streams.back()->read(1s, [](const std::string& t) { return t.find("}\n") != std::string::npos; });
  EXPECT_NE(body.find("max_event_streams_per_user"), std::string::npos) << body.substr(0, 400);
  for (int i = 0; i < 5; ++i) EXPECT_GE(health_seconds(d), 0) << "health with two streams open";
}

TEST(DaemonTransport, EventStreamsLeaveThreadsForHealth) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--http-threads", "6"};  // 3 streams at most
  Daemon d(o);
  d.start();
  d.submit(long_spec("runs", 200));
  const std::int64_t queued = d.submit(long_spec("waits", 200));
  std::vector<std::unique_ptr<Raw>> streams;
  int refused = 0;
  for (int i = 0; i < 10; ++i) {
    auto s = std::make_unique<Raw>(d.port());
    s->send(request("GET " + kApi + "/jobs/" + std::to_string(queued) + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
    const std::string head = s->read(2s, [](const std::string& t) { return t.find("\r\n\r\n") != std::string::npos; });
    if (status_of(head) == 503) ++refused;
    streams.push_back(std::move(s));
  }
  EXPECT_EQ(refused, 7);
  const double t = health_seconds(d);
  EXPECT_GE(t, 0) << "/health did not answer with 10 streams asked for";
  EXPECT_LT(t, 1.0);
}

// A chunked upload is refused with 411 before any of it is kept; a request head with no end
// is refused at 64 KiB (431), not buffered whole.
TEST(DaemonTransport, ChunkedAndEndlessRequestsAreRefused) {
  Daemon d(workers(1));
  d.start();
  {
    Raw r(d.port());
    r.send("POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
           "Transfer-Encoding: chunked\r\n\r\n10\r\n{\"spec\":{}}      \r\n");
    const std::string answer = r.read(3s);
    EXPECT_EQ(status_of(answer), 411) << answer.substr(0, 300);
    EXPECT_TRUE(r.closed());
  }
  const long before = rss_kib(d.pid());
  {
    Raw r(d.port());
    const std::string block(1 << 20, 'A');
    r.send("GET /");
    int sent = 0;
    for (; sent < 64 && r.send(block); ++sent) {
    }
    const std::string answer = r.read(3s);
    EXPECT_LT(sent, 64) << "64 MiB of request line were taken in";
    if (!answer.empty()) {
      EXPECT_EQ(status_of(answer), 431) << answer.substr(0, 300);
    }
  }
  const long after = rss_kib(d.pid());
  EXPECT_LT(after - before, 16 * 1024) << "RSS " << before << " -> " << after << " KiB";
  EXPECT_EQ(d.get("/jobs").j.value("total", -1), 0);
  EXPECT_GE(health_seconds(d), 0);
}

// A GET with a body: the body is never read as a second request (it cancelled a job).
TEST(DaemonTransport, BodyOfGetIsNoRequest) {
  Daemon d(workers(1));
  d.start();
  d.submit(long_spec("runs", 200));
  const std::int64_t queued = d.submit(long_spec("waits", 200));
  const std::string smuggled =
      "POST /api/v1/jobs/" + std::to_string(queued) + "/cancel HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n";
  Raw r(d.port());
  r.send("GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: " + std::to_string(smuggled.size()) +
         "\r\n\r\n" + smuggled);
  const std::string answers = r.read(3s);
  EXPECT_LE(count_answers(answers), 1) << answers.substr(0, 600);
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(d.job(queued).value("state", ""), "queued");
  EXPECT_EQ(status_of(answers), 400) << answers.substr(0, 300);
}

// Requests sent back to back on one connection are all answered, in order.
TEST(DaemonTransport, PipelinedRequestsAreAnswered) {
  Daemon d(workers(1));
  d.start();
  Raw r(d.port());
  const std::string one = request("GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  const std::string two = request("GET /api/v1/presets HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  const std::string three = request("GET /api/v1/me HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n");
  r.send(one + two + three);
  const std::string answers = r.read(5s);
  EXPECT_EQ(count_answers(answers), 3) << answers.substr(0, 300);
  const auto health = answers.find("\"status\":\"ok\""), presets = answers.find("\"presets\""),
             me = answers.find("\"auth\"");
  EXPECT_TRUE(health < presets && presets < me && me != std::string::npos);
}

// DNS rebinding: a Host that is not a name of the daemon answers 421; IP literals,
// localhost and --allowed-hosts pass.
TEST(DaemonTransport, ForeignHostIsRefused) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--allowed-hosts", "magalign.lab.example"};
  Daemon d(o);
  d.start();
  auto get_with_host = [&](const std::string& host) {
    Raw r(d.port());
    r.send(request("GET /api/v1/jobs HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n"));
    return status_of(r.read(3s));
  };
  EXPECT_EQ(get_with_host("rebind.attacker.example:" + std::to_string(d.port())), 421);
  EXPECT_EQ(get_with_host("127.0.0.1:" + std::to_string(d.port())), 200);
  EXPECT_EQ(get_with_host("localhost:" + std::to_string(d.port())), 200);
  EXPECT_EQ(get_with_host("[::1]:" + std::to_string(d.port())), 200);
  EXPECT_EQ(get_with_host("Magalign.Lab.Example"), 200);
}

// A form on another site cannot cancel a job: a foreign Origin answers 403, a form's
// content type 400; the dashboard's own Origin passes.
TEST(DaemonTransport, CrossSiteFormsAreRefused) {
  Daemon d(workers(1));
  d.start();
  d.submit(long_spec("runs", 200));
  const std::int64_t queued = d.submit(long_spec("waits", 200));
  const std::string cancel = kApi + "/jobs/" + std::to_string(queued) + "/cancel";
  auto c = d.client();
  auto r = to_reply(c->Post(cancel, httplib::Headers{{"Origin", "http://attacker.example"}}, "", "application/json"));
  EXPECT_TRUE(is_error(r, 403)) << describe(r);
  r = to_reply(c->Post(cancel, "a=1", "application/x-www-form-urlencoded"));
  EXPECT_TRUE(is_error(r, 400, "/headers/Content-Type")) << describe(r);
  r = to_reply(c->Post(cancel, "", "application/x-www-form-urlencoded"));
  EXPECT_TRUE(is_error(r, 400, "/headers/Content-Type")) << describe(r);
  r = to_reply(c->Post(cancel, "x=y", "text/plain"));
  EXPECT_TRUE(is_error(r, 400, "/headers/Content-Type")) << describe(r);
  r = to_reply(c->Post(cancel, httplib::Headers{{"Origin", "null"}}, "", "application/json"));
  EXPECT_TRUE(is_error(r, 403)) << describe(r);
  EXPECT_EQ(d.job(queued).value("state", ""), "queued");
  const std::string own = "http://127.0.0.1:" + std::to_string(d.port());
  r = to_reply(c->Post(cancel, httplib::Headers{{"Origin", own}}, "", "application/json"));
  EXPECT_EQ(r.status, 200) << describe(r);
  EXPECT_EQ(d.job(queued).value("state", ""), "cancelled");
}

// Behind a proxy every client is the proxy's address: a flood of bad tokens is throttled by
// the address X-Forwarded-For names (trusted only from --trusted-proxy), and /health and
// the dashboard's files are never throttled.
TEST(DaemonTransport, RateLimitByForwardedAddress) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--auth", "on", "--rate-limit", "5", "--trusted-proxy", "127.0.0.1"};
  Daemon d(o);
  fs::create_directories(d.dir() / "web");
  std::ofstream(d.dir() / "web" / "index.html") << "<!doctype html><title>m</title>\n";
  d.start();
  auto c = d.client();
  int throttled = 0;
  for (int i = 0; i < 60; ++i) {
    const auto r = c->Get(kApi + "/jobs", httplib::Headers{{"Authorization", "Bearer nope"},
                                                           {"X-Forwarded-For", "203.0.113.9"}});
    if (r && r->status == 429) ++throttled;
  }
  EXPECT_GT(throttled, 30) << "the flooding address was not throttled";
  for (int i = 0; i < 20; ++i) {
    const auto h = c->Get(kApi + "/health", httplib::Headers{{"X-Forwarded-For", "203.0.113.9"}});
    ASSERT_TRUE(h);
    EXPECT_EQ(h->status, 200);
    const auto page = c->Get("/", httplib::Headers{{"X-Forwarded-For", "203.0.113.9"}});
    ASSERT_TRUE(page);
    EXPECT_EQ(page->status, 200);
  }
  // Another client behind the same proxy is not throttled for it.
  const auto other = c->Get(kApi + "/jobs", httplib::Headers{{"X-Forwarded-For", "198.51.100.7"}});
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 401);
}

// Without --trusted-proxy the header is the client's own word: ignored.
TEST(DaemonTransport, ForwardedForIgnoredWithoutTrustedProxy) {
  DaemonOptions o = workers(1);
  o.extra_args = {"--auth", "on", "--rate-limit", "5"};
  Daemon d(o);
  d.start();
  auto c = d.client();
  int throttled = 0;
  for (int i = 0; i < 40; ++i) {
    const auto r = c->Get(kApi + "/jobs", httplib::Headers{{"X-Forwarded-For", "192.0.2." + std::to_string(i)}});
    if (r && r->status == 429) ++throttled;
  }
  EXPECT_GT(throttled, 20) << "a client escaped the limit by naming other addresses";
}

}  // namespace
}  // namespace e2e
