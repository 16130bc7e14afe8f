// A reader fed malformed samples between valid ones (what the DDS fuzz peer
// does on every topic) must still hand every valid one to its handler, with
// no later sample needed to wake it: a Dispatcher drain that stopped at the
// first sample SafeTypeSupport refused would leave the valid ones queued
// behind it until the next arrival — and a request lost that way is a teach
// that never gets a reply (FuzzPeer.Positioning…, docs/reliability.md).
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "raw_writer.h"
#include "semvs/common/domain_lock.h"
#include "semvs/dds/dispatcher.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/topics.h"

using namespace std::chrono_literals;

namespace semvs::fuzz {
namespace {

dds::ParticipantOptions On(uint32_t domain, const char* name) {
  dds::ParticipantOptions o;
  o.domain_id = domain;
  o.name = name;
  return o;
}

// Bytes no type support takes: an unknown encapsulation, then junk.
std::vector<uint8_t> Malformed(int k) { return {0x00, 0x07, 0x00, 0x00, uint8_t(k), 0xff, 0xff, 0xff}; }

TEST(MalformedSamples, EveryValidSampleBehindMalformedOnesReachesTheHandler) {
  uint32_t domain = 40 + static_cast<uint32_t>(getpid() % 100);
  const int lock = ClaimTestDomain(&domain);
  ASSERT_GE(lock, 0) << "no free test domain";
  dds::Participant writer_side(On(domain, "semvs-test-typed"));
  dds::Participant raw_side(On(domain, "semvs-test-raw"));
  dds::Participant reader_side(On(domain, "semvs-test-reader"));
  const std::string topic = "rt/semvs/test/malformed_request";
  auto typed = writer_side.MakeWriter<msg::ColumnCommand>(topic, dds::qos::kCommand);
  auto raw = RawWriter::Make<msg::ColumnCommand>(raw_side, topic, dds::qos::kCommand);
  auto reader = reader_side.MakeReader<msg::ColumnCommand>(topic, dds::qos::kCommand);
  ASSERT_TRUE(reader->WaitForMatch(2, 20s));
  ASSERT_TRUE(typed->WaitForMatch(1, 20s));

  std::mutex mu;
  std::condition_variable cv;
  std::vector<double> got;
  dds::Dispatcher d;
  d.On<msg::ColumnCommand>(*reader, [&](const msg::ColumnCommand& c, const dds::SampleInfo&) {
    std::lock_guard<std::mutex> l(mu);
    got.push_back(c.value());
    cv.notify_all();
  });
  std::thread loop([&] { d.Run(); });
  constexpr int kValid = 20;
  for (int k = 0; k < kValid; ++k) {
    // Three refused samples before each valid one (the peer's mix, at once).
    for (int j = 0; j < 3; ++j) ASSERT_TRUE(raw->Write(Malformed(k)));
    msg::ColumnCommand c;
    c.value(k);
    ASSERT_TRUE(typed->Write(c));
  }
  ASSERT_TRUE(typed->WaitForAcknowledgments(20s));
  {
    std::unique_lock<std::mutex> l(mu);
    cv.wait_for(l, 10s, [&] { return got.size() >= kValid; });
    EXPECT_EQ(got.size(), size_t(kValid)) << "valid samples reached the handler with nothing written after them";
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], double(i));
  }
  d.Stop();
  loop.join();
  ::close(lock);
}

}  // namespace
}  // namespace semvs::fuzz
