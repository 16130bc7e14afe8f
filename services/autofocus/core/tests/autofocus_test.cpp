#include "semvs/autofocus/autofocus.h"

#include <cstdio>
#include <gtest/gtest.h>

#include <cmath>

#include "synthetic_column.h"

namespace semvs::autofocus {
namespace {

using testing::SyntheticColumn;

Options BaseOptions(Method method) {
  Options o;
  o.method = method;
  o.wd_min_mm = 9.0;
  o.wd_max_mm = 11.0;
  o.depth_of_field_um = 40.0;
  return o;
}

// Drives the state machine against the synthetic column; cancels once
// `cancel_after` images were taken (if >= 0).
State RunAf(const Autofocus& af, SyntheticColumn& col, int cancel_after = -1) {
  StepOutput out = af.Start(col.command_mm);
  uint64_t seed = 1;
  while (out.command.kind == Command::kAcquire) {
    for (double wd : out.command.wd_mm) col.Set(wd);
    if (cancel_after >= 0 && out.state.images >= cancel_after) {
      out = af.Cancel(out.state);
      break;
    }
    out = af.Step(col.Grab(seed++), out.state);
    if (out.state.images > 200) ADD_FAILURE() << "runaway";
    if (out.state.images > 200) break;
  }
  for (double wd : out.command.wd_mm) col.Set(wd);
  return out.state;
}

SyntheticColumn ColumnAt(double start_mm) {
  SyntheticColumn col;
  col.Build();
  col.command_mm = col.effective_mm = start_mm;
  return col;
}

double ErrorDof(const SyntheticColumn& col) {
  return std::abs(col.effective_mm - col.focus_mm) * 1e3 / col.dof_um;
}

// Starts below focus (−2.5 D), above (+3 D), and far out on both sides (±20 D).
std::string StartName(const ::testing::TestParamInfo<double>& info) {
  static const char* kNames[] = {"Below", "Above", "FarBelow", "FarAbove", "InFocus"};
  return kNames[info.index];
}

class ClosedLoopConverges : public ::testing::TestWithParam<double> {};

TEST_P(ClosedLoopConverges, WithinAQuarterDofInAtMost15Images) {
  const Autofocus af = Autofocus::Create(BaseOptions(Method::kClosedLoop)).value();
  SyntheticColumn col = ColumnAt(GetParam());
  const State s = RunAf(af, col);
  EXPECT_EQ(s.outcome, Outcome::kConverged) << s.message;
  EXPECT_LT(ErrorDof(col), 0.25) << "final " << col.effective_mm << " message " << s.message;
  EXPECT_LE(s.images, 15);
  EXPECT_GT(s.confidence, 0.5);
  EXPECT_NEAR(s.result_wd_mm, col.effective_mm, 1e-9);  // no hysteresis here: the model is exact
}

INSTANTIATE_TEST_SUITE_P(Starts, ClosedLoopConverges,
                         ::testing::Values(9.9, 10.12, 9.2, 10.8, 10.0),
                         StartName);

std::string MethodName(const ::testing::TestParamInfo<Method>& info) {
  std::string n(ToString(info.param));
  return n == "closed-loop" ? "ClosedLoop" : n;
}

class BaselineConverges : public ::testing::TestWithParam<Method> {};

TEST_P(BaselineConverges, FindsFocusFromFarBelow) {
  const Autofocus af = Autofocus::Create(BaseOptions(GetParam())).value();
  SyntheticColumn col = ColumnAt(9.3);
  const State s = RunAf(af, col);
  EXPECT_EQ(s.outcome, Outcome::kConverged) << s.message;
  EXPECT_LT(ErrorDof(col), 0.5) << ToString(GetParam()) << " final " << col.effective_mm;
}

INSTANTIATE_TEST_SUITE_P(Methods, BaselineConverges,
                         ::testing::Values(Method::kSearch, Method::kBrent, Method::kModel),
                         MethodName);

TEST(Search, UsesThreePassesOfFocusSteps) {
  const Autofocus af = Autofocus::Create(BaseOptions(Method::kSearch)).value();
  SyntheticColumn col = ColumnAt(9.5);
  const State s = RunAf(af, col);
  // 2 mm at 10 um/step: 5 coarse frames (every 500 um), 21 medium, 11 fine, + the start frame.
  EXPECT_EQ(s.images, 1 + 5 + 21 + 11);
  EXPECT_LT(ErrorDof(col), 0.25);
}

TEST(Refusal, TexturelessSceneIsRefusedWithReasonAndColumnUnchanged) {
  for (Method m : {Method::kClosedLoop, Method::kSearch, Method::kBrent, Method::kModel}) {
    const Autofocus af = Autofocus::Create(BaseOptions(m)).value();
    SyntheticColumn col = ColumnAt(9.8);
    col.contrast = 0.0;
    col.noise_std = 6.0;
    StepOutput out = af.Start(col.command_mm);
    ASSERT_TRUE(out.command.wd_mm.empty());
    out = af.Step(col.Grab(1), out.state);
    EXPECT_EQ(out.command.kind, Command::kDone);
    EXPECT_TRUE(out.command.wd_mm.empty()) << "no WD command on refusal";
    EXPECT_EQ(out.state.outcome, Outcome::kRefused);
    EXPECT_NE(out.state.message.find("texture-less"), std::string::npos) << out.state.message;
    EXPECT_EQ(out.state.images, 1);
    EXPECT_DOUBLE_EQ(out.state.result_command_mm, 9.8);
    EXPECT_EQ(out.state.confidence, 0.0);
  }
}

TEST(Refusal, SaturatedSceneIsRefusedWithReason) {
  const Autofocus af = Autofocus::Create(BaseOptions(Method::kClosedLoop)).value();
  SyntheticColumn col = ColumnAt(10.0);
  col.offset = 200;  // most of the frame clips at 255
  StepOutput out = af.Step(col.Grab(1), af.Start(col.command_mm).state);
  EXPECT_EQ(out.state.outcome, Outcome::kRefused);
  EXPECT_NE(out.state.message.find("saturated"), std::string::npos) << out.state.message;
  EXPECT_TRUE(out.command.wd_mm.empty());
}

TEST(Cancel, MidRunLeavesTheColumnAtTheBestWdSoFar) {
  for (Method m : {Method::kClosedLoop, Method::kSearch}) {
    const Autofocus af = Autofocus::Create(BaseOptions(m)).value();
    SyntheticColumn col = ColumnAt(9.4);
    const State s = RunAf(af, col, /*cancel_after=*/4);
    EXPECT_EQ(s.outcome, Outcome::kCancelled);
    EXPECT_NE(s.message.find("cancelled"), std::string::npos);
    EXPECT_EQ(s.images, 4);
    ASSERT_GE(s.best, 0);
    for (const Sample& x : s.samples) EXPECT_LE(x.g, s.samples[s.best].g);
    EXPECT_NEAR(col.effective_mm, s.samples[s.best].wd_mm, 1e-9);
    // ... and a cancelled run does not step any further.
    const StepOutput again = af.Step(col.Grab(99), s);
    EXPECT_EQ(again.command.kind, Command::kDone);
    EXPECT_TRUE(again.command.wd_mm.empty());
  }
}

TEST(Budget, ExhaustedBudgetEndsAtBestSeenAndSaysSo) {
  Options o = BaseOptions(Method::kSearch);
  o.max_images = 8;
  const Autofocus af = Autofocus::Create(o).value();
  SyntheticColumn col = ColumnAt(9.3);
  const State s = RunAf(af, col);
  EXPECT_EQ(s.outcome, Outcome::kNotConverged);
  EXPECT_EQ(s.images, 8);
  EXPECT_NE(s.message.find("budget"), std::string::npos);
  EXPECT_NEAR(col.effective_mm, s.samples[s.best].wd_mm, 1e-9);
  EXPECT_LT(s.confidence, 0.5);
}

TEST(Range, CommandsStayWithinTheWorkingDistanceLimits) {
  Options o = BaseOptions(Method::kClosedLoop);
  o.wd_min_mm = 9.0;
  o.wd_max_mm = 9.8;  // focus (10.0) lies beyond the upper limit
  const Autofocus af = Autofocus::Create(o).value();
  SyntheticColumn col = ColumnAt(9.3);
  StepOutput out = af.Start(col.command_mm);
  uint64_t seed = 1;
  while (out.command.kind == Command::kAcquire && out.state.images < 100) {
    for (double wd : out.command.wd_mm) {
      EXPECT_GE(wd, 9.0);
      EXPECT_LE(wd, 9.8);
      col.Set(wd);
    }
    out = af.Step(col.Grab(seed++), out.state);
  }
  EXPECT_EQ(out.state.outcome, Outcome::kNotConverged) << out.state.message;
  EXPECT_LE(out.state.images, 20);
}

TEST(Hysteresis, CompensatedRunsLandOnFocusUncompensatedSearchDoesNot) {
  const double h_um = 15.0;
  // Closed loop and search with the lens play known to the core.
  for (Method m : {Method::kClosedLoop, Method::kSearch}) {
    Options o = BaseOptions(m);
    o.hysteresis_um = 2 * h_um;  // full width; the synthetic play has half-width h_um
    const Autofocus af = Autofocus::Create(o).value();
    SyntheticColumn col = ColumnAt(9.5);
    col.hysteresis_um = h_um;
    const State s = RunAf(af, col);
    EXPECT_LT(ErrorDof(col), 0.25) << ToString(m) << " " << s.message;
  }
  // The thesis's search without a hysteresis model: the final reversal lands 2h off.
  Options o = BaseOptions(Method::kSearch);
  const Autofocus af = Autofocus::Create(o).value();
  SyntheticColumn col = ColumnAt(9.5);
  col.hysteresis_um = h_um;
  RunAf(af, col);
  EXPECT_GT(std::abs(col.effective_mm - col.focus_mm) * 1e3, 1.2 * h_um);
}

// A lens play the core does not know (hysteresis_um = 0, as when the learned
// one is below its own 1-σ): the closed loop approaches the polish frames and
// the final WD from the best frame's side with a pre-move of 0.1 DoF, so the
// play offsets the final bracket and the final WD alike and cancels; without
// the pre-move (approach_premove_dof = 0) it does not, on the same runs.
TEST(Hysteresis, UnknownPlayCancelsInTheClosedLoopWithThePremove) {
  const double h_um = 3.0;  // half-width: 0.075 D, below the 0.1 D pre-move
  double err_with = 0, err_without = 0;
  for (double start : {9.9, 10.1, 9.7, 10.3}) {
    for (double premove : {0.1, 0.0}) {
      Options o = BaseOptions(Method::kClosedLoop);
      o.closed_loop.approach_premove_dof = premove;
      const Autofocus af = Autofocus::Create(o).value();
      SyntheticColumn col = ColumnAt(start);
      col.hysteresis_um = h_um;
      const State s = RunAf(af, col);
      EXPECT_EQ(s.outcome, Outcome::kConverged) << s.message;
      EXPECT_LE(s.images, 15);
      (premove > 0 ? err_with : err_without) += std::abs(col.effective_mm - col.focus_mm) * 1e3 / 4;
    }
  }
  std::printf("unknown play of +-%.1f um: mean error %.2f um with the pre-move, %.2f um without\n", h_um, err_with,
              err_without);
  EXPECT_LT(err_with, h_um);  // within the half-width (the rest is the noise-limited vertex)
  EXPECT_LT(err_with, err_without);
}

TEST(Options, InvalidOptionsAreRefusedWithAReason) {
  Options o = BaseOptions(Method::kClosedLoop);
  o.depth_of_field_um = 0;
  auto r = Autofocus::Create(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("depth_of_field_um"), std::string::npos);
  o = BaseOptions(Method::kClosedLoop);
  o.wd_max_mm = o.wd_min_mm;
  EXPECT_FALSE(Autofocus::Create(o).ok());
  o = BaseOptions(Method::kClosedLoop);
  o.closed_loop.gamma = 2.0;
  EXPECT_FALSE(Autofocus::Create(o).ok());
  EXPECT_FALSE(ParseMethod("newton").ok());
  EXPECT_EQ(ParseMethod("brent").value(), Method::kBrent);
  EXPECT_FALSE(MakeSharpness("nonsense").ok());
}

TEST(Frames, BadFrameEndsTheRunWithAnErrorAtBestWd) {
  const Autofocus af = Autofocus::Create(BaseOptions(Method::kClosedLoop)).value();
  SyntheticColumn col = ColumnAt(9.9);
  StepOutput out = af.Step(col.Grab(1), af.Start(col.command_mm).state);
  ASSERT_EQ(out.command.kind, Command::kAcquire);
  Frame bad;  // empty image
  out = af.Step(bad, out.state);
  EXPECT_EQ(out.state.outcome, Outcome::kFailed);
  EXPECT_NE(out.state.message.find("bad frame"), std::string::npos);
  EXPECT_NEAR(out.state.result_wd_mm, 9.9, 1e-12);
}

}  // namespace
}  // namespace semvs::autofocus

namespace semvs::autofocus {
namespace {

TEST(Sharpness, EveryAdvertisedFunctionEvaluatesOnAFrame) {
  testing::SyntheticColumn col;
  col.Build();
  col.effective_mm = col.focus_mm;
  const Frame sharp = col.Grab(1);
  col.effective_mm = col.focus_mm + 0.2;  // 5 DoF out
  const Frame blurred = col.Grab(2);
  const std::vector<std::string> names = SharpnessNames();
  ASSERT_FALSE(names.empty());
  EXPECT_EQ(names.front(), "gradient");
  for (const std::string& n : names) {
    auto fn = MakeSharpness(n);
    ASSERT_TRUE(fn.ok()) << n << ": " << fn.status().message();
    auto a = (*fn)(sharp.image, {});
    auto b = (*fn)(blurred.image, {});
    ASSERT_TRUE(a.ok() && b.ok()) << n;
    EXPECT_TRUE(std::isfinite(a.value()) && std::isfinite(b.value())) << n;
    if (n == "gradient") EXPECT_GT(a.value(), 3 * b.value());
  }
}

}  // namespace
}  // namespace semvs::autofocus
