#pragma once
// Synthetic images for the dfd tests (seeded, deterministic).
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace semvs::dfd::testing {

// A band-limited random texture in grey levels around 128 (CV_32F), sharp
// enough to carry focus information.
inline cv::Mat Texture(int size, uint64_t seed, double base_sigma_px = 0.7) {
  cv::RNG rng(seed);
  cv::Mat noise(size, size, CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat tex;
  cv::GaussianBlur(noise, tex, cv::Size(), base_sigma_px, base_sigma_px, cv::BORDER_REFLECT);
  cv::Scalar mean, stddev;
  cv::meanStdDev(tex, mean, stddev);
  tex = (tex - mean[0]) * (40.0 / stddev[0]) + 128.0;
  return tex;
}

inline cv::Mat Blur(const cv::Mat& img, double sigma_px) {
  if (sigma_px <= 0) return img.clone();
  cv::Mat out;
  cv::GaussianBlur(img, out, cv::Size(), sigma_px, sigma_px, cv::BORDER_REFLECT);
  return out;
}

inline cv::Mat AddNoise(const cv::Mat& img, double sigma, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat n(img.size(), CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, sigma);
  return img + n;
}

inline cv::Mat To8U(const cv::Mat& f) {
  cv::Mat out;
  f.convertTo(out, CV_8U);
  return out;
}

}  // namespace semvs::dfd::testing
