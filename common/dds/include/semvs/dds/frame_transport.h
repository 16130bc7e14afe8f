#pragma once
// Frames between services: the copying topic rt/semvs/imaging/frame (Frame,
// any host) and, on one host, zero-copy topics of plain types
// (rt/semvs/imaging/frame_zc_{s,m,l}, idl/FramePlain.idl) carried by Fast DDS
// data sharing with loaned samples.
//
// Writer side (imaging): ZeroCopyFrameWriter beside the copying writer.
// Reader side (dfd, servo, tracker, ...): FrameInput, which hands every frame
// once to one handler whichever path brought it:
//  - copy:      the copying topic only (today's path);
//  - zero-copy: the plain topics only (same host as the writer);
//  - auto:      both at start; once a frame came by both paths (the copying
//               one caught up with the in-place one), the copying reader
//               is dropped (the writer then stops serialising for it), and it
//               is made again when no zero-copy writer is matched any more
//               (the writer went away, or was restarted without zero-copy).
// Zero-copy frames reach the handler on the Dispatcher's thread (delivery
// kLoop, the default: the data-sharing listener thread triggers a condition
// the loop waits on) or straight on Fast DDS's data-sharing listener thread
// (kMiddleware: one thread wake-up less, see docs/topics.md for the effect).
// The zero-copy endpoints live in a second, shared-memory-only participant
// (profile semvs_zero_copy): peers on other hosts never match them, so a
// reader there stays on the copying path, and a plain sample (its whole
// class capacity) never crosses a network.
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "semvs/common/frame.h"
#include "semvs/common/status.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/participant.h"

namespace semvs::dds {

enum class FrameTransport { kCopy, kZeroCopy, kAuto };
// "copy", "zero-copy" or "auto"; InvalidInput otherwise.
Result<FrameTransport> ParseFrameTransport(const std::string& name);
const char* ToString(FrameTransport t);

// Size classes of the plain types; capacities in bytes (step * height).
enum class FrameClass { kS, kM, kL };
std::optional<FrameClass> FrameClassFor(uint64_t payload_bytes);
uint64_t CapacityBytes(FrameClass c);
const char* ZeroCopyTopic(FrameClass c);
// The largest frame the zero-copy path carries, in bytes.
uint64_t MaxZeroCopyBytes();

// Metadata of `f` into a plain header (payload_bytes = step * height).
void FillPlainInfo(const Frame& f, uint64_t request_id, msg::PlainFrameInfo* info);
// A Frame whose image is a view (no copy) of `pixels`, after the checks of
// FromMsg(msg::Frame) plus payload_bytes <= capacity; InvalidInput otherwise.
Result<Frame> ViewPlainFrame(const msg::PlainFrameInfo& info, const uint8_t* pixels, uint64_t capacity_bytes);
// The plain header copied bytewise out of / into the start of a loaned
// Frame{S,M,L} at `sample`, which may be only 4-byte aligned (loan.h).
msg::PlainFrameInfo LoadPlainInfo(const void* sample);
void StorePlainInfo(const msg::PlainFrameInfo& info, void* sample);

// What a frame handler receives. On the zero-copy path `frame.image` views
// the loaned sample: valid during the call only; Keep() to hold it longer.
struct FrameRef {
  const Frame& frame;
  uint64_t request_id = 0;
  bool zero_copy = false;
  // A deep copy that owns its pixels.
  Frame Keep() const;
};

// A frame rendered straight into a loaned sample: the writer side's copy
// goes too. `frame().image` views the loaned pixels (rows x cols of the type
// asked for, continuous); fill it and the metadata in place, then Publish().
// Dropped unpublished, the sample goes back to the pool. Never keep a pointer
// into the image after Publish() or the destructor (loan.h).
class LoanedFrame {
 public:
  struct Impl;
  explicit LoanedFrame(std::unique_ptr<Impl> impl);
  LoanedFrame(LoanedFrame&&) noexcept;
  LoanedFrame& operator=(LoanedFrame&&) = delete;
  ~LoanedFrame();

  Frame& frame();
  // Writes the sample; the loan is spent either way. False when refused or
  // when frame().image no longer views the loaned pixels (it was reassigned).
  bool Publish(uint64_t request_id);

 private:
  std::unique_ptr<Impl> impl_;
};

// The imaging side: one data-sharing writer per class in a local participant.
class ZeroCopyFrameWriter {
 public:
  // Throws std::runtime_error when the local participant cannot be made.
  ZeroCopyFrameWriter(uint32_t domain_id, const std::string& name);
  ~ZeroCopyFrameWriter();
  ZeroCopyFrameWriter(const ZeroCopyFrameWriter&) = delete;
  ZeroCopyFrameWriter& operator=(const ZeroCopyFrameWriter&) = delete;

  // Loans a sample of the frame's class, copies the rows into it (the one
  // copy of this path) and writes it. False when no class holds the frame,
  // the pool is exhausted or the write is refused.
  bool Write(const Frame& f, uint64_t request_id);
  // Loans a sample for a rows x cols frame of `cv_type` (CV_8UC1 or
  // CV_16UC1) to render into; nullopt when no class holds it, the type is
  // another or the pool is exhausted.
  std::optional<LoanedFrame> Loan(int rows, int cols, int cv_type);
  // Matched zero-copy readers, all classes.
  int matched() const;
  // Waits until `at_least` readers of class `c` are matched.
  bool WaitForMatch(FrameClass c, int at_least, std::chrono::milliseconds timeout) const;
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct FrameInputStats {
  uint64_t zero_copy = 0;       // frames handled in place
  uint64_t copied = 0;          // frames handled from the copying topic
  uint64_t duplicates = 0;      // the same frame by the other path, skipped
  uint64_t overwritten = 0;     // loaned samples the writer reused mid-handler
  uint64_t copy_reader_drops = 0;
  uint64_t copy_reader_restores = 0;
  uint64_t foreign = 0;         // frames from a writer other than the bound imaging's, ignored
};

class WriterBinding;

// Which thread runs the handler for frames that come in place.
enum class FrameDelivery {
  // The Dispatcher's loop thread: the handler may use everything the loop owns.
  kLoop,
  // Fast DDS's data-sharing listener thread (one per class reader), as soon
  // as the sample is there. Handlers are never run concurrently (one mutex
  // serialises both paths and the fallback timer), but they run beside the
  // loop: a handler must touch nothing else the loop owns (post it to the
  // Dispatcher) and TrustOnly's binding must not be used (refused).
  // Frames from the copying topic still arrive on the loop.
  kMiddleware,
};
const char* ToString(FrameDelivery d);

// Reliability of the zero-copy readers (the writers are always reliable,
// transient local). Best effort halves the in-place latency (no
// acknowledgement between the processes; docs/topics.md) and loses nothing
// once the path is up, but frames written in the first milliseconds after
// the match, before the reader is attached to the writer's pool, are lost
// (1-3 frames at 30 Hz, measured). kDefault: best effort for kAuto (the
// copying reader, reliable and transient local, covers that start: it is
// dropped only after a frame came in place), reliable for kZeroCopy.
enum class ZeroCopyReliability { kDefault, kReliable, kBestEffort };

class FrameInput {
 public:
  using Handler = std::function<void(const FrameRef&)>;
  using BadFrame = std::function<void(const std::string& why)>;

  // Readers on `participant`'s domain, served by `dispatcher` (both outlive
  // this). `on_bad` gets frames refused by the checks (never the handler).
  FrameInput(Participant& participant, Dispatcher& dispatcher, FrameTransport transport, Handler on_frame,
             BadFrame on_bad, FrameDelivery delivery = FrameDelivery::kLoop,
             ZeroCopyReliability reliability = ZeroCopyReliability::kDefault);
  ~FrameInput();
  FrameInput(const FrameInput&) = delete;
  FrameInput& operator=(const FrameInput&) = delete;

  // Matched frame writers over both paths.
  int matched() const;
  bool WaitForMatch(int at_least, std::chrono::milliseconds timeout) const;
  bool copy_reader_active() const;
  // A snapshot (the counters move on the delivery thread).
  FrameInputStats stats() const;
  FrameTransport transport() const { return transport_; }
  FrameDelivery delivery() const { return delivery_; }
  // Frames are taken only from `binding`'s writer (writer_binding.h; it must
  // outlive this input); the others are counted in stats().foreign. Loop
  // delivery only (a binding is loop state): throws std::logic_error else.
  void TrustOnly(WriterBinding* binding);

 private:
  struct Plain;
  void MakeCopyReader();
  void DrainCopy();
  void OnPlainFrame();
  void WatchFallback();
  bool SeenBefore(const Frame& f);
  void Deliver(const FrameRef& ref);

  Participant& participant_;
  Dispatcher& dispatcher_;
  FrameTransport transport_;
  FrameDelivery delivery_;
  // Serialises deliveries and guards the state below (recursive: a handler may
  // call stats() or matched()).
  mutable std::recursive_mutex mu_;
  Handler on_frame_;
  BadFrame on_bad_;
  std::unique_ptr<Plain> plain_;
  std::unique_ptr<Reader<msg::Frame>> copy_;
  std::unique_ptr<msg::Frame> copy_sample_;
  bool drop_posted_ = false;
  std::deque<std::pair<uint64_t, double>> recent_;  // (seq, stamp) of handled frames
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);  // the fallback timer outlives no FrameInput
  FrameInputStats stats_;
  WriterBinding* binding_ = nullptr;
};

}  // namespace semvs::dds
