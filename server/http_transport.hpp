// The connections of magalignd's HTTP server. httplib 0.11 gives each connection a thread
// from accept to close: a client that sends its request slowly (or never), or keeps an idle
// connection open, holds one. Here one poll thread reads every connection until a whole
// request (head and body) is in memory, within a deadline and a size, and only then hands
// it to a thread of the pool, which answers it from memory: a thread of the pool never
// waits for a client to send. The poll thread frames each request once (Content-Length);
// whatever httplib reads or skips, the next request starts where that framing says, so a
// body can never be read as a request. Pipelined requests are answered in order.
#pragma once

#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace magalign {

struct TransportOptions {
  int threads = 32;                              // answering requests, event streams included
  std::chrono::milliseconds header_timeout{10000};  // from the first byte of a request to the end of its head
  std::chrono::milliseconds body_timeout{30000};    // from the end of the head to the end of the body
  std::chrono::milliseconds keep_alive{2000};       // an idle connection is closed after this
  std::size_t max_head_bytes = 64 * 1024;           // request line and headers
  std::size_t max_body_bytes = 1 << 20;
  std::size_t max_connections = 1024;  // open at once; more are answered 503 and closed
  std::size_t max_requests_per_connection = 1000;
  // Requests for these paths (GET or HEAD, no query) have a thread of their own, so that a
  // monitor's health check is answered at once however busy the other threads are.
  std::vector<std::string> own_thread_paths = {"/api/v1/health"};
};

class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(TransportOptions options);
  ~HttpServer() override;
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  struct Connection;

 private:
  bool process_and_close_socket(socket_t sock) override;

  void poll_loop();
  void wake();
  // conn's buffer holds a whole request: answer it (and any complete one after it) on a
  // thread of the pool.
  void dispatch(std::shared_ptr<Connection> conn);
  void serve(const std::shared_ptr<Connection>& conn);
  void back_to_poll(std::shared_ptr<Connection> conn);
  void close_connection(const std::shared_ptr<Connection>& conn);

  TransportOptions options_;
  std::unique_ptr<httplib::ThreadPool> pool_, own_pool_;
  int wake_fd_[2] = {-1, -1};
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<Connection>> waiting_, incoming_;
  std::size_t open_ = 0;
  bool stopping_ = false;
  std::thread poller_;
};

}  // namespace magalign
