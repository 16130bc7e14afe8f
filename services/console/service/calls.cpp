#include "service/calls.h"

namespace semvs::console {

void CallRunner::Reap() {
  for (auto it = workers_.begin(); it != workers_.end();) {
    if (*it->done) {
      it->thread.join();
      it = workers_.erase(it);
    } else {
      ++it;
    }
  }
}

bool CallRunner::Launch(std::function<void(const std::atomic<bool>& stop)> fn) {
  std::lock_guard<std::mutex> lock(mu_);
  Reap();
  if (stop_ || workers_.size() >= max_) return false;
  Worker w;
  auto done = w.done;
  w.thread = std::thread([this, fn = std::move(fn), done] {
    fn(stop_);
    *done = true;
  });
  workers_.push_back(std::move(w));
  return true;
}

void CallRunner::StopAll() {
  stop_ = true;
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& w : workers_)
    if (w.thread.joinable()) w.thread.join();
  workers_.clear();
}

}  // namespace semvs::console
