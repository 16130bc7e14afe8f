// BorderTaper / PaddedSpectrum (semvs/common/padded_spectrum.h), shared by the
// servo's coarse alignment and the hand-eye registration. The servo used a
// plain 2× padding before: at the sizes it runs at (its images are resized to
// ≤ 256 px, the rotation search to ≤ 128 px, so 2·n is 2^a·3^b·5^c) the shared
// helper's padding is exactly 2·n and the spectra are the same, hence the
// coarse estimates are unchanged; elsewhere the correlation peak is the same.
#include <gtest/gtest.h>

#include <cmath>

#include "semvs/common/padded_spectrum.h"

namespace semvs {
namespace {

cv::Mat Texture(cv::Size size, uint64_t seed) {
  cv::Mat t(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(t, cv::RNG::UNIFORM, 0.0, 255.0);
  return t;
}

// The servo's former padding: zeros to exactly twice the size.
cv::Mat PlainDoubleSpectrum(const cv::Mat& img, const cv::Mat& taper) {
  cv::Mat padded = cv::Mat::zeros(2 * img.rows, 2 * img.cols, CV_32F);
  cv::Mat x = (img - cv::mean(img)[0]).mul(taper);
  x.copyTo(padded(cv::Rect(0, 0, img.cols, img.rows)));
  cv::Mat spec;
  cv::dft(padded, spec, cv::DFT_COMPLEX_OUTPUT);
  return spec;
}

// Location of the whitened cross-correlation peak of two spectra.
cv::Point PeakOf(const cv::Mat& a, const cv::Mat& b) {
  const cv::Mat surface = PhaseCorrelationSurface(a, b);
  cv::Point at;
  cv::minMaxLoc(surface, nullptr, nullptr, nullptr, &at);
  return {SignedShift(at.x, surface.cols), SignedShift(at.y, surface.rows)};
}

TEST(PaddedSpectrum, BorderTaperIsOneInsideAndARaisedCosineAtTheEdge) {
  const cv::Mat t = BorderTaper(cv::Size(40, 30), 5);
  EXPECT_FLOAT_EQ(t.at<float>(15, 20), 1.0f);
  EXPECT_FLOAT_EQ(t.at<float>(15, 5), 1.0f);
  EXPECT_NEAR(t.at<float>(15, 0), 0.5 - 0.5 * std::cos(M_PI * 0.5 / 5), 1e-6);
  EXPECT_LT(t.at<float>(0, 0), t.at<float>(15, 0));
  for (int x = 0; x < 40; ++x) EXPECT_FLOAT_EQ(t.at<float>(10, x), t.at<float>(10, 39 - x)) << x;
}

TEST(PaddedSpectrum, EqualsThePlainDoublePaddingAtTheServosSizes) {
  for (cv::Size s : {cv::Size(256, 256), cv::Size(128, 128), cv::Size(256, 192), cv::Size(128, 96)}) {
    const cv::Mat img = Texture(s, 7);
    const cv::Mat taper = BorderTaper(s, std::max(2, s.width / 32));
    const cv::Mat a = PaddedSpectrum(img, taper), b = PlainDoubleSpectrum(img, taper);
    ASSERT_EQ(a.size(), b.size()) << s;
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << s;
  }
}

TEST(PaddedSpectrum, AtLeastDoubleAndTheSamePeakWhereThePaddingDiffers) {
  const cv::Size s(97, 83);  // 194 × 166 are not optimal DFT sizes
  const cv::Mat big = Texture(cv::Size(140, 130), 3);
  const cv::Mat ref = big(cv::Rect(10, 20, s.width, s.height)).clone();
  const cv::Mat mov = big(cv::Rect(17, 15, s.width, s.height)).clone();  // ref shifted by (-7, +5)
  const cv::Mat taper = BorderTaper(s, 4);
  const cv::Mat a_ref = PaddedSpectrum(ref, taper), a_mov = PaddedSpectrum(mov, taper);
  EXPECT_GE(a_ref.cols, 2 * s.width);
  EXPECT_GE(a_ref.rows, 2 * s.height);
  EXPECT_EQ(a_ref.cols, cv::getOptimalDFTSize(a_ref.cols));
  const cv::Point optimal = PeakOf(a_mov, a_ref);
  const cv::Point plain = PeakOf(PlainDoubleSpectrum(mov, taper), PlainDoubleSpectrum(ref, taper));
  EXPECT_EQ(optimal, plain);
  EXPECT_EQ(optimal, cv::Point(-7, 5));
}

}  // namespace
}  // namespace semvs
