#pragma once
// Hostile samples for the DDS fuzz peer (issue 19, item 5): a seeded source
// of bad values and, for every semvs topic type, a filler that makes a
// well-typed sample carrying them, plus CDR helpers that turn a sample into
// malformed bytes. Two kinds of sample come out of here:
//  (a) well-typed samples with hostile values (NaN, Inf, huge, negative,
//      unknown enum values, frames whose sizes disagree, out-of-order and
//      duplicate sequence numbers): the type system lets them through and
//      the services must refuse or ignore them;
//  (b) malformed CDR bytes (a valid serialisation mutated: words overwritten,
//      bits flipped, truncated, extended, a bad encapsulation header): the
//      reader's deserialiser must fail cleanly.
// Request fillers (Hostile*) make only requests that a correct service must
// refuse: each carries an unknown kind or a NaN / Inf / absurd value in a
// field its kind uses (never a valid stop, abort, clear or reset, which a
// service would rightly obey from anyone).
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "semvs/dds/types.h"

namespace semvs::fuzz {

class Fuzz {
 public:
  explicit Fuzz(uint64_t seed) : g_(seed) {}
  uint64_t U64() { return g_(); }
  // Uniform in [lo, hi].
  int Int(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(g_); }
  bool Chance(double p) { return std::uniform_real_distribution<double>(0, 1)(g_) < p; }
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(g_); }

  // NaN, +-Inf, +-1e300, 1e9: never a valid length, angle or speed.
  double Absurd();
  // Absurd() half the time, else a denormal, -0, a negative or a plain value.
  double Any();
  uint32_t AnyU32();  // 0, 1, 2^31, 2^32-1 or random
  uint64_t AnyU64();
  // An enum value: a known one (below n_known) or an unknown one.
  template <typename E>
  E Enum(uint32_t n_known) {
    return static_cast<E>(Chance(0.5) ? static_cast<uint32_t>(Int(0, static_cast<int>(n_known) - 1)) : Unknown(n_known));
  }
  uint32_t Unknown(uint32_t n_known);  // n_known, n_known + k, 2^31 or 2^32-1
  // "", junk bytes (NULs, invalid UTF-8), a path outside everything, format
  // specifiers, or up to `max_len` characters.
  std::string String(size_t max_len = 4096);
  std::vector<uint8_t> Bytes(size_t max_len);

 private:
  std::mt19937_64 g_;
};

// ---- (a) well-typed samples ----
// Sequence numbers: a fresh one, a duplicate of the last, an older one, 0 or huge.
class SeqSource {
 public:
  uint64_t Next(Fuzz& f);

 private:
  uint64_t last_ = 1000;
};

void Fill(Fuzz& f, SeqSource& s, msg::MsgHeader* h);
void Fill(Fuzz& f, msg::Pose6* p);
void Fill(Fuzz& f, msg::Twist6* t);
// At least one of the six is Absurd().
void FillAbsurd(Fuzz& f, msg::Pose6* p);
void FillAbsurd(Fuzz& f, msg::Twist6* t);

void Fill(Fuzz& f, SeqSource& s, msg::Health* m);
void Fill(Fuzz& f, SeqSource& s, msg::Frame* m);  // sizes that disagree, unknown encodings, empty data
void Fill(Fuzz& f, SeqSource& s, msg::PlainFrameInfo* m);
void Fill(Fuzz& f, SeqSource& s, msg::FrameS* m);
void Fill(Fuzz& f, SeqSource& s, msg::FrameM* m);
void Fill(Fuzz& f, SeqSource& s, msg::FrameL* m);
void Fill(Fuzz& f, SeqSource& s, sensor_msgs::msg::Image* m);
void Fill(Fuzz& f, SeqSource& s, msg::ColumnState* m);
void Fill(Fuzz& f, SeqSource& s, msg::StageState* m);
void Fill(Fuzz& f, SeqSource& s, msg::StageStop* m);  // a device id other than the stage's (see SetStageDeviceId)
void Fill(Fuzz& f, SeqSource& s, msg::SharpnessEstimate* m);
void Fill(Fuzz& f, SeqSource& s, msg::DfdModel* m);
void Fill(Fuzz& f, SeqSource& s, msg::DepthMap* m);
void Fill(Fuzz& f, SeqSource& s, msg::ServoOutput* m);
void Fill(Fuzz& f, SeqSource& s, msg::ServoDesired* m);
void Fill(Fuzz& f, SeqSource& s, msg::AutofocusProgress* m);
void Fill(Fuzz& f, SeqSource& s, msg::CalibrationResult* m);
void Fill(Fuzz& f, SeqSource& s, msg::HandEyeResult* m);
void Fill(Fuzz& f, SeqSource& s, msg::TrackerState* m);
void Fill(Fuzz& f, SeqSource& s, msg::SupervisorStatus* m);
// The device id the peer's stops must never carry (the real stage's).
void SetStageDeviceId(uint32_t id);

// Replies: random ids and codes (a forged reply to a real request is made
// by the peer from the request it saw).
void Fill(Fuzz& f, msg::ReplyStatus* m);
template <typename Rep>
void FillReply(Fuzz& f, Rep* m) {
  Fill(f, &m->status());
}
void FillReply(Fuzz& f, msg::StageReply* m);
void FillReply(Fuzz& f, msg::SupervisorReply* m);

// Requests a correct service refuses (see the file comment).
void Hostile(Fuzz& f, msg::StageCommand* m);
void Hostile(Fuzz& f, msg::GrabRequest* m);
void Hostile(Fuzz& f, msg::ColumnCommand* m);
void Hostile(Fuzz& f, msg::DfdRequest* m);
void Hostile(Fuzz& f, SeqSource& s, msg::ServoRequest* m);
void Hostile(Fuzz& f, msg::AutofocusRequest* m);
void Hostile(Fuzz& f, msg::CalibrationRequest* m);
void Hostile(Fuzz& f, SeqSource& s, msg::TrackerRequest* m);
void Hostile(Fuzz& f, msg::SupervisorRequest* m);

// ---- (b) bytes ----
// The CDR payload of `sample` (encapsulation header first); empty on failure.
template <typename T>
std::vector<uint8_t> Serialize(const T& sample);
// Deserialises `bytes` as T with the generated type support. Returns false
// when it fails; sets *unsafe when the generated code alone would have thrown
// (out of a reader's take()) or allocated a forged sequence length — what
// dds::SafeTypeSupport guards every reader against.
template <typename T>
bool Deserialize(const std::vector<uint8_t>& bytes, T* out, bool* unsafe);

enum class Mutation { kWords, kAny };
// kWords: overwrite aligned 4/8-byte words with hostile patterns or flip
// bits (the layout stays, values go bad); kAny adds truncation, extension
// and a corrupted encapsulation header.
void Mutate(Fuzz& f, Mutation kind, std::vector<uint8_t>* bytes);

}  // namespace semvs::fuzz

#include "fuzz_samples_cdr.h"
