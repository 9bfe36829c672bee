#include "executor.hpp"

namespace magalign {

void RateMeter::add(double amount) {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  events_.emplace_back(now, amount);
  prune(now);
}

void RateMeter::prune(Clock::time_point now) const {
  while (!events_.empty() && std::chrono::duration<double>(now - events_.front().first).count() > window_s_)
    events_.pop_front();
}

double RateMeter::per_second() const {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  prune(now);
  double sum = 0;
  for (const auto& e : events_) sum += e.second;
  // A daemon younger than the window divides by its age.
  const double span = std::min(window_s_, std::chrono::duration<double>(now - start_).count());
  return span > 0 ? sum / span : 0.0;
}

StoreSink::Listeners Executor::sink_listeners(int bodies, std::function<void(const std::string&)> log) {
  StoreSink::Listeners l;
  l.on_steps = [this, bodies](long steps) {
    particle_steps_.add(double(bodies) * static_cast<double>(steps));
    steps_total_ += steps;
  };
  l.on_packing = on_packing_;
  l.on_frame = on_frame_;
  l.log = std::move(log);
  return l;
}

}  // namespace magalign
