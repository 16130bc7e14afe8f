// semvs_fuzz_peer: a DDS fuzz peer (issue 19, item 5). Until SIGTERM it
// publishes, on every topic of common/dds topics.h and on every request and
// reply topic, samples made by fuzz_samples.h from a seeded RNG:
//   - well-typed samples with hostile values (through a participant that
//     uses the generated types);
//   - malformed CDR bytes (through a second participant whose type support
//     has the same type name but writes the bytes it is given), so the
//     services' readers must fail deserialisation cleanly;
//   - on request topics only requests a correct service refuses, and it
//     reads the replies addressed to it and counts them by code;
//   - on reply topics replies with random ids and, with --forge-replies,
//     replies that copy the id of every real request it sees (another
//     client's) with a random code.
// The zero-copy frame topics get plain frames through a shared-memory-only
// participant, at a lower rate (their samples are 256 KiB to 4 MiB).
// Every second, and once more at exit, it prints one line per topic:
//   fuzz-topic <topic> typed=N raw=N matched=N deser_unsafe=N
//   fuzz-replies <request topic> ok=N accepted=N refused=N error=N other=N forged=N
// and "fuzz: done" last. `deser_unsafe` counts mutated payloads that the
// generated type support alone would have thrown on (out of a reader's
// take()) or over-allocated for; dds::SafeTypeSupport refuses them.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>
#include <vector>

#include "fuzz_samples.h"
#include "raw_writer.h"
#include "semvs/dds/identity.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/signals.h"
#include "semvs/dds/topics.h"

using namespace std::chrono_literals;

namespace semvs::fuzz {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
namespace topics = dds::topics;

struct PeerOptions {
  uint64_t seed = 1;
  double rate_hz = 50;          // ticks per second; each topic gets one sample per tick (plain frames fewer)
  uint32_t stage_device_id = 0; // stops never carry it
  bool forge_replies = false;
  std::string as;               // "": named semvs-fuzz-peer; else semvs-<as> (claims a service's name)

  bool IsValid(std::string* why) const {
    if (!(rate_hz > 0 && rate_hz <= 1000)) return *why = "--rate-hz must be in (0, 1000]", false;
    return true;
  }
};

// ---- raw bytes under a real type name ----

// ---- one topic ----

struct Counts {
  uint64_t typed = 0, raw = 0, deser_unsafe = 0;
};

// Which sample a topic gets: data, a reply, or a hostile request.
enum class Role { kData, kReply, kRequest };

struct Env {
  Fuzz fuzz;
  SeqSource seq;
  dds::Participant* typed = nullptr;
  dds::Participant* zero_copy = nullptr;
  dds::Participant* raw = nullptr;
};

class Channel {
 public:
  virtual ~Channel() = default;
  virtual void Tick(Env& env) = 0;
  virtual void Print() const = 0;
};

template <typename T, Role kRole>
class TopicChannel : public Channel {
 public:
  TopicChannel(Env& env, dds::Participant& typed, const std::string& topic, const std::string& qos, int every = 1)
      : topic_(topic), every_(every), typed_(typed, topic, qos), raw_(RawWriter::Make<T>(*env.raw, topic, qos)) {}

  void Tick(Env& env) override {
    if (++tick_ % every_ != 0) return;
    Fuzz& f = env.fuzz;
    auto s = std::make_unique<T>();
    Make(env, s.get());
    const int kind = f.Int(0, 2);
    if (kind == 0) {
      if (typed_.Write(*s)) ++n_.typed;
      return;
    }
    std::vector<uint8_t> bytes = Serialize(*s);
    if (kind == 1 && kRole != Role::kRequest) {
      // Hostile words inside a valid layout: sent typed when it still parses.
      Mutate(f, Mutation::kWords, &bytes);
      auto t = std::make_unique<T>();
      bool unsafe = false;
      if (Deserialize(bytes, t.get(), &unsafe)) {
        if (typed_.Write(*t)) ++n_.typed;
        return;
      }
      if (unsafe) ++n_.deser_unsafe;
    } else if (kRole == Role::kRequest) {
      // A request's bytes must never parse (a mutated one could be valid).
      Break(f, &bytes);
    } else {
      Mutate(f, Mutation::kAny, &bytes);
    }
    if (raw_->Write(std::move(bytes))) ++n_.raw;
  }
  void Print() const override {
    std::printf("fuzz-topic %s typed=%llu raw=%llu matched=%d deser_unsafe=%llu\n", topic_.c_str(),
                static_cast<unsigned long long>(n_.typed), static_cast<unsigned long long>(n_.raw), typed_.matched(),
                static_cast<unsigned long long>(n_.deser_unsafe));
  }
  dds::Writer<T>& typed() { return typed_; }

 private:
  static void Make(Env& env, T* s) {
    if constexpr (kRole == Role::kReply) {
      FillReply(env.fuzz, s);
    } else if constexpr (kRole == Role::kRequest) {
      if constexpr (std::is_same_v<T, msg::ServoRequest> || std::is_same_v<T, msg::TrackerRequest>)
        Hostile(env.fuzz, env.seq, s);
      else
        Hostile(env.fuzz, s);
      s->id().request_id(env.typed->NextRequestId());
      s->id().requester(env.fuzz.Chance(0.8) ? env.typed->guid_prefix() : env.fuzz.String(64));
    } else {
      Fill(env.fuzz, env.seq, s);
    }
  }
  // Truncated (by at least one byte) or an encapsulation kind fastcdr rejects.
  static void Break(Fuzz& f, std::vector<uint8_t>* b) {
    if (b->size() > 4 && f.Chance(0.7)) {
      b->resize(static_cast<size_t>(f.Int(0, static_cast<int>(b->size()) - 1)));
    } else if (b->size() >= 2) {
      (*b)[1] = static_cast<uint8_t>(f.Int(4, 255));
    }
  }

  std::string topic_;
  int every_;
  uint64_t tick_ = 0;
  Counts n_;
  dds::Writer<T> typed_;
  std::unique_ptr<RawWriter> raw_;
};

// A request/reply pair: hostile requests, random replies, the replies the
// services gave to the peer's requests, and (optionally) forged replies to
// every other client's requests.
template <typename Req, typename Rep>
class RequestChannel : public Channel {
 public:
  RequestChannel(Env& env, const std::string& base, bool forge)
      : base_(base), forge_(forge),
        requests_(env, *env.typed, dds::RequestTopic(base), dds::qos::kCommand),
        replies_(env, *env.typed, dds::ReplyTopic(base), dds::qos::kReply),
        seen_requests_(*env.typed, dds::RequestTopic(base), dds::qos::kCommand),
        seen_replies_(*env.typed, dds::ReplyTopic(base), dds::qos::kReply) {}

  void Tick(Env& env) override {
    requests_.Tick(env);
    replies_.Tick(env);
    TakeReplies(env);
    TakeRequests(env);
  }
  void Print() const override {
    requests_.Print();
    replies_.Print();
    std::printf("fuzz-replies %s ok=%llu accepted=%llu refused=%llu error=%llu other=%llu forged=%llu take_threw=%llu\n",
                dds::RequestTopic(base_).c_str(), U(ok_), U(accepted_), U(refused_), U(error_), U(other_), U(forged_),
                U(take_threw_));
  }

 private:
  static unsigned long long U(uint64_t v) { return static_cast<unsigned long long>(v); }
  // Replies to this peer's own requests (the server stamps the writer's id).
  void TakeReplies(Env& env) {
    Rep rep;
    dds::SampleInfo info;
    while (Take(seen_replies_, &rep, &info)) {
      if (!info.valid_data || rep.status().id().requester() != env.typed->guid_prefix()) continue;
      if (dds::WriterPrefixOf(info.publication_handle) == env.typed->guid_prefix()) continue;  // own forgeries
      switch (rep.status().code()) {
        case msg::REPLY_OK: ++ok_; break;
        case msg::REPLY_ACCEPTED: ++accepted_; break;
        case msg::REPLY_REFUSED: ++refused_; break;
        case msg::REPLY_ERROR: ++error_; break;
        default: ++other_; break;
      }
    }
  }
  void TakeRequests(Env& env) {
    Req req;
    dds::SampleInfo info;
    while (Take(seen_requests_, &req, &info)) {
      if (!forge_ || !info.valid_data) continue;
      const std::string writer = dds::WriterPrefixOf(info.publication_handle);
      if (writer == env.typed->guid_prefix() || writer == env.raw->guid_prefix()) continue;
      Rep rep;
      FillReply(env.fuzz, &rep);
      rep.status().id().request_id(req.id().request_id());
      rep.status().id().requester(writer);
      if (replies_.typed().Write(rep)) ++forged_;
    }
  }
  // take() that counts an exception out of it (a malformed sample from the
  // peer's raw writer, were the type support not SafeTypeSupport) and stops
  // taking for this tick instead of dying of it.
  template <typename T>
  bool Take(dds::Reader<T>& r, T* s, dds::SampleInfo* info) {
    try {
      return r.TakeNext(s, info);
    } catch (const std::exception&) {
      ++take_threw_;
      return false;
    }
  }

  std::string base_;
  bool forge_;
  TopicChannel<Req, Role::kRequest> requests_;
  TopicChannel<Rep, Role::kReply> replies_;
  dds::Reader<Req> seen_requests_;
  dds::Reader<Rep> seen_replies_;
  uint64_t ok_ = 0, accepted_ = 0, refused_ = 0, error_ = 0, other_ = 0, forged_ = 0, take_threw_ = 0;
};

template <typename T>
std::unique_ptr<Channel> Data(Env& env, const char* topic, const char* qos, int every = 1) {
  return std::make_unique<TopicChannel<T, Role::kData>>(env, *env.typed, topic, qos, every);
}
template <typename T>
std::unique_ptr<Channel> Plain(Env& env, const char* topic, int every) {
  return std::make_unique<TopicChannel<T, Role::kData>>(env, *env.zero_copy, topic, dds::qos::kImageZeroCopy, every);
}
template <typename Req, typename Rep>
std::unique_ptr<Channel> Pair(Env& env, const char* base, bool forge) {
  return std::make_unique<RequestChannel<Req, Rep>>(env, base, forge);
}

// Every topic of topics.h (the QoS class of each as that file says).
std::vector<std::unique_ptr<Channel>> AllChannels(Env& env, const PeerOptions& o) {
  using namespace dds::qos;
  std::vector<std::unique_ptr<Channel>> c;
  c.push_back(Data<msg::Health>(env, topics::kHealth, kHealth));
  c.push_back(Data<msg::Frame>(env, topics::kImagingFrame, kImageReliable));
  c.push_back(Plain<msg::FrameS>(env, topics::kImagingFrameZeroCopyS, 5));
  c.push_back(Plain<msg::FrameM>(env, topics::kImagingFrameZeroCopyM, 10));
  c.push_back(Plain<msg::FrameL>(env, topics::kImagingFrameZeroCopyL, 25));
  c.push_back(Data<sensor_msgs::msg::Image>(env, topics::kImagingImageRaw, kImageStream));
  c.push_back(Data<msg::ColumnState>(env, topics::kImagingState, kState));
  c.push_back(Pair<msg::GrabRequest, msg::ColumnReply>(env, topics::kImagingGrab, o.forge_replies));
  c.push_back(Pair<msg::ColumnCommand, msg::ColumnReply>(env, topics::kImagingCommand, o.forge_replies));
  c.push_back(Data<msg::StageState>(env, topics::kStageState, kState));
  c.push_back(Pair<msg::StageCommand, msg::StageReply>(env, topics::kStageCommand, o.forge_replies));
  c.push_back(Data<msg::StageStop>(env, topics::kStageStop, kCommand));
  c.push_back(Data<msg::SharpnessEstimate>(env, topics::kDfdEstimate, kImageReliable));
  c.push_back(Data<msg::DfdModel>(env, topics::kDfdModel, kState));
  c.push_back(Pair<msg::DfdRequest, msg::DfdReply>(env, topics::kDfdRequest, o.forge_replies));
  c.push_back(Data<msg::DepthMap>(env, topics::kDfdDepthMap, kState));
  c.push_back(Data<msg::ServoOutput>(env, topics::kServoOutput, kImageReliable));
  c.push_back(Data<msg::ServoDesired>(env, topics::kServoDesired, kState));
  c.push_back(Pair<msg::ServoRequest, msg::ServoReply>(env, topics::kServoRequest, o.forge_replies));
  c.push_back(Pair<msg::AutofocusRequest, msg::AutofocusReply>(env, topics::kAutofocusRequest, o.forge_replies));
  c.push_back(Data<msg::AutofocusProgress>(env, topics::kAutofocusProgress, kCommand));
  c.push_back(Pair<msg::CalibrationRequest, msg::CalibrationReply>(env, topics::kCalibrationRequest, o.forge_replies));
  c.push_back(Data<msg::CalibrationResult>(env, topics::kCalibrationResult, kState));
  c.push_back(Data<msg::HandEyeResult>(env, topics::kCalibrationHandEye, kState));
  c.push_back(Pair<msg::TrackerRequest, msg::TrackerReply>(env, topics::kTrackerRequest, o.forge_replies));
  c.push_back(Data<msg::TrackerState>(env, topics::kTrackerState, kImageReliable));
  c.push_back(Pair<msg::SupervisorRequest, msg::SupervisorReply>(env, topics::kSupervisorRequest, o.forge_replies));
  c.push_back(Data<msg::SupervisorStatus>(env, topics::kSupervisorStatus, kCommand));
  return c;
}

void PrintAll(const std::vector<std::unique_ptr<Channel>>& channels) {
  for (const auto& c : channels) c->Print();
  std::fflush(stdout);
}

dds::ParticipantOptions Named(const PeerOptions& o, const std::string& suffix, const std::string& profile) {
  dds::ParticipantOptions po;
  po.name = (o.as.empty() ? "semvs-fuzz-peer" : "semvs-" + o.as) + suffix;
  po.profile = profile;
  po.domain_id = dds::DefaultDomainId();  // $SEMVS_DOMAIN (the test's)
  return po;
}

int Run(const PeerOptions& o) {
  dds::InstallTerminationHandlers();
  SetStageDeviceId(o.stage_device_id);
  dds::Participant typed(Named(o, "", "semvs_loopback"));
  dds::Participant zero_copy(Named(o, "-zc", "semvs_zero_copy"));
  dds::Participant raw(Named(o, "-raw", "semvs_loopback"));
  Env env{Fuzz(o.seed), SeqSource(), &typed, &zero_copy, &raw};
  auto channels = AllChannels(env, o);
  std::printf("fuzz: seed %llu, %zu channels, participants %s %s %s on domain %u\n",
              static_cast<unsigned long long>(o.seed), channels.size(), typed.guid_prefix().c_str(),
              zero_copy.guid_prefix().c_str(), raw.guid_prefix().c_str(), typed.options().domain_id);
  std::fflush(stdout);
  const auto period = std::chrono::duration_cast<dds::Clock::duration>(std::chrono::duration<double>(1.0 / o.rate_hz));
  auto next_tick = dds::Clock::now();
  auto next_print = next_tick + 1s;
  while (!dds::TerminationRequested()) {
    for (auto& c : channels) c->Tick(env);
    if (dds::Clock::now() >= next_print) {
      PrintAll(channels);
      next_print += 1s;
    }
    // Pacing of the generator (not a synchronisation): the next tick, in
    // slices so SIGTERM is seen within 50 ms.
    next_tick += period;
    while (!dds::TerminationRequested() && dds::Clock::now() < next_tick)
      std::this_thread::sleep_until(std::min(next_tick, dds::Clock::now() + 50ms));
  }
  PrintAll(channels);
  std::printf("fuzz: done\n");
  std::fflush(stdout);
  // Without tearing the participants down: with six processes matched, the
  // teardown of its ~150 endpoints did not end within 30 s (not investigated);
  // the services' start-up removes a dead process's SHM segments.
  std::_Exit(0);
}

}  // namespace
}  // namespace semvs::fuzz

int main(int argc, char** argv) {
  semvs::fuzz::PeerOptions o;
  CLI::App app{"a DDS fuzz peer: random and malformed samples on every semvs topic, hostile requests and "
               "random replies (issue 19 tests); runs until SIGTERM, prints per-topic counts every second",
               "semvs_fuzz_peer"};
  app.add_option("--seed", o.seed, "RNG seed (the same seed gives the same samples)");
  app.add_option("--rate-hz", o.rate_hz, "ticks per second; one sample per topic per tick");
  app.add_option("--stage-device-id", o.stage_device_id, "the stage's device id (its stops never carry it)");
  app.add_flag("--forge-replies", o.forge_replies, "answer every other client's request with a forged reply");
  app.add_option("--as", o.as, "announce the participants as semvs-<NAME> (claim a service's name)");
  CLI11_PARSE(app, argc, argv);
  std::string why;
  if (!o.IsValid(&why)) {
    std::fprintf(stderr, "semvs_fuzz_peer: %s\n", why.c_str());
    return 2;
  }
  try {
    return semvs::fuzz::Run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs_fuzz_peer: %s\n", e.what());
    return 1;
  }
}
