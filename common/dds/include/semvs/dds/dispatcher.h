#pragma once
// A single-threaded, WaitSet-driven event loop: reader callbacks, periodic
// timers and posted work all run on the thread that calls Run(), so a
// service's adapter needs no locks. Stop() is thread-safe (a guard condition)
// and Run() also returns when the process got SIGINT/SIGTERM (see signals.h).
// Exceptions thrown by handlers never escape into Fast DDS: they go to the
// error handler (the service turns them into health / error replies).
#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "semvs/dds/participant.h"

namespace semvs::dds {

class Dispatcher {
 public:
  using ErrorHandler = std::function<void(const std::string& where, const std::string& what)>;

  Dispatcher();
  ~Dispatcher();

  // Calls `fn` for every valid sample taken from `reader` (which must outlive
  // the dispatcher's Run()).
  template <typename T>
  void On(Reader<T>& reader, std::function<void(const T&, const SampleInfo&)> fn) {
    auto* r = &reader;
    AddCondition(&reader.condition(), reader.topic(), [r, fn = std::move(fn)]() {
      T sample;
      SampleInfo info;
      while (r->TakeNext(&sample, &info))
        if (info.valid_data) fn(sample, info);
    });
  }
  // Also tells the handler about invalid samples (instance disposed / no writers).
  template <typename T>
  void OnWithState(Reader<T>& reader, std::function<void(const T*, const SampleInfo&)> fn) {
    auto* r = &reader;
    AddCondition(&reader.condition(), reader.topic(), [r, fn = std::move(fn)]() {
      T sample;
      SampleInfo info;
      while (r->TakeNext(&sample, &info)) fn(info.valid_data ? &sample : nullptr, info);
    });
  }

  // Calls `fn` on the loop thread whenever `condition` triggers (it must
  // outlive the dispatcher, or be unwatched first). For readers that take
  // their samples themselves (e.g. loaned samples, FrameInput).
  void Watch(fdds::Condition* condition, std::string name, std::function<void()> fn) {
    AddCondition(condition, std::move(name), std::move(fn));
  }
  // Stops watching `condition`. Call it from posted work or a timer, never
  // from a reader callback (the loop is then walking the watch list).
  void Unwatch(fdds::Condition* condition);
  // Runs `fn` every `period` (first run one period after Run() starts).
  void Every(std::chrono::milliseconds period, std::function<void()> fn, std::string name = "timer");
  // Runs `fn` once on the loop thread, soon. Thread-safe.
  void Post(std::function<void()> fn);

  void SetErrorHandler(ErrorHandler h) { on_error_ = std::move(h); }

  // Serves events until Stop() or a termination signal. Returns true when
  // stopped by a signal.
  bool Run();
  void Stop();
  bool stopping() const { return stop_.load(); }

 private:
  void AddCondition(fdds::Condition* c, std::string name, std::function<void()> fn);
  void Guard(const std::string& where, const std::function<void()>& fn);

  struct Entry {
    fdds::Condition* condition;
    std::string name;
    std::function<void()> fn;
  };
  struct Timer {
    std::chrono::milliseconds period;
    Clock::time_point next;
    std::function<void()> fn;
    std::string name;
  };
  fdds::WaitSet waitset_;
  fdds::GuardCondition wake_;
  std::vector<Entry> entries_;
  std::vector<Timer> timers_;
  std::mutex posted_mu_;
  std::vector<std::function<void()>> posted_;
  std::atomic<bool> stop_{false};
  ErrorHandler on_error_;
};

}  // namespace semvs::dds
