#pragma once
// A small synthetic focus plant for the core's unit tests, independent of the
// autofocus code: a seeded chessboard-plus-blobs texture blurred by a Gaussian
// of σ = sqrt(σ0² + ((W_e − W*)/D)²) px (∂σ/∂W = 1/D, PHYSICS.md), white
// Gaussian noise, and its own play-type lens hysteresis (W_e lags the command
// by up to h). The simulator-based figures come from `semvs bench autofocus`.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "semvs/common/frame.h"

namespace semvs::autofocus::testing {

struct SyntheticColumn {
  double focus_mm = 10.0;      // W*
  double dof_um = 40.0;        // D
  double sigma0_px = 0.6;
  double noise_std = 3.0;
  double hysteresis_um = 0.0;  // true half-width of the play
  double contrast = 1.0;       // 0: texture-less
  double offset = 0.0;         // added grey level (255 + saturates)
  int size = 192;
  double command_mm = 10.0;
  double effective_mm = 10.0;
  int grabs = 0;
  cv::Mat sharp;

  void Build(uint64_t seed = 7) {
    sharp.create(size, size, CV_32F);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x)
        sharp.at<float>(y, x) = (((x / 24) + (y / 24)) % 2) ? 170.f : 85.f;
    for (int i = 0; i < 40; ++i) {
      cv::circle(sharp, cv::Point(static_cast<int>(u(rng) * size), static_cast<int>(u(rng) * size)),
                 2 + static_cast<int>(u(rng) * 5), cv::Scalar(u(rng) > 0.5 ? 220 : 40), cv::FILLED);
    }
  }
  void Set(double wd_mm) {
    command_mm = wd_mm;
    const double h = hysteresis_um * 1e-3;
    if (wd_mm > effective_mm + h) effective_mm = wd_mm - h;
    if (wd_mm < effective_mm - h) effective_mm = wd_mm + h;
  }
  double SigmaPx() const {
    const double d = (effective_mm - focus_mm) * 1e3 / dof_um;
    return std::sqrt(sigma0_px * sigma0_px + d * d);
  }
  Frame Grab(uint64_t seed) {
    if (sharp.empty()) Build();
    const double s = std::min(SigmaPx(), 40.0);
    cv::Mat blurred;
    const int half = static_cast<int>(std::ceil(3 * s));
    cv::GaussianBlur(sharp, blurred, cv::Size(2 * half + 1, 2 * half + 1), s, s, cv::BORDER_REFLECT);
    blurred = (blurred - 127.5) * contrast + 127.5 + offset;
    cv::Mat noise(size, size, CV_32F);
    cv::RNG rng(seed * 7919 + 13);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_std);
    Frame f;
    cv::Mat(blurred + noise).convertTo(f.image, CV_8U);
    f.seq = static_cast<uint64_t>(++grabs);
    f.working_distance_mm = command_mm;
    f.pixel_size_um = 0.2;
    return f;
  }
};

}  // namespace semvs::autofocus::testing
