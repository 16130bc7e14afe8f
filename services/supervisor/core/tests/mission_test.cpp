#include <gtest/gtest.h>

#include "semvs/supervisor/mission.h"

namespace semvs::supervisor {
namespace {

TEST(Mission, DeclaredOrder) {
  Phase p = Phase::kIdle;
  const Phase expected[] = {Phase::kBringUp, Phase::kAutofocus, Phase::kTeach, Phase::kMoveToStart,
                            Phase::kPosition, Phase::kDone};
  p = *NextPhase(p, Event::kStart);
  EXPECT_EQ(p, expected[0]);
  for (int i = 1; i < 6; ++i) {
    p = *NextPhase(p, Event::kPhaseDone);
    EXPECT_EQ(p, expected[i]) << i;
  }
  EXPECT_TRUE(StopsStage(p));
  EXPECT_EQ(*NextPhase(p, Event::kReset), Phase::kIdle);
}

TEST(Mission, SkipAutofocus) {
  EXPECT_EQ(*NextPhase(Phase::kBringUp, Event::kPhaseDone, true), Phase::kTeach);
}

TEST(Mission, AbortAndFaultFromEveryActivePhaseStopTheStage) {
  for (Phase p : {Phase::kBringUp, Phase::kAutofocus, Phase::kTeach, Phase::kMoveToStart, Phase::kPosition}) {
    auto a = NextPhase(p, Event::kAbort);
    ASSERT_TRUE(a.ok()) << ToString(p);
    EXPECT_EQ(*a, Phase::kAborted);
    EXPECT_TRUE(StopsStage(*a));
    auto f = NextPhase(p, Event::kFault);
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(*f, Phase::kFault);
    EXPECT_TRUE(StopsStage(*f));
  }
}

TEST(Mission, RefusalsNameEventAndPhase) {
  auto r = NextPhase(Phase::kPosition, Event::kStart);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "event start is not allowed in phase position");
  EXPECT_FALSE(NextPhase(Phase::kIdle, Event::kAbort).ok());
  EXPECT_FALSE(NextPhase(Phase::kDone, Event::kAbort).ok());
  EXPECT_FALSE(NextPhase(Phase::kIdle, Event::kPhaseDone).ok());
  EXPECT_FALSE(NextPhase(Phase::kPosition, Event::kReset).ok());
}

}  // namespace
}  // namespace semvs::supervisor
