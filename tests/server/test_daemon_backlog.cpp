// The listen backlog of magalignd. Clients that open a connection per request (a monitor's
// health check, httplib's client without keep-alive, curl in a loop) arrive in bursts; a
// connection the kernel cannot queue for accept() waits for a SYN retransmit, 1 s and then
// 3 s. httplib's default backlog of 5 made /health take 1 s and 2 s under bench_load
// (issue 15).
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include "daemon_harness.hpp"

namespace e2e {
namespace {

// While the daemon accepts nothing (stopped), the kernel completes as many handshakes as
// the backlog holds: all 100 of a burst.
TEST(DaemonTransport, ListenBacklogHoldsABurstOfConnections) {
  Daemon d(workers(1));
  d.start();
  ASSERT_EQ(::kill(d.pid(), SIGSTOP), 0);
  constexpr int kBurst = 100;
  std::vector<int> fds;
  for (int i = 0; i < kBurst; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    ASSERT_GE(fd, 0);
    fds.push_back(fd);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(d.port()));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const int rc = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ASSERT_TRUE(rc == 0 || errno == EINPROGRESS) << std::strerror(errno);
  }
  // Loopback handshakes take microseconds; a dropped SYN is retried only after 1 s.
  std::this_thread::sleep_for(300ms);
  int connected = 0;
  for (const int fd : fds) {
    pollfd p{fd, POLLOUT, 0};
    int err = -1;
    socklen_t len = sizeof err;
    if (::poll(&p, 1, 0) == 1 && ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) ++connected;
  }
  ASSERT_EQ(::kill(d.pid(), SIGCONT), 0);
  for (const int fd : fds) ::close(fd);
  EXPECT_EQ(connected, kBurst) << "connections queued for accept() in a burst of " << kBurst;
  auto c = d.client(5);
  const auto r = c->Get(kApi + "/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

}  // namespace
}  // namespace e2e
