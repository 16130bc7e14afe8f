#include "semvs/dds/dispatcher.h"

#include <algorithm>

#include "semvs/common/log.h"
#include "semvs/dds/signals.h"

namespace semvs::dds {

namespace {
// The loop re-checks the termination latch at least this often.
constexpr std::chrono::milliseconds kMaxWait{100};
}  // namespace

Dispatcher::Dispatcher() { waitset_.attach_condition(wake_); }

Dispatcher::~Dispatcher() {
  for (auto& e : entries_) waitset_.detach_condition(*e.condition);
  waitset_.detach_condition(wake_);
}

void Dispatcher::AddCondition(fdds::Condition* c, std::string name, std::function<void()> fn) {
  entries_.push_back({c, std::move(name), std::move(fn)});
  waitset_.attach_condition(*c);
}

void Dispatcher::Unwatch(fdds::Condition* c) {
  waitset_.detach_condition(*c);
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(), [c](const Entry& e) { return e.condition == c; }),
                 entries_.end());
}

void Dispatcher::Every(std::chrono::milliseconds period, std::function<void()> fn, std::string name) {
  timers_.push_back({period, Clock::now() + period, std::move(fn), std::move(name)});
}

void Dispatcher::Post(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(posted_mu_);
    posted_.push_back(std::move(fn));
  }
  wake_.set_trigger_value(true);
}

void Dispatcher::Stop() {
  stop_.store(true);
  wake_.set_trigger_value(true);
}

void Dispatcher::Guard(const std::string& where, const std::function<void()>& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    spdlog::error("{}: {}", where, e.what());
    if (on_error_) on_error_(where, e.what());
  }
}

bool Dispatcher::Run() {
  stop_.store(false);
  const auto start = Clock::now();
  for (auto& t : timers_) t.next = start + t.period;
  fdds::ConditionSeq active;
  while (!stop_.load() && !TerminationRequested()) {
    auto now = Clock::now();
    auto wait = kMaxWait;
    for (const auto& t : timers_)
      wait = std::min(wait, std::chrono::duration_cast<std::chrono::milliseconds>(t.next - now));
    wait = std::max(wait, std::chrono::milliseconds(0));
    active.clear();
    waitset_.wait(active, eprosima::fastrtps::Duration_t(0, static_cast<uint32_t>(wait.count() * 1000000)));
    for (fdds::Condition* c : active) {
      if (c == &wake_) {
        wake_.set_trigger_value(false);
        std::vector<std::function<void()>> work;
        {
          std::lock_guard<std::mutex> lock(posted_mu_);
          work.swap(posted_);
        }
        for (auto& w : work) Guard("posted work", w);
        continue;
      }
      for (auto& e : entries_)
        if (e.condition == c) Guard(e.name, e.fn);
    }
    now = Clock::now();
    for (auto& t : timers_) {
      if (now >= t.next) {
        Guard(t.name, t.fn);
        // Steady rate: next tick from the schedule, skipping missed ones.
        do t.next += t.period; while (t.next <= now);
      }
    }
  }
  return TerminationRequested();
}

}  // namespace semvs::dds
