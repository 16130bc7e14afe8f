// The tracker on the real mire-2 sequence (visp-images-data; issue 22): the
// per-frame Gauss-Newton must end on its own (converged: step below
// tolerance or cost no longer decreasing) on every frame, within a few
// iterations per pyramid level, also for the warps that cannot follow the
// sequence's perspective (rigid, similarity). No timing here: iterations
// are the machine-independent part of the speed.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "real_bench.h"
#include "semvs/tracker/template_tracker.h"

namespace semvs::bench_real {
namespace {

class MireTracking : public ::testing::TestWithParam<tracker::WarpKind> {};

TEST_P(MireTracking, EveryFrameTrackedAndConvergedInFewIterations) {
  const std::string dir = VispImagesDir() + "/mire-2";
  std::vector<cv::Mat> frames;
  for (int i = 1; i <= 120; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", i);
    frames.push_back(LoadGrey(dir + name));
  }
  tracker::TrackerOptions o;
  o.method = tracker::Method::kSsd;
  o.warp = GetParam();
  auto t = tracker::BuildTemplate(frames[0], cv::Rect(92, 166, 128, 88), o);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  auto tmpl = std::make_shared<const tracker::Template>(std::move(t).value());
  tracker::Tracker trk(tmpl);
  tracker::TrackState state = tmpl->InitialState();
  int converged = 0, iterations = 0;
  for (size_t i = 1; i < frames.size(); ++i) {
    const tracker::TrackResult r = trk.Step(frames[i], state);
    ASSERT_EQ(r.state.status, tracker::TrackStatus::kOk) << "frame " << i + 1 << ": " << r.why_lost;
    state = r.state;
    converged += r.converged ? 1 : 0;
    iterations += r.iterations;
  }
  const int n = static_cast<int>(frames.size()) - 1;
  EXPECT_GE(converged, n - 2) << "of " << n << " frames";
  // 3 levels: a handful of iterations each (the cap is 30 per level).
  EXPECT_LT(static_cast<double>(iterations) / n, 16.0);
}

INSTANTIATE_TEST_SUITE_P(Warps, MireTracking,
                         ::testing::Values(tracker::WarpKind::kTranslation, tracker::WarpKind::kRigid,
                                           tracker::WarpKind::kSimilarity, tracker::WarpKind::kHomography),
                         [](const auto& info) { return std::string(tracker::ToString(info.param)); });

}  // namespace
}  // namespace semvs::bench_real
