#include <gtest/gtest.h>

#include "semvs/common/lifecycle.h"

namespace semvs {
namespace {

using S = LifecycleState;
using T = Transition;

TEST(Lifecycle, AllowedTransitions) {
  EXPECT_EQ(*Next(S::kUnconfigured, T::kConfigure), S::kInactive);
  EXPECT_EQ(*Next(S::kInactive, T::kActivate), S::kActive);
  EXPECT_EQ(*Next(S::kActive, T::kDeactivate), S::kInactive);
  for (S s : {S::kUnconfigured, S::kInactive, S::kActive}) EXPECT_EQ(*Next(s, T::kShutdown), S::kFinalized);
}

TEST(Lifecycle, RefusedTransitionsNameTheStates) {
  auto r = Next(S::kUnconfigured, T::kActivate);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "cannot activate from state unconfigured");
  EXPECT_FALSE(Next(S::kActive, T::kConfigure).ok());
  EXPECT_FALSE(Next(S::kInactive, T::kDeactivate).ok());
  EXPECT_FALSE(Next(S::kFinalized, T::kShutdown).ok());
}

TEST(Lifecycle, FailedActionLeavesStateUnchanged) {
  Lifecycle lc;
  EXPECT_FALSE(lc.Apply(T::kConfigure, [] { return Failed("bad option"); }).ok());
  EXPECT_EQ(lc.state(), S::kUnconfigured);
  EXPECT_TRUE(lc.Apply(T::kConfigure, [] { return Status::Ok(); }).ok());
  EXPECT_EQ(lc.state(), S::kInactive);
  EXPECT_FALSE(lc.Apply(T::kDeactivate, [] { return Status::Ok(); }).ok());
  EXPECT_EQ(lc.state(), S::kInactive);
}

}  // namespace
}  // namespace semvs
