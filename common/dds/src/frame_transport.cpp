#include "semvs/dds/frame_transport.h"
#include "semvs/dds/writer_binding.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <variant>
#include <tuple>
#include <type_traits>

#include "semvs/common/log.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/loan.h"
#include "semvs/dds/topics.h"

namespace semvs::dds {

static_assert(std::tuple_size<std::remove_reference_t<decltype(std::declval<msg::FrameS>().pixels())>>::value == msg::PLAIN_FRAME_S_BYTES);
static_assert(std::tuple_size<std::remove_reference_t<decltype(std::declval<msg::FrameM>().pixels())>>::value ==
              msg::PLAIN_FRAME_M_BYTES);
static_assert(std::tuple_size<std::remove_reference_t<decltype(std::declval<msg::FrameL>().pixels())>>::value ==
              msg::PLAIN_FRAME_L_BYTES);

namespace {

// Handled frames remembered to skip the same frame coming by the other path.
constexpr size_t kRecentFrames = 32;
// The best-effort zero-copy reader profile (deploy/qos/semvs_qos.xml).
constexpr char kImageZeroCopyBestEffort[] = "image_zero_copy_best_effort";
// How often an auto FrameInput checks that its zero-copy writer is still there.
constexpr std::chrono::milliseconds kFallbackCheck{200};

ParticipantOptions LocalOptions(uint32_t domain_id, const std::string& name) {
  ParticipantOptions o;
  o.domain_id = domain_id;
  o.profile = "semvs_zero_copy";
  o.name = name + "-zc";
  o.client_lease_s = 0;  // the profile's lease, like its service (participant.h)
  return o;
}

// A Frame{S,M,L} is its PlainFrameInfo (first member, offset 0) followed by
// its uint8 pixels (alignment 1, so right after it): the offsets used on
// loaned bytes, which are never accessed as a T (loan.h).
template <typename T>
using PixelsOf = std::remove_reference_t<decltype(std::declval<T>().pixels())>;

template <typename T>
constexpr size_t PixelsOffset() {
  static_assert(std::is_standard_layout_v<T>, "the header must be at offset 0");
  constexpr size_t packed = sizeof(msg::PlainFrameInfo) + sizeof(PixelsOf<T>);
  static_assert(sizeof(T) == (packed + alignof(T) - 1) / alignof(T) * alignof(T),
                "pixels must follow the header without padding");
  return sizeof(msg::PlainFrameInfo);
}

template <typename T>
bool WritePlain(Writer<T>& w, const Frame& f, uint64_t request_id) {
  std::optional<WriterLoan<T>> loan = LoanSample(w);
  if (!loan) return false;
  msg::PlainFrameInfo info;
  FillPlainInfo(f, request_id, &info);
  StorePlainInfo(info, loan->bytes());
  uint8_t* out = static_cast<uint8_t*>(loan->bytes()) + PixelsOffset<T>();
  const size_t row_bytes = info.step();
  if (f.image.isContinuous()) {
    std::memcpy(out, f.image.data, row_bytes * static_cast<size_t>(f.image.rows));
  } else {
    for (int r = 0; r < f.image.rows; ++r) std::memcpy(out + r * row_bytes, f.image.ptr(r), row_bytes);
  }
  return loan->Write();
}

}  // namespace

Result<FrameTransport> ParseFrameTransport(const std::string& name) {
  if (name == "copy") return FrameTransport::kCopy;
  if (name == "zero-copy") return FrameTransport::kZeroCopy;
  if (name == "auto") return FrameTransport::kAuto;
  return InvalidInput("frame transport must be copy, zero-copy or auto, got '" + name + "'");
}

const char* ToString(FrameTransport t) {
  switch (t) {
    case FrameTransport::kCopy: return "copy";
    case FrameTransport::kZeroCopy: return "zero-copy";
    case FrameTransport::kAuto: return "auto";
  }
  return "?";
}

const char* ToString(FrameDelivery d) {
  switch (d) {
    case FrameDelivery::kLoop: return "loop";
    case FrameDelivery::kMiddleware: return "middleware";
  }
  return "?";
}

std::optional<FrameClass> FrameClassFor(uint64_t payload_bytes) {
  for (FrameClass c : {FrameClass::kS, FrameClass::kM, FrameClass::kL})
    if (payload_bytes <= CapacityBytes(c)) return c;
  return std::nullopt;
}

uint64_t CapacityBytes(FrameClass c) {
  switch (c) {
    case FrameClass::kS: return msg::PLAIN_FRAME_S_BYTES;
    case FrameClass::kM: return msg::PLAIN_FRAME_M_BYTES;
    case FrameClass::kL: return msg::PLAIN_FRAME_L_BYTES;
  }
  return 0;
}

const char* ZeroCopyTopic(FrameClass c) {
  switch (c) {
    case FrameClass::kS: return topics::kImagingFrameZeroCopyS;
    case FrameClass::kM: return topics::kImagingFrameZeroCopyM;
    case FrameClass::kL: return topics::kImagingFrameZeroCopyL;
  }
  return "";
}

uint64_t MaxZeroCopyBytes() { return CapacityBytes(FrameClass::kL); }

void FillPlainInfo(const Frame& f, uint64_t request_id, msg::PlainFrameInfo* info) {
  SEMVS_DEMAND(f.image.type() == CV_8UC1 || f.image.type() == CV_16UC1,
               "frames are mono8 or mono16, got OpenCV type " << f.image.type());
  const bool mono16 = f.image.type() == CV_16UC1;
  const uint32_t step = static_cast<uint32_t>(f.image.cols) * (mono16 ? 2u : 1u);
  info->seq(f.seq);
  info->stamp(FromSeconds(f.stamp_s));
  info->request_id(request_id);
  info->width(static_cast<uint32_t>(f.image.cols));
  info->height(static_cast<uint32_t>(f.image.rows));
  info->encoding(mono16 ? msg::PLAIN_ENCODING_MONO16 : msg::PLAIN_ENCODING_MONO8);
  info->step(step);
  info->payload_bytes(step * static_cast<uint32_t>(f.image.rows));
  info->stage_pose_known(f.stage_pose.has_value());
  info->pixel_size_um(f.pixel_size_um);
  info->magnification(f.magnification);
  info->working_distance_mm(f.working_distance_mm);
  info->dwell_time_us(f.dwell_time_us);
  info->stage_pose(f.stage_pose ? ToMsg(*f.stage_pose) : msg::Pose6());
}

Result<Frame> ViewPlainFrame(const msg::PlainFrameInfo& m, const uint8_t* pixels, uint64_t capacity_bytes) {
  const bool mono8 = m.encoding() == msg::PLAIN_ENCODING_MONO8;
  const bool mono16 = m.encoding() == msg::PLAIN_ENCODING_MONO16;
  if (!mono8 && !mono16) return InvalidInput("plain frame encoding " + std::to_string(m.encoding()) + " is unknown");
  if (m.width() == 0 || m.height() == 0) return InvalidInput("plain frame has zero width or height");
  const uint64_t row_bytes = static_cast<uint64_t>(m.width()) * (mono16 ? 2 : 1);
  if (m.step() < row_bytes)
    return InvalidInput("plain frame step " + std::to_string(m.step()) + " is shorter than a row (" +
                        std::to_string(row_bytes) + " bytes)");
  const uint64_t expected = static_cast<uint64_t>(m.step()) * m.height();
  if (m.payload_bytes() != expected || expected > capacity_bytes)
    return InvalidInput("plain frame payload of " + std::to_string(m.payload_bytes()) + " bytes, expected step x height = " +
                        std::to_string(expected) + " within the class capacity " + std::to_string(capacity_bytes));
  if (!std::isfinite(m.pixel_size_um()) || m.pixel_size_um() < 0)
    return InvalidInput("plain frame pixel size must be finite and non-negative");
  Frame f;
  // A header over the loaned bytes: cv::Mat neither copies nor frees them.
  f.image = cv::Mat(static_cast<int>(m.height()), static_cast<int>(m.width()), mono16 ? CV_16UC1 : CV_8UC1,
                    const_cast<uint8_t*>(pixels), m.step());
  f.seq = m.seq();
  f.stamp_s = ToSeconds(m.stamp());
  f.pixel_size_um = m.pixel_size_um();
  f.magnification = m.magnification();
  f.working_distance_mm = m.working_distance_mm();
  f.dwell_time_us = m.dwell_time_us();
  if (m.stage_pose_known()) f.stage_pose = FromMsg(m.stage_pose());
  return f;
}

msg::PlainFrameInfo LoadPlainInfo(const void* sample) {
  msg::PlainFrameInfo info;
  std::memcpy(static_cast<void*>(&info), sample, sizeof(info));
  return info;
}

void StorePlainInfo(const msg::PlainFrameInfo& info, void* sample) {
  std::memcpy(sample, static_cast<const void*>(&info), sizeof(info));
}

Frame FrameRef::Keep() const {
  Frame f = frame;
  f.image = frame.image.clone();
  return f;
}

// ---- writer side ----

struct ZeroCopyFrameWriter::Impl {
  Impl(uint32_t domain_id, const std::string& name) : local(LocalOptions(domain_id, name)) {
    s = local.MakeWriter<msg::FrameS>(ZeroCopyTopic(FrameClass::kS), qos::kImageZeroCopy);
    m = local.MakeWriter<msg::FrameM>(ZeroCopyTopic(FrameClass::kM), qos::kImageZeroCopy);
    l = local.MakeWriter<msg::FrameL>(ZeroCopyTopic(FrameClass::kL), qos::kImageZeroCopy);
  }
  Participant local;
  std::unique_ptr<Writer<msg::FrameS>> s;
  std::unique_ptr<Writer<msg::FrameM>> m;
  std::unique_ptr<Writer<msg::FrameL>> l;
};

ZeroCopyFrameWriter::ZeroCopyFrameWriter(uint32_t domain_id, const std::string& name)
    : impl_(std::make_unique<Impl>(domain_id, name)) {}

ZeroCopyFrameWriter::~ZeroCopyFrameWriter() = default;

bool ZeroCopyFrameWriter::Write(const Frame& f, uint64_t request_id) {
  const uint64_t bytes = f.image.total() * f.image.elemSize();
  const std::optional<FrameClass> c = FrameClassFor(bytes);
  if (!c) return false;
  switch (*c) {
    case FrameClass::kS: return WritePlain(*impl_->s, f, request_id);
    case FrameClass::kM: return WritePlain(*impl_->m, f, request_id);
    case FrameClass::kL: return WritePlain(*impl_->l, f, request_id);
  }
  return false;
}

struct LoanedFrame::Impl {
  template <typename T>
  Impl(WriterLoan<T>&& l, int rows, int cols, int cv_type) : loan(std::in_place_type<WriterLoan<T>>, std::move(l)) {
    std::visit([&](auto& w) { pixels = static_cast<uint8_t*>(w.bytes()) + PixelsOffset<T>(); }, loan);
    frame.image = cv::Mat(rows, cols, cv_type, pixels);
  }
  std::variant<WriterLoan<msg::FrameS>, WriterLoan<msg::FrameM>, WriterLoan<msg::FrameL>> loan;
  uint8_t* pixels = nullptr;
  Frame frame;
};

LoanedFrame::LoanedFrame(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LoanedFrame::LoanedFrame(LoanedFrame&&) noexcept = default;
LoanedFrame::~LoanedFrame() = default;

Frame& LoanedFrame::frame() { return impl_->frame; }

bool LoanedFrame::Publish(uint64_t request_id) {
  if (!impl_) return false;
  const std::unique_ptr<Impl> spent = std::move(impl_);
  const cv::Mat& m = spent->frame.image;
  if (m.data != spent->pixels || !m.isContinuous() || (m.type() != CV_8UC1 && m.type() != CV_16UC1)) {
    spdlog::error("frames: a loaned frame's image was replaced before Publish(); not published");
    return false;  // the loan goes back to the pool with `spent`
  }
  return std::visit(
      [&](auto& w) {
        msg::PlainFrameInfo info;
        FillPlainInfo(spent->frame, request_id, &info);
        StorePlainInfo(info, w.bytes());
        return w.Write();
      },
      spent->loan);
}

namespace {

template <typename T>
std::optional<LoanedFrame> LoanFrom(Writer<T>& w, int rows, int cols, int cv_type) {
  std::optional<WriterLoan<T>> loan = LoanSample(w);
  if (!loan) return std::nullopt;
  return LoanedFrame(std::make_unique<LoanedFrame::Impl>(std::move(*loan), rows, cols, cv_type));
}

}  // namespace

std::optional<LoanedFrame> ZeroCopyFrameWriter::Loan(int rows, int cols, int cv_type) {
  if (rows <= 0 || cols <= 0 || (cv_type != CV_8UC1 && cv_type != CV_16UC1)) return std::nullopt;
  const uint64_t bytes = static_cast<uint64_t>(rows) * static_cast<uint64_t>(cols) * (cv_type == CV_16UC1 ? 2 : 1);
  const std::optional<FrameClass> c = FrameClassFor(bytes);
  if (!c) return std::nullopt;
  switch (*c) {
    case FrameClass::kS: return LoanFrom(*impl_->s, rows, cols, cv_type);
    case FrameClass::kM: return LoanFrom(*impl_->m, rows, cols, cv_type);
    case FrameClass::kL: return LoanFrom(*impl_->l, rows, cols, cv_type);
  }
  return std::nullopt;
}

int ZeroCopyFrameWriter::matched() const {
  return impl_->s->matched() + impl_->m->matched() + impl_->l->matched();
}

bool ZeroCopyFrameWriter::WaitForMatch(FrameClass c, int at_least, std::chrono::milliseconds timeout) const {
  switch (c) {
    case FrameClass::kS: return impl_->s->WaitForMatch(at_least, timeout);
    case FrameClass::kM: return impl_->m->WaitForMatch(at_least, timeout);
    case FrameClass::kL: return impl_->l->WaitForMatch(at_least, timeout);
  }
  return false;
}

bool ZeroCopyFrameWriter::WaitForAcknowledgments(std::chrono::milliseconds timeout) {
  return impl_->s->WaitForAcknowledgments(timeout) && impl_->m->WaitForAcknowledgments(timeout) &&
         impl_->l->WaitForAcknowledgments(timeout);
}

// ---- reader side ----

namespace {

// A data-sharing reader of one class. Data is announced on its status
// condition (loop delivery) or by calling `on_data` on the middleware's
// thread (DeliverOnMiddlewareThread).
template <typename T>
class PlainReader {
 public:
  PlainReader(Participant& p, const char* topic, const char* profile) : participant_(p), topic_(topic) {
    listener_.owner = this;
    reader_ = p.subscriber()->create_datareader_with_profile(p.TopicFor<T>(topic), profile, &listener_,
                                                             fdds::StatusMask::subscription_matched());
    if (!reader_) ThrowEntityError(p, "data reader", topic, profile);
    reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
  }
  ~PlainReader() {
    reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);  // joins the middleware's threads for it
  }
  PlainReader(const PlainReader&) = delete;
  PlainReader& operator=(const PlainReader&) = delete;

  void DeliverOnMiddlewareThread(std::function<void()> fn) {
    listener_.on_data = std::move(fn);
    fdds::StatusMask mask = fdds::StatusMask::subscription_matched();
    mask << fdds::StatusMask::data_available();
    reader_->set_listener(&listener_, mask);
    reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::none());
  }
  int matched() const { return matches_.count(); }
  bool WaitForMatch(int at_least, std::chrono::milliseconds timeout) const {
    return matches_.WaitFor(at_least, timeout);
  }
  // A writer of the process `process` (hex GUID prefix) is matched.
  bool MatchedFrom(const std::string& process) const {
    return matches_.WaitForPeer([&](const std::string& peer) { return SameWriterProcess(process, peer); },
                                std::chrono::milliseconds(0));
  }
  fdds::StatusCondition& condition() { return reader_->get_statuscondition(); }
  fdds::DataReader* raw() { return reader_; }
  const std::string& topic() const { return topic_; }

 private:
  struct Listener : fdds::DataReaderListener {
    PlainReader* owner = nullptr;
    std::function<void()> on_data;
    void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
      owner->matches_.Update(s.current_count, s.current_count_change, s.last_publication_handle);
    }
    void on_data_available(fdds::DataReader*) override {
      if (on_data) on_data();
    }
  };
  Participant& participant_;
  std::string topic_;
  MatchCounter matches_;
  Listener listener_;
  fdds::DataReader* reader_ = nullptr;
};

// Where the in-place frames' time goes, for the log line when the input
// goes: the producer's stamp → the writer's write() (SampleInfo's source
// timestamp: the producer's copy into the loan), write() → the reader's
// reception (the data-sharing notification and its listener thread's
// wake-up), reception → the handler (the delivery thread's wake-up and the
// drain). Only frames stamped on the wall clock (imaging's; the benchmark
// stamps CLOCK_MONOTONIC) and at most kMaxPathSamples of them.
class PathTimes {
 public:
  PathTimes() {
    to_write_ms_.reserve(kMaxPathSamples);
    to_reception_ms_.reserve(kMaxPathSamples);
    to_handler_ms_.reserve(kMaxPathSamples);
  }
  void Add(double stamp_s, const SampleInfo& info) {
    const double now_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    if (std::abs(now_s - stamp_s) > 60) return;
    const double write_s = static_cast<double>(info.source_timestamp.to_ns()) * 1e-9;
    const double reception_s = static_cast<double>(info.reception_timestamp.to_ns()) * 1e-9;
    // The last kMaxPathSamples frames, in place: no allocation per frame, no growth.
    const size_t i = count_++ % kMaxPathSamples;
    if (to_write_ms_.size() < kMaxPathSamples) {
      to_write_ms_.push_back(0);
      to_reception_ms_.push_back(0);
      to_handler_ms_.push_back(0);
    }
    to_write_ms_[i] = (write_s - stamp_s) * 1e3;
    to_reception_ms_[i] = (reception_s - write_s) * 1e3;
    to_handler_ms_[i] = (now_s - reception_s) * 1e3;
  }
  bool empty() const { return to_write_ms_.empty(); }
  std::string Summary() const {
    return std::to_string(count_) + " frames (the last " + std::to_string(to_write_ms_.size()) +
           "), p50 / p99 in ms: stamp to write() " + Quantiles(to_write_ms_) +
           ", write() to reception " + Quantiles(to_reception_ms_) + ", reception to handler " +
           Quantiles(to_handler_ms_);
  }

 private:
  static constexpr size_t kMaxPathSamples = 4096;
  static std::string Quantiles(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const auto at = [&v](double q) { return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5)]; };
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3f / %.3f", at(0.5), at(0.99));
    return buf;
  }
  std::vector<double> to_write_ms_, to_reception_ms_, to_handler_ms_;
  uint64_t count_ = 0;
};

}  // namespace

struct FrameInput::Plain {
  Plain(uint32_t domain_id, const std::string& name, const char* profile) : local(LocalOptions(domain_id, name)) {
    s = std::make_unique<PlainReader<msg::FrameS>>(local, ZeroCopyTopic(FrameClass::kS), profile);
    m = std::make_unique<PlainReader<msg::FrameM>>(local, ZeroCopyTopic(FrameClass::kM), profile);
    l = std::make_unique<PlainReader<msg::FrameL>>(local, ZeroCopyTopic(FrameClass::kL), profile);
  }
  ~Plain() {
    // The readers first: their middleware threads may be delivering.
    s.reset();
    m.reset();
    l.reset();
  }
  int matched() const { return s->matched() + m->matched() + l->matched(); }
  bool MatchedFrom(const std::string& process) const {
    return s->MatchedFrom(process) || m->MatchedFrom(process) || l->MatchedFrom(process);
  }
  PathTimes path;  // guarded by FrameInput::mu_
  Participant local;
  std::unique_ptr<PlainReader<msg::FrameS>> s;
  std::unique_ptr<PlainReader<msg::FrameM>> m;
  std::unique_ptr<PlainReader<msg::FrameL>> l;
};

namespace {

// Takes every sample of `r` in place and hands each valid frame to `use`
// while its loan is held; `overwritten` is called when the writer reused a
// sample before the handler was done with it.
template <typename T, typename Trust, typename Use, typename Bad>
void DrainPlain(PlainReader<T>& r, const Trust& trust, const Use& use, const Bad& bad, uint64_t* overwritten) {
  ReaderLoan<T> loan(r.raw());
  while (loan.Take()) {
    if (!loan.info().valid_data || !trust(loan.info())) continue;
    const msg::PlainFrameInfo info = LoadPlainInfo(loan.bytes());
    const uint8_t* pixels = static_cast<const uint8_t*>(loan.bytes()) + PixelsOffset<T>();
    Result<Frame> f = ViewPlainFrame(info, pixels, sizeof(PixelsOf<T>));
    if (!f.ok()) {
      bad("bad zero-copy frame " + std::to_string(info.seq()) + ": " + f.status().message());
      continue;
    }
    use(*f, info.request_id(), loan.info());
    if (!loan.still_valid()) {
      ++*overwritten;
      bad("zero-copy frame " + std::to_string(f->seq) +
          " was overwritten by the writer while it was processed (handler slower than the writer's history)");
    }
  }
}

}  // namespace

FrameInput::FrameInput(Participant& participant, Dispatcher& dispatcher, FrameTransport transport, Handler on_frame,
                       BadFrame on_bad, FrameDelivery delivery, ZeroCopyReliability reliability)
    : participant_(participant),
      dispatcher_(dispatcher),
      transport_(transport),
      delivery_(delivery),
      on_frame_(std::move(on_frame)),
      on_bad_(std::move(on_bad)),
      copy_sample_(std::make_unique<msg::Frame>()) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  if (transport_ != FrameTransport::kCopy) {
    const bool best_effort = reliability == ZeroCopyReliability::kBestEffort ||
                             (reliability == ZeroCopyReliability::kDefault && transport_ == FrameTransport::kAuto);
    plain_ = std::make_unique<Plain>(participant.options().domain_id, participant.options().name,
                                     best_effort ? kImageZeroCopyBestEffort : qos::kImageZeroCopy);
    if (delivery_ == FrameDelivery::kMiddleware) {
      plain_->s->DeliverOnMiddlewareThread([this] { OnPlainFrame(); });
      plain_->m->DeliverOnMiddlewareThread([this] { OnPlainFrame(); });
      plain_->l->DeliverOnMiddlewareThread([this] { OnPlainFrame(); });
    } else {
      dispatcher_.Watch(&plain_->s->condition(), plain_->s->topic(), [this] { OnPlainFrame(); });
      dispatcher_.Watch(&plain_->m->condition(), plain_->m->topic(), [this] { OnPlainFrame(); });
      dispatcher_.Watch(&plain_->l->condition(), plain_->l->topic(), [this] { OnPlainFrame(); });
    }
  }
  if (transport_ != FrameTransport::kZeroCopy) MakeCopyReader();
  if (transport_ == FrameTransport::kAuto) WatchFallback();
}

FrameInput::~FrameInput() {
  if (plain_) {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (!plain_->path.empty()) spdlog::info("frames in place: {}", plain_->path.Summary());
  }
  if (plain_ && delivery_ == FrameDelivery::kLoop) {
    dispatcher_.Unwatch(&plain_->s->condition());
    dispatcher_.Unwatch(&plain_->m->condition());
    dispatcher_.Unwatch(&plain_->l->condition());
  }
  plain_.reset();  // joins the middleware's delivery threads (not under mu_: they may be waiting for it)
  std::lock_guard<std::recursive_mutex> lock(mu_);
  if (copy_) dispatcher_.Unwatch(&copy_->condition());
}

void FrameInput::TrustOnly(WriterBinding* binding) {
  if (delivery_ != FrameDelivery::kLoop)
    throw std::logic_error("FrameInput::TrustOnly needs loop delivery (a writer binding is loop state)");
  std::lock_guard<std::recursive_mutex> lock(mu_);
  binding_ = binding;
}

FrameInputStats FrameInput::stats() const {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  return stats_;
}

void FrameInput::MakeCopyReader() {
  copy_ = participant_.MakeReader<msg::Frame>(topics::kImagingFrame, qos::kImageReliable);
  dispatcher_.Watch(&copy_->condition(), copy_->topic(), [this] { DrainCopy(); });
  drop_posted_ = false;
}

void FrameInput::WatchFallback() {
  dispatcher_.Every(
      kFallbackCheck,
      [this, alive = std::weak_ptr<bool>(alive_), last_bound = std::string()]() mutable {
        if (alive.expired()) return;
        std::lock_guard<std::recursive_mutex> lock(mu_);
        // With a binding: the copying path is back whenever the bound writer
        // changes (the imaging side restarted), and while the bound
        // process's zero-copy writer is not matched. A killed writer stays
        // matched until its participant lease runs out (10 s), and Fast DDS
        // 2.9 delivered no frame in place from the new writer meanwhile
        // (fault bench, imaging kill, frames auto): the copying path carries
        // them until the zero-copy path has caught up again (SeenBefore).
        const std::string bound = binding_ ? binding_->Bound() : std::string();
        const bool rebound = !bound.empty() && !last_bound.empty() && bound != last_bound;
        if (!bound.empty()) last_bound = bound;
        if (copy_) return;
        if (!rebound && (bound.empty() ? plain_->matched() > 0 : plain_->MatchedFrom(bound))) return;
        MakeCopyReader();
        ++stats_.copy_reader_restores;
        spdlog::info(rebound ? "frames: the writer is a new process (" + bound + "), back on the copying topic"
                     : plain_->matched() == 0 ? std::string("frames: no zero-copy writer matched any more, back on the copying topic")
                                              : "frames: no zero-copy writer of the bound process " + bound +
                                                    " matched, back on the copying topic");
      },
      "frame fallback");
}

void FrameInput::DrainCopy() {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  SampleInfo info;
  while (copy_ && copy_->TakeNext(copy_sample_.get(), &info)) {
    if (!info.valid_data) continue;
    if (binding_ && !binding_->Accept(info)) {
      ++stats_.foreign;
      continue;
    }
    Result<Frame> f = FromMsg(*copy_sample_);
    if (!f.ok()) {
      on_bad_("bad frame " + std::to_string(copy_sample_->header().seq()) + ": " + f.status().message());
      continue;
    }
    if (SeenBefore(*f)) {
      ++stats_.duplicates;
      continue;
    }
    ++stats_.copied;
    Deliver(FrameRef{*f, copy_sample_->request_id(), false});
  }
}

void FrameInput::OnPlainFrame() {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  const auto use = [this](const Frame& f, uint64_t request_id, const SampleInfo& info) {
    if (SeenBefore(f)) {
      ++stats_.duplicates;
      return;
    }
    ++stats_.zero_copy;
    plain_->path.Add(f.stamp_s, info);
    Deliver(FrameRef{f, request_id, true});
  };
  const auto trust = [this](const SampleInfo& info) {
    if (!binding_ || binding_->Accept(info)) return true;
    ++stats_.foreign;
    return false;
  };
  DrainPlain(*plain_->s, trust, use, on_bad_, &stats_.overwritten);
  DrainPlain(*plain_->m, trust, use, on_bad_, &stats_.overwritten);
  DrainPlain(*plain_->l, trust, use, on_bad_, &stats_.overwritten);
}

// A frame seen before came by both paths. In auto mode that is when the
// copying reader goes: the zero-copy path is up (it loses nothing after its
// first frame) and the copying path, reliable and in order, has delivered
// every frame before it (a best-effort zero-copy reader may have missed the
// first ones, and the copying path can lag by more than a frame: 2048x2048).
bool FrameInput::SeenBefore(const Frame& f) {
  const std::pair<uint64_t, double> key{f.seq, f.stamp_s};
  const bool seen = std::find(recent_.begin(), recent_.end(), key) != recent_.end();
  if (!seen) {
    recent_.push_back(key);
    if (recent_.size() > kRecentFrames) recent_.pop_front();
    return false;
  }
  if (transport_ != FrameTransport::kAuto || !copy_ || drop_posted_) return true;
  drop_posted_ = true;
  dispatcher_.Post([this] {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (!copy_) return;
    dispatcher_.Unwatch(&copy_->condition());
    copy_.reset();
    ++stats_.copy_reader_drops;
    spdlog::info("frames: zero-copy from imaging on this host and the copying path caught up, copying reader dropped");
  });
  return true;
}

void FrameInput::Deliver(const FrameRef& ref) { on_frame_(ref); }

int FrameInput::matched() const {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  return (copy_ ? copy_->matched() : 0) + (plain_ ? plain_->matched() : 0);
}

bool FrameInput::WaitForMatch(int at_least, std::chrono::milliseconds timeout) const {
  const auto deadline = Clock::now() + timeout;
  while (matched() < at_least) {
    if (Clock::now() >= deadline) return false;
    // plain_ lives as long as this; copy_ is only dropped when plain_ exists.
    if (plain_) plain_->s->WaitForMatch(at_least, std::chrono::milliseconds(20));
    else copy_->WaitForMatch(at_least, std::chrono::milliseconds(20));
  }
  return true;
}

bool FrameInput::copy_reader_active() const {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  return copy_ != nullptr;
}

}  // namespace semvs::dds
