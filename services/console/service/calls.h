#pragma once
// Service calls from console clients, bridged to semvs request/reply pairs.
// Each call runs on its own worker thread (a positioning run takes minutes and
// an ABORT must not wait behind it): it sends the request through a
// dds::Client, hands the first reply to `first`, and while the server keeps
// answering ACCEPTED passes each later reply to `later` until the final one,
// the run timeout, or Stop().
#include <atomic>
#include <chrono>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "semvs/dds/request_reply.h"
#include "service/msg_json.h"

namespace semvs::console {

struct CallTimeouts {
  std::chrono::milliseconds match{3000};
  std::chrono::milliseconds first{10000};
  std::chrono::milliseconds run{1800000};
};

using ReplyFn = std::function<void(const nlohmann::json& reply)>;

class CallBridge {
 public:
  virtual ~CallBridge() = default;
  // Blocks (worker thread). Throws InputError for a bad request, and
  // std::runtime_error when no server answers.
  virtual void Run(const nlohmann::json& request, const ReplyFn& first, const ReplyFn& later,
                   const std::atomic<bool>& stop) = 0;
};

template <typename Req, typename Rep>
class ClientBridge : public CallBridge {
 public:
  ClientBridge(dds::Participant& p, const std::string& base, CallTimeouts t) : client_(p, base), base_(base), t_(t) {}

  void Run(const nlohmann::json& request, const ReplyFn& first, const ReplyFn& later,
           const std::atomic<bool>& stop) override {
    Req req;
    FromJson(request, &req);
    const uint64_t id = client_.Send(&req, t_.match);
    if (id == 0) throw std::runtime_error("no server on " + dds::RequestTopic(base_));
    auto r = client_.WaitReplyAny(id, t_.first);
    if (!r.ok()) throw std::runtime_error(r.status().message());
    first(ToJson(*r));
    const auto deadline = dds::Clock::now() + t_.run;
    while (r->status().code() == msg::REPLY_ACCEPTED && !stop && dds::Clock::now() < deadline) {
      auto next = client_.WaitReplyAny(id, std::chrono::milliseconds(250));
      if (next.ok()) {
        r = next;
        later(ToJson(*r));
      }
    }
  }

 private:
  dds::Client<Req, Rep> client_;
  std::string base_;
  CallTimeouts t_;
};

// The worker threads of calls in flight; finished ones are joined on the next launch.
class CallRunner {
 public:
  explicit CallRunner(size_t max_in_flight) : max_(max_in_flight) {}
  ~CallRunner() { StopAll(); }
  // False when too many calls are in flight (the caller refuses the call).
  bool Launch(std::function<void(const std::atomic<bool>& stop)> fn);
  void StopAll();

 private:
  struct Worker {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done = std::make_shared<std::atomic<bool>>(false);
  };
  void Reap();  // mu_ held
  size_t max_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::list<Worker> workers_;
};

}  // namespace semvs::console
