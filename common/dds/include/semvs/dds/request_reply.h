#pragma once
// Request/reply over two topics, "<base>_request" and "<base>_reply" (Fast DDS
// 2.9 has no RPC). Every request type has `RequestId id` and every reply
// `ReplyStatus status` whose id echoes the request's: the requester's GUID
// prefix plus a per-client counter. Replies go to every client; each client
// keeps those addressed to it. Requests use the "command" QoS class, replies
// "reply" (transient local, so a reply written before the server's writer has
// matched a new client's reader still reaches it).
// A request may get several replies (the stage: accepted, then done).
// Identity: the server overwrites a request's `id.requester` with the GUID
// prefix of the participant that actually wrote it (semvs/dds/identity.h)
// before its handler runs, so correlation, ownership (the stage's velocity
// commander) and logs use the DDS identity, never the sender's own claim. A
// client that writes someone else's requester gets no reply and owns nothing
// under that name. The other way round, a reply is only as good as its
// writer: a client told whom to trust (TrustRepliesFrom, e.g. a WriterBinding
// to the server's process) ignores and counts replies written by anyone else,
// so a forger that echoes a request's id cannot answer for the server.
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "semvs/common/check.h"
#include "semvs/common/status.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/identity.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/topics.h"
#include "semvs/dds/writer_binding.h"

namespace semvs::dds {

inline std::string RequestTopic(const std::string& base) { return base + "_request"; }
inline std::string ReplyTopic(const std::string& base) { return base + "_reply"; }

// Fills a reply's status.
template <typename Rep>
void SetReplyStatus(Rep* rep, const msg::RequestId& id, msg::ReplyCode code, const std::string& message) {
  rep->status().id(id);
  rep->status().code(code);
  rep->status().message(message);
}

// Server side: handlers run on the dispatcher thread. A handler fills the
// reply it is given (status defaults to REPLY_OK) or throws: InputError →
// REPLY_REFUSED with the message, other exceptions → REPLY_ERROR.
// Later replies to the same request go through Reply().
template <typename Req, typename Rep>
class Server {
 public:
  using Handler = std::function<void(const Req&, Rep*)>;

  Server(Participant& p, Dispatcher& d, const std::string& base, Handler handler)
      : requests_(p, RequestTopic(base), qos::kCommand),
        replies_(p, ReplyTopic(base), qos::kReply),
        handler_(std::move(handler)) {
    d.On<Req>(requests_, [this](const Req& req, const SampleInfo& info) { Serve(req, info); });
  }

  void Reply(const Req& req, Rep rep) {
    rep.status().id(req.id());
    replies_.Write(rep);
  }
  Reader<Req>& requests() { return requests_; }
  // Requests whose `requester` field named someone other than their writer.
  uint64_t spoofed_requests() const { return spoofed_; }

 private:
  void Serve(Req req, const SampleInfo& info) {
    const std::string writer = WriterPrefixOf(info.publication_handle);
    if (req.id().requester() != writer) {
      ++spoofed_;
      req.id().requester(writer);
    }
    Rep rep;
    SetReplyStatus(&rep, req.id(), msg::REPLY_OK, "");
    try {
      handler_(req, &rep);
    } catch (const InputError& e) {
      rep = Rep();
      SetReplyStatus(&rep, req.id(), msg::REPLY_REFUSED, e.what());
    } catch (const std::exception& e) {
      rep = Rep();
      SetReplyStatus(&rep, req.id(), msg::REPLY_ERROR, e.what());
    }
    rep.status().id(req.id());
    replies_.Write(rep);
  }

  Reader<Req> requests_;
  Writer<Rep> replies_;
  Handler handler_;
  uint64_t spoofed_ = 0;  // dispatcher thread only
};

// Client side: blocking calls with a caller-side timeout; thread-safe.
template <typename Req, typename Rep>
class Client {
 public:
  Client(Participant& p, const std::string& base)
      : participant_(p), base_(base), guid_(p.guid_prefix()),
        requests_(p, RequestTopic(base), qos::kCommand),
        replies_(p, ReplyTopic(base), qos::kReply) {}

  // Called about every kCheckPeriod while a call waits (for a server or a
  // reply); it may throw to end the wait at once — e.g. the server's health
  // shows it gone, or an operator aborted — instead of waiting out the
  // timeout. The exception propagates out of the blocking call.
  static constexpr std::chrono::milliseconds kCheckPeriod{100};
  void SetWaitCheck(std::function<void()> check) { check_ = std::move(check); }

  // Only replies for which `trusted(info)` holds are kept (the writer's DDS
  // identity, SampleInfo::publication_handle); the others are counted in
  // forged_replies() and dropped. Unset: every writer's replies are kept.
  void TrustRepliesFrom(std::function<bool(const SampleInfo&)> trusted) {
    std::lock_guard<std::mutex> lock(mu_);
    trusted_ = std::move(trusted);
  }
  // Binds the client to one server process: only its replies are kept
  // (`binding.Accept`; the others counted in forged_replies()), and a
  // request is written only once that process's request reader and reply
  // writer are matched (WaitForServer). Without the second, a request
  // written while a dead server's reader is still matched (its participant
  // lingers until its lease runs out) and a restarted server's is not yet
  // is lost, and the caller waits out its timeout.
  void BindServer(WriterBinding& binding) {
    std::lock_guard<std::mutex> lock(mu_);
    trusted_ = [&binding](const SampleInfo& i) { return binding.Accept(i); };
    server_ = [&binding] { return binding.Bound(); };
  }
  uint64_t forged_replies() {
    std::lock_guard<std::mutex> lock(mu_);
    return forged_;
  }

  // Waits until a server is matched both ways (so its reply cannot be lost).
  bool WaitForServer(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (true) {
      const auto left = std::max(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()),
                                 std::chrono::milliseconds(0));
      const auto slice = check_ ? std::min(left, kCheckPeriod) : left;
      if (requests_.WaitForMatch(1, slice) && replies_.WaitForMatch(1, slice) && ServerMatched(slice)) return true;
      if (Clock::now() >= deadline) return false;
      if (check_) check_();
    }
  }

  // Sends `req` (its id is assigned here) and waits for the first reply.
  // Errors: kTimeout when no server answers (absent or too slow), kRefused /
  // kFailed when the server replied REFUSED / ERROR (message kept).
  Result<Rep> Call(Req req, std::chrono::milliseconds timeout, uint64_t* request_id = nullptr) {
    const uint64_t id = Send(&req, timeout);
    if (request_id) *request_id = id;
    if (id == 0) return Status(StatusCode::kTimeout, "no server on " + RequestTopic(base_) +
                                                     " within " + std::to_string(timeout.count()) + " ms");
    return WaitReply(id, timeout);
  }

  // Sends without waiting for the reply; returns the request id (0 if no server).
  uint64_t Send(Req* req, std::chrono::milliseconds match_timeout) {
    if (!WaitForServer(match_timeout)) return 0;
    const uint64_t id = participant_.NextRequestId();
    req->id().request_id(id);
    req->id().requester(guid_);
    if (!requests_.Write(*req)) return 0;
    return id;
  }

  // Waits for the next reply to request `id` (replies are queued in order).
  // REFUSED / ERROR / TIMEOUT replies become an error status (message kept);
  // WaitReplyAny returns every reply with its body (a failed run's reply may
  // still carry figures) and fails only on the wait's own timeout.
  Result<Rep> WaitReply(uint64_t id, std::chrono::milliseconds timeout) {
    auto r = WaitReplyAny(id, timeout);
    if (!r.ok()) return r;
    return ToResult(*r);
  }
  Result<Rep> WaitReplyAny(uint64_t id, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    std::unique_lock<std::mutex> lock(mu_);
    while (true) {
      Drain();
      if (auto it = pending_.find(id); it != pending_.end() && !it->second.empty()) {
        Rep rep = std::move(it->second.front());
        it->second.pop_front();
        if (it->second.empty()) pending_.erase(it);
        return rep;
      }
      if (Clock::now() >= deadline)
        return Status(StatusCode::kTimeout, "no reply on " + ReplyTopic(base_) + " for request " +
                                                std::to_string(id) + " within " +
                                                std::to_string(timeout.count()) + " ms");
      lock.unlock();
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (check_) left = std::min(left, kCheckPeriod);
      eprosima::fastrtps::Duration_t d(static_cast<int32_t>(left.count() / 1000),
                                       static_cast<uint32_t>((left.count() % 1000) * 1000000));
      replies_.raw()->wait_for_unread_message(d);
      if (check_) check_();  // unlocked: it may throw
      lock.lock();
    }
  }

  const std::string& requester() const { return guid_; }
  // Requests with replies taken off the wire that nobody has claimed yet
  // (at most kMaxPendingRequests).
  size_t pending_requests() {
    std::lock_guard<std::mutex> lock(mu_);
    return pending_.size();
  }
  static constexpr size_t kMaxPendingRequests = 64;

 private:
  // The bound server's own endpoints are matched both ways (true when no
  // server is bound). The binding can change without an event here, so it
  // is read again at least every 50 ms.
  bool ServerMatched(std::chrono::milliseconds slice) {
    std::function<std::string()> server;
    {
      std::lock_guard<std::mutex> lock(mu_);
      server = server_;
    }
    if (!server) return true;
    const auto poll = std::min(slice, std::chrono::milliseconds(50));
    const std::string process = server();
    const auto same = [&process](const std::string& peer) { return SameWriterProcess(process, peer); };
    if (process.empty()) {
      (void)requests_.WaitForPeer([](const std::string&) { return false; }, poll);  // wakes on any match change
      return false;
    }
    return requests_.WaitForPeer(same, poll) && replies_.WaitForPeer(same, poll);
  }

  // Takes every available reply into the per-request queues (mu_ held).
  void Drain() {
    Rep rep;
    SampleInfo info;
    while (replies_.TakeNext(&rep, &info)) {
      if (!info.valid_data || rep.status().id().requester() != guid_) continue;
      if (trusted_ && !trusted_(info)) {
        ++forged_;
        continue;
      }
      pending_[rep.status().id().request_id()].push_back(rep);
    }
    // Replies nobody waits for (progress after the caller's wait ended, a
    // reply after its timeout) are dropped oldest first: ids grow, so the
    // map's first entries are the oldest requests (the soak measured 86 KB
    // per run kept here before).
    while (pending_.size() > kMaxPendingRequests) pending_.erase(pending_.begin());
  }
  static Result<Rep> ToResult(Rep rep) {
    switch (rep.status().code()) {
      case msg::REPLY_REFUSED: return Status(StatusCode::kRefused, rep.status().message());
      case msg::REPLY_ERROR: return Status(StatusCode::kFailed, rep.status().message());
      case msg::REPLY_TIMEOUT: return Status(StatusCode::kTimeout, rep.status().message());
      default: return rep;  // OK, ACCEPTED, CANCELLED: the caller reads the body
    }
  }

  Participant& participant_;
  std::string base_;
  std::string guid_;
  Writer<Req> requests_;
  Reader<Rep> replies_;
  std::mutex mu_;
  std::map<uint64_t, std::deque<Rep>> pending_;
  std::function<void()> check_;
  std::function<bool(const SampleInfo&)> trusted_;  // mu_
  std::function<std::string()> server_;             // mu_: the bound server's process ("" = none yet)
  uint64_t forged_ = 0;                              // mu_
};

}  // namespace semvs::dds
