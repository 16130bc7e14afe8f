// Loaned frames in one process: the handler sees the writer's sample in place
// (no copy), Keep() owns a copy, and a pointer kept past the handler is a
// use after return that an AddressSanitizer build reports (the loan is
// poisoned when returned). Shared memory only, a domain of its own.
#include <gtest/gtest.h>
#include <unistd.h>

#include <functional>
#include <mutex>
#include <optional>

#include "semvs/dds/frame_transport.h"
#include "semvs/dds/loan.h"

namespace semvs::dds {
namespace {

using namespace std::chrono_literals;

Frame PatternFrame(int w, int h, uint64_t seq) {
  Frame f;
  f.image.create(h, w, CV_8UC1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) f.image.at<uint8_t>(r, c) = static_cast<uint8_t>((13 * r + 5 * c + seq) & 0xff);
  f.seq = seq;
  f.stamp_s = 42.0 + static_cast<double>(seq);
  f.pixel_size_um = 0.2;
  return f;
}

struct Received {
  int frames = 0;
  bool zero_copy = false;
  uint64_t request_id = 0;
  const uint8_t* view = nullptr;  // into the loan: dead after the handler
  Frame kept;
};

// Writes one 640x480 frame zero-copy (copied into a loan, or rendered in
// place) and takes it with a FrameInput delivering on `delivery`'s thread;
// `after_return` runs once the handler is done and the loan returned, while
// the writer and its pool still live.
Received WriteAndTakeOne(FrameDelivery delivery = FrameDelivery::kLoop, bool in_place = false,
                         const std::function<void(const Received&)>& after_return = {}) {
  ParticipantOptions o;
  o.domain_id = static_cast<uint32_t>(180 + getpid() % 40);
  o.profile = "semvs_shm_only";
  o.name = "semvs-loan-test";
  Participant p(o);
  Dispatcher d;
  Received got;
  std::mutex mu;  // middleware delivery: the handler runs beside this thread
  FrameInput in(
      p, d, FrameTransport::kZeroCopy,
      [&](const FrameRef& r) {
        std::lock_guard<std::mutex> lock(mu);
        ++got.frames;
        got.zero_copy = r.zero_copy;
        got.request_id = r.request_id;
        got.view = r.frame.image.data;
        got.kept = r.Keep();
        d.Stop();
      },
      [&](const std::string& why) {
        ADD_FAILURE() << why;
        d.Stop();
      },
      delivery);
  ZeroCopyFrameWriter w(o.domain_id, "semvs-loan-test-writer");
  EXPECT_TRUE(w.WaitForMatch(FrameClass::kM, 1, 20s));
  if (in_place) {
    std::optional<LoanedFrame> loan = w.Loan(480, 640, CV_8UC1);
    EXPECT_TRUE(loan.has_value());
    if (loan) {
      Frame& f = loan->frame();
      const Frame pattern = PatternFrame(640, 480, 3);
      pattern.image.copyTo(f.image);  // renders into the loan (same size and type: no reallocation)
      f.seq = pattern.seq;
      f.stamp_s = pattern.stamp_s;
      f.pixel_size_um = pattern.pixel_size_um;
      EXPECT_TRUE(loan->Publish(7));
    }
  } else {
    EXPECT_TRUE(w.Write(PatternFrame(640, 480, 3), 7));
  }
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  d.Every(50ms, [&] {
    if (std::chrono::steady_clock::now() > deadline) d.Stop();
  });
  d.Run();
  std::lock_guard<std::mutex> lock(mu);
  if (after_return) after_return(got);
  return got;
}

TEST(Loan, HandlerSeesTheSampleInPlaceAndKeepCopiesIt) {
  const Received got = WriteAndTakeOne();
  ASSERT_EQ(got.frames, 1);
  EXPECT_TRUE(got.zero_copy);
  EXPECT_EQ(got.request_id, 7u);
  const Frame expected = PatternFrame(640, 480, 3);
  ASSERT_EQ(got.kept.image.size(), expected.image.size());
  EXPECT_EQ(cv::norm(got.kept.image, expected.image, cv::NORM_INF), 0.0);
  EXPECT_NE(got.kept.image.data, got.view) << "Keep() must own its pixels";
  EXPECT_EQ(got.kept.seq, 3u);
  EXPECT_DOUBLE_EQ(got.kept.stamp_s, 45.0);
}

TEST(Loan, RenderedInPlaceAndDeliveredOnTheMiddlewareThread) {
  const Received got = WriteAndTakeOne(FrameDelivery::kMiddleware, true);
  ASSERT_EQ(got.frames, 1);
  EXPECT_TRUE(got.zero_copy);
  EXPECT_EQ(got.request_id, 7u);
  const Frame expected = PatternFrame(640, 480, 3);
  ASSERT_EQ(got.kept.image.size(), expected.image.size());
  EXPECT_EQ(cv::norm(got.kept.image, expected.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(got.kept.seq, 3u);
  EXPECT_DOUBLE_EQ(got.kept.stamp_s, 45.0);
}

TEST(Loan, ALoanedFrameWhoseImageWasReplacedIsNotPublished) {
  ZeroCopyFrameWriter w(static_cast<uint32_t>(180 + getpid() % 40), "semvs-loan-test-replaced");
  EXPECT_FALSE(w.Loan(480, 640, CV_32FC1).has_value()) << "only mono8 and mono16";
  EXPECT_FALSE(w.Loan(4096, 4096, CV_16UC1).has_value()) << "larger than the largest class";
  std::optional<LoanedFrame> loan = w.Loan(480, 640, CV_8UC1);
  ASSERT_TRUE(loan.has_value());
  loan->frame().image = cv::Mat(480, 640, CV_8UC1, cv::Scalar(1));  // no longer the loaned pixels
  EXPECT_FALSE(loan->Publish(1));
  EXPECT_FALSE(loan->Publish(1)) << "the loan is spent";
}

TEST(Loan, UseAfterReturnIsReportedUnderAddressSanitizer) {
  if (!kLoanPoisoning) GTEST_SKIP() << "needs an AddressSanitizer build (-fsanitize=address)";
  // The stale read must happen while the pool lives: after teardown ASan
  // would report heap-use-after-free whether the loan was poisoned or not.
  EXPECT_DEATH(WriteAndTakeOne(FrameDelivery::kLoop, false, [](const Received& got) {
                 if (got.frames != 1 || got.view == nullptr) return;  // no frame: no death, the test fails
                 volatile uint8_t b = got.view[0];
                 (void)b;
               }),
               "use-after-poison");
}

TEST(Loan, PlainViewRefusesInconsistentHeaders) {
  msg::PlainFrameInfo info;
  info.width(640);
  info.height(480);
  info.encoding(msg::PLAIN_ENCODING_MONO8);
  info.step(640);
  info.payload_bytes(640 * 480);
  std::vector<uint8_t> px(640 * 480);
  EXPECT_TRUE(ViewPlainFrame(info, px.data(), px.size()).ok());
  EXPECT_FALSE(ViewPlainFrame(info, px.data(), px.size() - 1).ok()) << "payload beyond the class capacity";
  info.payload_bytes(640 * 480 - 1);
  EXPECT_FALSE(ViewPlainFrame(info, px.data(), px.size()).ok()) << "payload disagrees with step x height";
  info.payload_bytes(640 * 480);
  info.encoding(9);
  EXPECT_FALSE(ViewPlainFrame(info, px.data(), px.size()).ok()) << "unknown encoding";
  info.encoding(msg::PLAIN_ENCODING_MONO16);
  EXPECT_FALSE(ViewPlainFrame(info, px.data(), px.size()).ok()) << "step shorter than a mono16 row";
}

// Fast DDS hands out loans only 4-byte aligned (loan.h): the header must
// round-trip at such an address without a typed access (UBSan would report
// "misaligned address" in the sanitized build).
TEST(Loan, PlainInfoRoundTripsAtAFourByteAlignedAddress) {
  msg::PlainFrameInfo info;
  FillPlainInfo(PatternFrame(64, 32, 9), 77, &info);
  alignas(8) uint8_t buffer[sizeof(msg::PlainFrameInfo) + 8] = {};
  uint8_t* at = buffer + 4;
  StorePlainInfo(info, at);
  const msg::PlainFrameInfo back = LoadPlainInfo(at);
  EXPECT_EQ(back.seq(), 9u);
  EXPECT_EQ(back.request_id(), 77u);
  EXPECT_EQ(back.width(), 64u);
  EXPECT_EQ(back.height(), 32u);
  EXPECT_EQ(back.payload_bytes(), 64u * 32u);
  EXPECT_DOUBLE_EQ(back.pixel_size_um(), 0.2);
  EXPECT_DOUBLE_EQ(back.stamp().sec() + back.stamp().nanosec() * 1e-9, 51.0);
}

TEST(Loan, FrameClassesCoverUpTo2048x2048Mono8) {
  EXPECT_EQ(FrameClassFor(512 * 512), FrameClass::kS);
  EXPECT_EQ(FrameClassFor(512 * 512 + 1), FrameClass::kM);
  EXPECT_EQ(FrameClassFor(1024 * 768 * 2), FrameClass::kL);
  EXPECT_EQ(FrameClassFor(2048 * 2048), FrameClass::kL);
  EXPECT_FALSE(FrameClassFor(2048 * 2048 + 1).has_value());
  EXPECT_FALSE(ParseFrameTransport("fast").ok());
  EXPECT_EQ(*ParseFrameTransport("zero-copy"), FrameTransport::kZeroCopy);
}

}  // namespace
}  // namespace semvs::dds
