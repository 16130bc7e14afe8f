// SafeTypeSupport (issue 19, found by the DDS fuzz peer): malformed payloads
// fail deserialisation instead of throwing out of take() or allocating what
// a forged sequence length claims.
#include <gtest/gtest.h>

#include <cstring>

#include "semvs/dds/safe_type.h"

namespace semvs::dds {
namespace {

template <typename T>
SerializedPayload_t Serialize(T sample) {
  typename TypeSupportOf<T>::type ps;
  SerializedPayload_t payload(ps.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(ps.serialize(&sample, &payload));
  return payload;
}

msg::SupervisorReply ReplyWithStages() {
  msg::SupervisorReply r;
  r.status().message("done");
  r.iterations(7);
  r.stages({msg::SUP_STAGE_LIMIT, msg::SUP_STAGE_DIVERGED});
  r.stage_first_iteration({0, 3});
  return r;
}

// Offset of the `stages` length in a serialised ReplyWithStages() (LE).
size_t StagesLengthOffset(const SerializedPayload_t& p) {
  const uint8_t pattern[12] = {2, 0, 0, 0, msg::SUP_STAGE_LIMIT, 0, 0, 0, msg::SUP_STAGE_DIVERGED, 0, 0, 0};
  for (size_t i = 4; i + sizeof(pattern) <= p.length; ++i)
    if (std::memcmp(p.data + i, pattern, sizeof(pattern)) == 0) return i;
  ADD_FAILURE() << "stages not found in the payload";
  return 0;
}

TEST(SafeTypeSupport, ValidSamplesStillDeserialise) {
  SafeTypeSupport<msg::SupervisorReplyPubSubType> safe;
  SerializedPayload_t p = Serialize(ReplyWithStages());
  msg::SupervisorReply out;
  ASSERT_TRUE(safe.deserialize(&p, &out));
  EXPECT_EQ(out.iterations(), 7u);
  EXPECT_EQ(out.stages().size(), 2u);
  EXPECT_EQ(out.stage_first_iteration().size(), 2u);
}

TEST(SafeTypeSupport, ForgedEnumSequenceLengthIsRefusedBeforeAllocating) {
  SerializedPayload_t p = Serialize(ReplyWithStages());
  const size_t at = StagesLengthOffset(p);
  for (uint32_t forged : {0xffffffffu, 0x10000000u, 3u + p.length / 4}) {
    std::memcpy(p.data + at, &forged, 4);
    msg::SupervisorReply out;
    SafeTypeSupport<msg::SupervisorReplyPubSubType> safe;
    EXPECT_FALSE(safe.deserialize(&p, &out)) << forged;
    EXPECT_TRUE(out.stages().empty()) << forged;
  }
  EXPECT_FALSE(SupervisorReplyStagesFit(p));
  const uint32_t two = 2;
  std::memcpy(p.data + at, &two, 4);
  EXPECT_TRUE(SupervisorReplyStagesFit(p));
}

TEST(SafeTypeSupport, UnknownEncapsulationFailsInsteadOfThrowing) {
  msg::Frame f;
  f.width(2);
  f.height(2);
  f.pixels({1, 2, 3, 4});
  SerializedPayload_t p = Serialize(f);
  p.data[1] = 0x05;  // no CDR representation fastcdr knows
  msg::Frame out;
  msg::FramePubSubType generated;
  EXPECT_ANY_THROW(generated.deserialize(&p, &out));  // what a reader's take() saw before
  SafeTypeSupport<msg::FramePubSubType> safe;
  EXPECT_FALSE(safe.deserialize(&p, &out));
  SafeTypeSupport<msg::SupervisorReplyPubSubType> safe_reply;
  SerializedPayload_t r = Serialize(ReplyWithStages());
  r.data[1] = 0x07;
  msg::SupervisorReply reply;
  EXPECT_FALSE(safe_reply.deserialize(&r, &reply));
}

TEST(SafeTypeSupport, TruncatedPayloadsFail) {
  SerializedPayload_t p = Serialize(ReplyWithStages());
  SafeTypeSupport<msg::SupervisorReplyPubSubType> safe;
  for (uint32_t len = 0; len < p.length; len += 3) {
    SerializedPayload_t cut(p.length);
    std::memcpy(cut.data, p.data, len);
    cut.length = len;
    msg::SupervisorReply out;
    EXPECT_FALSE(safe.deserialize(&cut, &out)) << len;
  }
}

}  // namespace
}  // namespace semvs::dds
