#include "semvs/autofocus/focus_measures.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "synthetic_column.h"

namespace semvs::autofocus {
namespace {

cv::Mat Blurred(const cv::Mat& sharp, double sigma) {
  cv::Mat out;
  const int half = static_cast<int>(std::ceil(4 * sigma));
  cv::GaussianBlur(sharp, out, cv::Size(2 * half + 1, 2 * half + 1), sigma, sigma, cv::BORDER_REFLECT);
  cv::Mat u16;
  out.convertTo(u16, CV_16U, 256.0);  // 16-bit keeps quantisation out of the derivative check
  return u16;
}

// ∂G/∂σ = −2σ Σ(ΔI)² (eq. 4.26–4.30 via the heat equation) against central
// finite differences of G over the blur of noise-free images. With the
// pre-filter off, σ is the total blur of the frame. Below σ ≈ 2 px the
// discrete operators (central differences, 5-point Laplacian) depart from the
// continuous identity (9% at σ = 1.5 px), which is why autofocus pre-filters.
TEST(FocusMeasures, GradientJacobianMatchesFiniteDifferences) {
  testing::SyntheticColumn col;
  col.Build();
  MeasureOptions mo;
  mo.prefilter_sigma_px = 0;
  const FocusMeter meter = FocusMeter::Create(mo).value();
  for (double sigma : {2.0, 3.0, 6.0}) {
    const double h = 0.02;
    const auto g = [&](double s) { return meter.Measure(Blurred(col.sharp, s), {})->g_per_px; };
    const double fd = (g(sigma + h) - g(sigma - h)) / (2 * h);
    const FocusMeasures m = meter.Measure(Blurred(col.sharp, sigma), {}).value();
    const double analytic = -2.0 * sigma * m.laplacian_per_px;
    EXPECT_NEAR(analytic / fd, 1.0, 0.06) << "sigma " << sigma << " fd " << fd;
  }
}

// σ̂ = sqrt(G/L) tracks the true blur on an edge-dominated sample.
TEST(FocusMeasures, BlurEstimateTracksTrueBlur) {
  testing::SyntheticColumn col;
  col.Build();
  MeasureOptions mo;
  mo.prefilter_sigma_px = 0;
  const FocusMeter meter = FocusMeter::Create(mo).value();
  double prev = 0;
  for (double sigma : {2.0, 4.0, 8.0}) {
    const double est = meter.Measure(Blurred(col.sharp, sigma), {})->sigma_px;
    EXPECT_GT(est, prev);
    EXPECT_NEAR(est / sigma, 1.0, 0.35) << "sigma " << sigma;
    prev = est;
  }
}

TEST(FocusMeasures, NoiseIsEstimatedAndRemovedFromTheSignal) {
  cv::Mat flat(128, 128, CV_32F, cv::Scalar(120));
  cv::Mat noise(128, 128, CV_32F);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 6.0);
  cv::Mat img;
  cv::Mat(flat + noise).convertTo(img, CV_8U);
  const FocusMeter meter = FocusMeter::Create({}).value();
  const FocusMeasures m = meter.Measure(img, {}).value();
  EXPECT_NEAR(m.noise_std, 6.0, 0.6);
  EXPECT_GT(m.g_per_px, 1.0);                    // noise alone has gradient energy
  EXPECT_LT(m.g_signal_per_px, 0.15 * m.g_per_px);  // ... which the correction removes
  EXPECT_LT(m.texture_std, 1.5);
}

TEST(FocusMeasures, SaturationFractionCountsBothEnds) {
  cv::Mat img(64, 64, CV_8U, cv::Scalar(255));
  img(cv::Rect(0, 0, 64, 16)).setTo(0);
  img(cv::Rect(0, 16, 64, 16)).setTo(100);
  const FocusMeasures m = FocusMeter::Create({}).value().Measure(img, {}).value();
  EXPECT_NEAR(m.saturated_fraction, 0.75, 1e-9);
}

TEST(FocusMeasures, BadInputIsAnErrorNotACrash) {
  const FocusMeter meter = FocusMeter::Create({}).value();
  EXPECT_FALSE(meter.Measure(cv::Mat(), {}).ok());
  EXPECT_FALSE(meter.Measure(cv::Mat(32, 32, CV_8UC3), {}).ok());
  EXPECT_FALSE(meter.Measure(cv::Mat(32, 32, CV_8U), cv::Rect(20, 20, 20, 20)).ok());
  EXPECT_FALSE(meter.Measure(cv::Mat(32, 32, CV_8U), cv::Rect(0, 0, 4, 4)).ok());
  MeasureOptions bad;
  bad.prefilter_sigma_px = -1;
  EXPECT_FALSE(FocusMeter::Create(bad).ok());
}

}  // namespace
}  // namespace semvs::autofocus
