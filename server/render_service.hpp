// The daemon's render thread (DESIGN §9, §11): one thread with its own queue owns the one
// OSMesa context. Workers and HTTP handlers hand it (job, step) of a stored frame and never
// draw themselves. Requests someone waits for (a picture asked for over HTTP) go ahead of
// the background work (the snapshot picture of every new frame).
#pragma once

#include <chrono>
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
#include <vector>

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

  // kept_pictures, kept_bytes: the pictures of picture() kept for the next ask.
  RenderService(JobStore& store, std::size_t max_waiting = 16, Log log = {}, std::size_t kept_pictures = 32,
                std::size_t kept_bytes = std::size_t{64} << 20);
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
  // render() for someone who must not wait long (an HTTP thread): the PNG when it is drawn
  // within budget, or was drawn for an earlier ask of the same job, step, options and
  // store_as_snapshot; nullopt while it is being drawn. The drawing goes on and is kept for
  // the next ask: at most kept_pictures finished ones of together kept_bytes (checked when
  // a drawing starts; the least recently asked for go first). A drawing that failed throws
  // its error (as render()'s future) to the ask that sees it and is forgotten, so the ask
  // after that draws again. Throws RenderBusy as render().
  std::optional<std::string> picture(std::int64_t job, long step, const RenderOptions& options,
                                     bool store_as_snapshot, std::chrono::milliseconds budget);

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
  void make_room();  // kept_mutex_ held

  struct Kept {
    std::string key;  // job, step, options, store_as_snapshot
    std::shared_future<std::string> png;
    std::uint64_t asked = 0;  // the number of the last ask for it
  };

  JobStore& store_;
  std::size_t max_waiting_;
  Log log_;
  std::size_t kept_pictures_, kept_bytes_;
  std::mutex kept_mutex_;
  std::vector<Kept> kept_;
  std::uint64_t asks_ = 0;
  SnapshotListener listener_;
  mutable std::mutex mutex_;
  std::condition_variable_any wake_;
  std::deque<Task> waiting_, background_;
  std::int64_t rendered_ = 0;
  bool stopped_ = false;
  std::jthread thread_;
};

}  // namespace magalign
