// The fuzz peer's generators keep their contracts: the same seed gives the
// same samples, hostile requests always carry something a service must
// refuse, and mutated bytes never make the generated type support throw
// through dds::SafeTypeSupport.
#include <gtest/gtest.h>

#include <cmath>

#include "fuzz_samples.h"

namespace semvs::fuzz {
namespace {

bool Bad(double v, double limit) { return !std::isfinite(v) || std::abs(v) >= limit; }
bool AnyBad(const msg::Pose6& p, double limit) {
  return Bad(p.x_um(), limit) || Bad(p.y_um(), limit) || Bad(p.z_um(), limit) || Bad(p.rx_rad(), limit) ||
         Bad(p.ry_rad(), limit) || Bad(p.rz_rad(), limit);
}
bool AnyBad(const msg::Twist6& t, double limit) {
  return Bad(t.vx_um_s(), limit) || Bad(t.vy_um_s(), limit) || Bad(t.vz_um_s(), limit) || Bad(t.wx_rad_s(), limit) ||
         Bad(t.wy_rad_s(), limit) || Bad(t.wz_rad_s(), limit);
}

TEST(FuzzSamples, SameSeedSameSamples) {
  Fuzz a(7), b(7);
  SeqSource sa, sb;
  for (int i = 0; i < 200; ++i) {
    msg::Frame fa, fb;
    Fill(a, sa, &fa);
    Fill(b, sb, &fb);
    ASSERT_EQ(Serialize(fa), Serialize(fb)) << i;
  }
}

TEST(FuzzSamples, HostileStageCommandsAreNeverValid) {
  Fuzz f(11);
  for (int i = 0; i < 2000; ++i) {
    msg::StageCommand c;
    Hostile(f, &c);
    switch (c.kind()) {
      case msg::STAGE_MOVE_ABSOLUTE:
      case msg::STAGE_MOVE_RELATIVE: EXPECT_TRUE(AnyBad(c.target(), 1e9)) << i; break;
      case msg::STAGE_VELOCITY:
        EXPECT_TRUE(AnyBad(c.twist(), 1e9) || !(c.timeout_s() > 0 && c.timeout_s() <= 5)) << i;
        break;
      case msg::STAGE_STOP: ADD_FAILURE() << "a valid stop " << i; break;
      default: break;  // unknown kind
    }
  }
}

TEST(FuzzSamples, HostileSupervisorRequestsNeverAbortOrTeach) {
  Fuzz f(12);
  for (int i = 0; i < 2000; ++i) {
    msg::SupervisorRequest r;
    Hostile(f, &r);
    EXPECT_NE(r.kind(), msg::SUP_ABORT) << i;
    EXPECT_NE(r.kind(), msg::SUP_TEACH) << i;
    if (r.kind() == msg::SUP_POSITION) {
      EXPECT_TRUE(AnyBad(r.start_offset(), 1e9) || r.mode() > msg::SUP_MODE_CONTINUOUS ||
                  r.law() > msg::SUP_LAW_POSE)
          << i;
    }
  }
}

TEST(FuzzSamples, HostileGrabsAndColumnCommandsAreOutOfRange) {
  Fuzz f(13);
  for (int i = 0; i < 500; ++i) {
    msg::GrabRequest g;
    Hostile(f, &g);
    EXPECT_TRUE(g.count() == 0 || g.count() >= 0x80000000u) << i;
    msg::ColumnCommand c;
    Hostile(f, &c);
    EXPECT_TRUE(c.kind() > msg::COLUMN_SET_STREAMING || Bad(c.value(), 1e300)) << i;
  }
}

TEST(FuzzSamples, MutatedBytesFailCleanlyThroughSafeTypeSupport) {
  Fuzz f(14);
  SeqSource s;
  int parsed = 0, unsafe_seen = 0;
  for (int i = 0; i < 3000; ++i) {
    msg::SupervisorReply r;
    FillReply(f, &r);
    std::vector<uint8_t> bytes = Serialize(r);
    Mutate(f, Mutation::kAny, &bytes);
    msg::SupervisorReply out;
    bool unsafe = false;
    parsed += Deserialize(bytes, &out, &unsafe) ? 1 : 0;
    unsafe_seen += unsafe ? 1 : 0;
    eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<uint32_t>(bytes.size()));
    if (!bytes.empty()) std::memcpy(p.data, bytes.data(), bytes.size());
    p.length = static_cast<uint32_t>(bytes.size());
    dds::SafeTypeSupport<msg::SupervisorReplyPubSubType> safe;
    msg::SupervisorReply again;
    EXPECT_NO_THROW(safe.deserialize(&p, &again)) << i;
  }
  // Both outcomes occur: the mutations are neither all harmless nor all fatal.
  EXPECT_GT(parsed, 0);
  EXPECT_GT(unsafe_seen, 0);
}

}  // namespace
}  // namespace semvs::fuzz
