#include "semvs/common/padded_spectrum.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace semvs {

cv::Mat BorderTaper(cv::Size size, int edge) {
  CV_Assert(edge >= 1 && size.width > 0 && size.height > 0);
  auto ramp = [edge](int i, int n) {
    const int d = std::min(i, n - 1 - i);
    return d >= edge ? 1.0f : static_cast<float>(0.5 - 0.5 * std::cos(M_PI * (d + 0.5) / edge));
  };
  cv::Mat t(size, CV_32F);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) t.at<float>(y, x) = ramp(x, size.width) * ramp(y, size.height);
  return t;
}

cv::Mat PaddedSpectrum(const cv::Mat& img, const cv::Mat& taper) {
  CV_Assert(img.type() == CV_32F && taper.type() == CV_32F && img.size() == taper.size());
  cv::Mat padded = cv::Mat::zeros(cv::getOptimalDFTSize(2 * img.rows), cv::getOptimalDFTSize(2 * img.cols), CV_32F);
  cv::Mat x = (img - cv::mean(img)[0]).mul(taper);
  x.copyTo(padded(cv::Rect(0, 0, img.cols, img.rows)));
  cv::Mat spec;
  cv::dft(padded, spec, cv::DFT_COMPLEX_OUTPUT);
  return spec;
}

cv::Mat PhaseCorrelationSurface(const cv::Mat& moving_spectrum, const cv::Mat& ref_spectrum) {
  cv::Mat cross;
  cv::mulSpectrums(moving_spectrum, ref_spectrum, cross, 0, /*conjB=*/true);
  std::vector<cv::Mat> planes;
  cv::split(cross, planes);
  cv::Mat mag;
  cv::magnitude(planes[0], planes[1], mag);
  mag += 1e-12f;
  cv::divide(planes[0], mag, planes[0]);
  cv::divide(planes[1], mag, planes[1]);
  cv::merge(planes, cross);
  cv::Mat surface;
  cv::idft(cross, surface, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  return surface;
}

}  // namespace semvs
