// The daemon's render thread (DESIGN §9, §11): one thread with its own queue owns the one
// OSMesa context. Workers and HTTP handlers hand it (job, step) of a stored frame and never
// draw themselves. Requests someone waits for (a picture asked for over HTTP) go ahead of
// the background work (the snapshot picture of every new frame).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <thread>

#include "job_store.hpp"
#include "scene.hpp"

namespace magalign {

class Renderer;

// The snapshot picture stored with every frame.
RenderOptions snapshot_render_options();

// render() found max_waiting requests already waiting.
class RenderBusy : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The frame asked for is not (any more) in the store.
class FrameGone : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RenderService {
 public:
  using Log = std::function<void(const std::string&)>;
  // Called on the render thread once a snapshot picture is stored.
  using SnapshotListener = std::function<void(std::int64_t job, long step)>;

  RenderService(JobStore& store, std::size_t max_waiting = 16, Log log = {});
  ~RenderService();  // stop()
  RenderService(const RenderService&) = delete;
  RenderService& operator=(const RenderService&) = delete;

  void set_snapshot_listener(SnapshotListener listener);
  void start();
  // Ends the thread after the task in hand; waiting requests fail with RenderBusy.
  void stop();

  // Background: draws the frame's snapshot picture and stores it (skipped when stored).
  void enqueue_snapshot(std::int64_t job, long step);
  // The PNG of the frame drawn with options; with store_as_snapshot the picture is also
  // stored as the frame's snapshot. The future throws FrameGone, std::invalid_argument
  // (options), RenderError; this call throws RenderBusy when the queue is full.
  std::future<std::string> render(std::int64_t job, long step, const RenderOptions& options,
                                  bool store_as_snapshot = false);

  std::size_t depth() const;
  std::int64_t rendered_total() const;

 private:
  struct Task {
    std::int64_t job = 0;
    long step = 0;
    RenderOptions options;
    bool store = false;
    std::optional<std::promise<std::string>> result;  // none: background
  };
  void loop(std::stop_token stop);
  void run(Task& task, Renderer* renderer, const std::string& renderer_problem);

  JobStore& store_;
  std::size_t max_waiting_;
  Log log_;
  SnapshotListener listener_;
  mutable std::mutex mutex_;
  std::condition_variable_any wake_;
  std::deque<Task> waiting_, background_;
  std::int64_t rendered_ = 0;
  bool stopped_ = false;
  std::jthread thread_;
};

}  // namespace magalign
