#include "semvs/tracker/template_tracker.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include <opencv2/imgproc.hpp>

namespace semvs::tracker {
namespace {

// Smooth seeded random texture in 0..255 (a stand-in for an SEM sample).
cv::Mat Texture(int w, int h, uint64_t seed, double feature_px = 2.0) {
  cv::Mat noise(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), feature_px);
  cv::Mat out;
  cv::normalize(noise, out, 20, 235, cv::NORM_MINMAX);
  out.convertTo(out, CV_8U);
  return out;
}

// A continuous seeded texture (sum of Gaussian blobs) rendered exactly at any
// warp: frame(p) = f(initial o truth^-1 (p)) in reference coordinates, so the
// truth is exact (no resampling of a resampled image).
struct BlobTexture {
  struct Blob {
    double x, y, s, a;
  };
  std::vector<Blob> blobs;
  BlobTexture(int w, int h, uint64_t seed, int count = 400) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(-20, w + 20), uy(-20, h + 20), us(2.5, 6), ua(-60, 60);
    for (int i = 0; i < count; ++i) blobs.push_back({ux(rng), uy(rng), us(rng), ua(rng)});
  }
  double At(double x, double y) const {
    double v = 128;
    for (const Blob& b : blobs) {
      const double d2 = (x - b.x) * (x - b.x) + (y - b.y) * (y - b.y);
      if (d2 < 25 * b.s * b.s) v += b.a * std::exp(-d2 / (2 * b.s * b.s));
    }
    return v;
  }
  cv::Mat Render(int w, int h, const Eigen::Matrix3d& frame_T_ref) const {
    const Eigen::Matrix3d inv = frame_T_ref.inverse();
    cv::Mat out(h, w, CV_32F);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        const Eigen::Vector2d q = (inv * Eigen::Vector3d(c, r, 1)).hnormalized();
        out.at<float>(r, c) = static_cast<float>(At(q.x(), q.y()));
      }
    return out;
  }
};

// The reference seen after the template moved by `truth` (template coords ->
// image): I(truth(x)) = R(initial(x)).
cv::Mat Moved(const BlobTexture& tex, const Warp& initial, const Warp& truth, int w, int h) {
  return tex.Render(w, h, truth.Matrix() * initial.Matrix().inverse());
}

double CornerError(const Warp& a, const Warp& b, int w, int h) {
  double e = 0;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(-w / 2.0, -h / 2.0), Eigen::Vector2d(w / 2.0, -h / 2.0),
                                  Eigen::Vector2d(w / 2.0, h / 2.0), Eigen::Vector2d(-w / 2.0, h / 2.0)})
    e = std::max(e, (a.Apply(c) - b.Apply(c)).norm());
  return e;
}

Warp Truth(WarpKind kind, const Warp& initial) {
  // A moderate motion: 6.3 px, -4.1 px, 2 degrees, 2 % scale, small shear/perspective.
  const double th = 2.0 * 3.14159265358979 / 180;
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  switch (kind) {
    case WarpKind::kTranslation: break;
    case WarpKind::kRigid: D.topLeftCorner<2, 2>() << std::cos(th), -std::sin(th), std::sin(th), std::cos(th); break;
    case WarpKind::kSimilarity: D.topLeftCorner<2, 2>() << 1.02 * std::cos(th), -1.02 * std::sin(th), 1.02 * std::sin(th), 1.02 * std::cos(th); break;
    case WarpKind::kAffine: D.topLeftCorner<2, 2>() << 1.02, 0.015, -0.01, 0.985; break;
    case WarpKind::kHomography: D << 1.02, 0.015, 0, -0.01, 0.985, 0, 2e-5, -1e-5, 1; break;
  }
  D(0, 2) = 6.3;
  D(1, 2) = -4.1;
  return Warp::FromMatrix(kind, initial.Matrix() * D);
}

struct Case {
  Method method;
  WarpKind warp;
};

class RecoveryTest : public ::testing::TestWithParam<Case> {};

// Exact recovery of a known synthetic warp (noise-free): corner error << 0.05 px.
TEST_P(RecoveryTest, RecoversKnownWarp) {
  const Case c = GetParam();
  const BlobTexture tex(256, 256, 3);
  const cv::Mat ref = tex.Render(256, 256, Eigen::Matrix3d::Identity());
  TrackerOptions opt;
  opt.method = c.method;
  opt.warp = c.warp;
  const cv::Rect roi(64, 64, 128, 128);
  auto tmpl = BuildTemplate(ref, roi, opt);
  ASSERT_TRUE(tmpl.ok()) << tmpl.status().ToString();
  auto shared = std::make_shared<const Template>(std::move(tmpl).value());
  Tracker tracker(shared);
  const TrackState s0 = shared->InitialState();
  const Warp truth = Truth(c.warp, s0.warp);
  cv::Mat frame = Moved(tex, s0.warp, truth, 256, 256);
  if (c.method == Method::kZncc) frame.convertTo(frame, CV_32F, 0.7, 30);  // gain/offset change
  const TrackResult r = tracker.Step(frame, s0);
  EXPECT_EQ(r.state.status, TrackStatus::kOk) << r.why_lost;
  EXPECT_LT(CornerError(r.state.warp, truth, 128, 128), 0.02)
      << ToString(c.method) << "/" << ToString(c.warp) << " u=" << r.state.warp.params().transpose()
      << " truth=" << truth.params().transpose() << " it=" << r.iterations << " conv=" << r.converged;
  EXPECT_GT(r.quality, 0.99);
  EXPECT_NEAR(r.visible_fraction, 1.0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(
    Methods, RecoveryTest,
    ::testing::Values(Case{Method::kSsd, WarpKind::kTranslation}, Case{Method::kSsd, WarpKind::kRigid},
                      Case{Method::kSsd, WarpKind::kSimilarity}, Case{Method::kSsd, WarpKind::kAffine},
                      Case{Method::kSsd, WarpKind::kHomography}, Case{Method::kZncc, WarpKind::kRigid},
                      Case{Method::kZncc, WarpKind::kHomography},
                      Case{Method::kDefocus, WarpKind::kRigid}),
    [](const auto& info) {
      return std::string(ToString(info.param.method)) + "_" + ToString(info.param.warp);
    });

// The defocus-aware tracker recovers a known blur and the warp together.
TEST(DefocusTest, RecoversKnownSigma) {
  const BlobTexture tex(256, 256, 5);
  const cv::Mat ref = tex.Render(256, 256, Eigen::Matrix3d::Identity());
  TrackerOptions opt;
  opt.method = Method::kDefocus;
  opt.warp = WarpKind::kRigid;
  auto shared = std::make_shared<const Template>(BuildTemplate(ref, {64, 64, 128, 128}, opt).value());
  const TrackState s0 = shared->InitialState();
  const Warp truth = Truth(WarpKind::kRigid, s0.warp);
  for (double sigma_true : {0.8, 2.0, 3.3}) {
    Tracker tracker(shared);
    cv::Mat moved = Moved(tex, s0.warp, truth, 256, 256), blurred;
    cv::GaussianBlur(moved, blurred, cv::Size(0, 0), sigma_true);
    const TrackResult r = tracker.Step(blurred, s0);
    EXPECT_EQ(r.state.status, TrackStatus::kOk) << r.why_lost;
    EXPECT_NEAR(r.sigma_px, sigma_true, 0.05) << "sigma_true " << sigma_true;
    EXPECT_LT(CornerError(r.state.warp, truth, 128, 128), 0.1);
  }
}

// The thesis's alternation (sigma from G, eq. 7.12/7.18) also finds sigma without noise.
TEST(DefocusTest, GradientMatchingRecoversSigmaNoiseFree) {
  const cv::Mat ref = Texture(256, 256, 5, 2.5);
  TrackerOptions opt;
  opt.method = Method::kDefocus;
  opt.sigma_update = SigmaUpdate::kGradientMatching;
  auto shared = std::make_shared<const Template>(BuildTemplate(ref, {64, 64, 128, 128}, opt).value());
  Tracker tracker(shared);
  const TrackState s0 = shared->InitialState();
  cv::Mat f, blurred;
  ref.convertTo(f, CV_32F);
  cv::GaussianBlur(f, blurred, cv::Size(0, 0), 2.0);
  const TrackResult r = tracker.Step(blurred, s0);
  EXPECT_EQ(r.state.status, TrackStatus::kOk) << r.why_lost;
  EXPECT_NEAR(r.sigma_px, 2.0, 0.15);
}

// Loss is detected when the template leaves the frame and the track is
// re-acquired by the ZNCC search once it is back.
TEST(LossTest, LostWhenLeavingFrameReacquiredWhenBack) {
  const cv::Mat canvas = Texture(1600, 384, 9, 1.5);
  TrackerOptions opt;
  opt.method = Method::kSsd;
  opt.warp = WarpKind::kRigid;
  const int W = 384;
  auto frame_at = [&](int x0) { return canvas(cv::Rect(x0, 0, W, 384)).clone(); };
  // Template: 96x96 in the frame whose window starts at x = 600.
  const cv::Rect roi(144, 144, 96, 96);
  auto shared = std::make_shared<const Template>(BuildTemplate(frame_at(600), roi, opt).value());
  Tracker tracker(shared);
  TrackState s = shared->InitialState();
  std::vector<int> window;
  for (int x0 = 600; x0 <= 900; x0 += 12) window.push_back(x0);     // template exits left
  for (int x0 = 900; x0 >= 600; x0 -= 12) window.push_back(x0);     // and comes back
  int first_lost = -1, reacquired_at = -1;
  for (size_t k = 0; k < window.size(); ++k) {
    const TrackResult r = tracker.Step(frame_at(window[k]), s);
    s = r.state;
    const double centre_x = 144 + 47.5 - (window[k] - 600);   // truth, template centre
    if (s.status == TrackStatus::kOk) {
      EXPECT_NEAR(s.warp.translation().x(), centre_x, 0.1) << "frame " << k;
      EXPECT_NEAR(s.warp.translation().y(), 191.5, 0.1) << "frame " << k;
    }
    if (s.status == TrackStatus::kLost && first_lost < 0) {
      first_lost = static_cast<int>(k);
      // The template is partly out of the frame when loss is declared.
      EXPECT_LT(centre_x - 47.5, 0.0) << r.why_lost;
    }
    if (r.reacquired && reacquired_at < 0) reacquired_at = static_cast<int>(k);
  }
  ASSERT_GE(first_lost, 0) << "loss never detected";
  ASSERT_GT(reacquired_at, first_lost) << "never re-acquired";
  EXPECT_EQ(s.status, TrackStatus::kOk);
  // Re-acquired only once the whole template is back inside the frame.
  const double back_x = 144 + 47.5 - (window[reacquired_at] - 600);
  EXPECT_GE(back_x - 47.5, 0.0);
}

TEST(BadInputTest, RefusesFlatTemplateAndBadRoi) {
  const cv::Mat flat(128, 128, CV_8U, cv::Scalar(100));
  TrackerOptions opt;
  EXPECT_FALSE(BuildTemplate(flat, {32, 32, 64, 64}, opt).ok());
  const cv::Mat tex = Texture(128, 128, 1);
  EXPECT_FALSE(BuildTemplate(tex, {100, 100, 64, 64}, opt).ok());   // outside
  EXPECT_FALSE(BuildTemplate(tex, {10, 10, 8, 8}, opt).ok());       // too small
  EXPECT_FALSE(BuildTemplate(cv::Mat(), {0, 0, 16, 16}, opt).ok()); // empty
  TrackerOptions bad;
  bad.sigma_step_px = 0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_FALSE(BuildTemplate(tex, {32, 32, 64, 64}, bad).ok());
  auto shared = std::make_shared<const Template>(BuildTemplate(tex, {32, 32, 64, 64}, opt).value());
  Tracker tracker(shared);
  EXPECT_THROW(tracker.Step(cv::Mat(), shared->InitialState()), InputError);
  EXPECT_THROW(tracker.Step(cv::Mat(64, 64, CV_8UC3), shared->InitialState()), InputError);
}

TEST(ZeroMotionTest, IdentityFrameGivesIdentityWarp) {
  const cv::Mat ref = Texture(200, 200, 4);
  TrackerOptions opt;
  opt.warp = WarpKind::kHomography;
  auto shared = std::make_shared<const Template>(BuildTemplate(ref, {50, 50, 100, 100}, opt).value());
  Tracker tracker(shared);
  const TrackResult r = tracker.Step(ref, shared->InitialState());
  EXPECT_LT(CornerError(r.state.warp, shared->InitialState().warp, 100, 100), 1e-4);
  EXPECT_GT(r.quality, 0.9999);
}

}  // namespace
}  // namespace semvs::tracker

namespace semvs::tracker {
namespace {

// A motion the warp cannot represent (perspective and scale under a rigid
// warp), in noise: Gauss-Newton has no exact solution to converge to. Each level must
// end on its own (cost no longer decreasing) well before the iteration cap,
// and keep its lowest-cost estimate: restarting from the result finds no
// better fit.
TEST(ConvergenceTest, ModelMisfitEndsEarlyAtTheLowestCost) {
  const BlobTexture tex(256, 256, 5);
  const cv::Mat ref = tex.Render(256, 256, Eigen::Matrix3d::Identity());
  TrackerOptions opt;
  opt.method = Method::kSsd;
  opt.warp = WarpKind::kRigid;
  opt.predict_motion = false;
  auto tmpl = BuildTemplate(ref, cv::Rect(64, 64, 128, 128), opt);
  ASSERT_TRUE(tmpl.ok()) << tmpl.status().ToString();
  auto shared = std::make_shared<const Template>(std::move(tmpl).value());
  Tracker tracker(shared);
  const TrackState s0 = shared->InitialState();
  Eigen::Matrix3d D;
  D << 1.03, -0.03, 4.0, 0.03, 1.03, -3.0, 2e-4, -1.5e-4, 1;
  const Eigen::Matrix3d truth = s0.warp.Matrix() * D;
  cv::Mat frame = tex.Render(256, 256, truth * s0.warp.Matrix().inverse());
  cv::Mat noise(frame.size(), CV_32F);
  cv::RNG(7).fill(noise, cv::RNG::NORMAL, 0, 4.0);  // sensor noise: no step is ever exactly 0
  frame += noise;
  const TrackResult r = tracker.Step(frame, s0);
  ASSERT_EQ(r.state.status, TrackStatus::kOk) << r.why_lost;
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.iterations, opt.pyramid_levels * opt.max_iterations / 2) << "iterations " << r.iterations;
  const TrackResult again = tracker.Step(frame, r.state);
  EXPECT_LE(again.quality, r.quality + 1e-3) << "restart found a better fit";
  EXPECT_LT(CornerError(again.state.warp, r.state.warp, 128, 128), 0.5);
}

}  // namespace
}  // namespace semvs::tracker
