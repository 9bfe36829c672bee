#include "render_service.hpp"

#include <algorithm>
#include <charconv>

#include "frame_file.hpp"
#include "renderer.hpp"

namespace magalign {

namespace {

// Everything that tells one picture from another.
std::string picture_key(std::int64_t job, long step, const RenderOptions& o, bool store) {
  char slab[32];
  char* slab_end = std::to_chars(slab, slab + sizeof slab, o.slab_d).ptr;
  return std::to_string(job) + " " + std::to_string(step) + " " + view_name(o.view) + " " + std::to_string(o.width) +
         "x" + std::to_string(o.height) + " slab " + std::string(slab, slab_end) + (o.arrows ? " arrows" : "") +
         (o.legend ? " legend" : "") + (store ? " stored" : "");
}

bool is_ready(const std::shared_future<std::string>& f) {
  return f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
}

std::size_t bytes_of(const std::shared_future<std::string>& f) {
  if (!is_ready(f)) return 0;
  try {
    return f.get().size();
  } catch (...) {
    return 0;
  }
}

}  // namespace

RenderOptions snapshot_render_options() {
  RenderOptions o;
  o.width = o.height = 512;
  o.view = View::iso;
  return o;
}

RenderService::RenderService(JobStore& store, std::size_t max_waiting, Log log, std::size_t kept_pictures,
                             std::size_t kept_bytes)
    : store_(store), max_waiting_(max_waiting), log_(std::move(log)), kept_pictures_(kept_pictures),
      kept_bytes_(kept_bytes) {
  if (!log_) log_ = [](const std::string&) {};
}

RenderService::~RenderService() { stop(); }

void RenderService::set_snapshot_listener(SnapshotListener listener) { listener_ = std::move(listener); }

void RenderService::start() {
  thread_ = std::jthread([this](std::stop_token st) { loop(st); });
}

void RenderService::stop() {
  std::deque<Task> refused;
  {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    refused.swap(waiting_);
    background_.clear();
  }
  for (Task& t : refused)
    t.result->set_exception(std::make_exception_ptr(RenderBusy("the daemon is shutting down")));
  thread_.request_stop();
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void RenderService::enqueue_snapshot(std::int64_t job, long step) {
  {
    std::lock_guard lock(mutex_);
    if (stopped_) return;
    background_.push_back({job, step, snapshot_render_options(), true, std::nullopt});
  }
  wake_.notify_one();
}

std::future<std::string> RenderService::render(std::int64_t job, long step, const RenderOptions& options,
                                               bool store_as_snapshot) {
  std::future<std::string> answer;
  {
    std::lock_guard lock(mutex_);
    if (stopped_) throw RenderBusy("the daemon is shutting down");
    if (waiting_.size() >= max_waiting_)
      throw RenderBusy(std::to_string(waiting_.size()) + " pictures are waiting to be drawn");
    Task t{job, step, options, store_as_snapshot, std::promise<std::string>()};
    answer = t.result->get_future();
    waiting_.push_back(std::move(t));
  }
  wake_.notify_one();
  return answer;
}

std::optional<std::string> RenderService::picture(std::int64_t job, long step, const RenderOptions& options,
                                                  bool store_as_snapshot, std::chrono::milliseconds budget) {
  const std::string key = picture_key(job, step, options, store_as_snapshot);
  std::shared_future<std::string> png;
  {
    std::lock_guard lock(kept_mutex_);
    auto it = std::find_if(kept_.begin(), kept_.end(), [&](const Kept& k) { return k.key == key; });
    if (it == kept_.end()) {
      png = render(job, step, options, store_as_snapshot).share();
      make_room();
      it = kept_.insert(kept_.end(), Kept{key, png});
    }
    it->asked = ++asks_;
    png = it->png;
  }
  if (png.wait_for(budget) != std::future_status::ready) return std::nullopt;
  try {
    return png.get();
  } catch (...) {
    std::lock_guard lock(kept_mutex_);
    std::erase_if(kept_, [&](const Kept& k) { return k.key == key; });
    throw;
  }
}

void RenderService::make_room() {
  std::size_t bytes = 0;
  for (const Kept& k : kept_) bytes += bytes_of(k.png);
  while (kept_.size() >= kept_pictures_ || bytes > kept_bytes_) {
    auto oldest = kept_.end();
    for (auto it = kept_.begin(); it != kept_.end(); ++it)
      if (is_ready(it->png) && (oldest == kept_.end() || it->asked < oldest->asked)) oldest = it;
    if (oldest == kept_.end()) return;  // all still being drawn: at most max_waiting of them
    bytes -= bytes_of(oldest->png);
    kept_.erase(oldest);
  }
}

std::size_t RenderService::depth() const {
  std::lock_guard lock(mutex_);
  return waiting_.size() + background_.size();
}

std::int64_t RenderService::rendered_total() const {
  std::lock_guard lock(mutex_);
  return rendered_;
}

void RenderService::loop(std::stop_token stop) {
  // The context belongs to this thread for its whole life. Without one (OSMesa cannot
  // start) every request fails with the reason, and the daemon runs on.
  std::optional<Renderer> renderer;
  std::string problem;
  try {
    renderer.emplace();
    log_("renderer: " + renderer->gl_description());
  } catch (const std::exception& e) {
    problem = e.what();
    log_("renderer: cannot start OSMesa: " + problem + "; no pictures");
  }
  while (true) {
    Task task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, stop, [&] { return !waiting_.empty() || !background_.empty(); });
      if (stop.stop_requested()) return;
      auto& from = waiting_.empty() ? background_ : waiting_;
      task = std::move(from.front());
      from.pop_front();
    }
    run(task, renderer ? &*renderer : nullptr, problem);
  }
}

void RenderService::run(Task& task, Renderer* renderer, const std::string& renderer_problem) {
  const std::string what = "job " + std::to_string(task.job) + " frame at step " + std::to_string(task.step);
  try {
    if (!task.result && store_.frame_png(task.job, task.step)) return;  // drawn already
    const auto blob = store_.frame_blob(task.job, task.step);
    if (!blob) throw FrameGone("no " + what + " in the store");
    if (!renderer) throw RenderError("the renderer is not available: " + renderer_problem);
    std::string png = renderer->png(build_scene(decode_frame(*blob), task.options));
    {
      std::lock_guard lock(mutex_);
      ++rendered_;
    }
    if (task.store) {
      store_.save_frame_png(task.job, task.step, png);
      if (listener_) listener_(task.job, task.step);
    }
    if (task.result) task.result->set_value(std::move(png));
  } catch (const std::exception& e) {
    if (task.result) task.result->set_exception(std::current_exception());
    else if (!dynamic_cast<const FrameGone*>(&e)) log_("cannot draw " + what + ": " + e.what());
  }
}

}  // namespace magalign
