#pragma once
// A tiny renderer for the servo's unit tests (independent of the simulator
// and of the code under test): a planar sample whose texture is seeded,
// band-limited noise on a fine grid, seen through the default cM_F of sim.h
// with the parallel model. Only x, y and rz of the stage pose act on the
// image (pivot = plate origin on the surface; tilt is second order, ignored).
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "semvs/common/frame.h"
#include "semvs/common/pose.h"

namespace semvs::servo::testing {

class NoiseTexture {
 public:
  // A square texture of side `extent_um`, sampled every `texel_um`, smoothed
  // to a correlation length of about `feature_um`.
  NoiseTexture(uint64_t seed, double extent_um, double texel_um, double feature_um) : texel_um_(texel_um) {
    const int n = int(std::ceil(extent_um / texel_um));
    texels_.create(n, n, CV_32F);
    cv::RNG rng(seed);
    rng.fill(texels_, cv::RNG::NORMAL, 0, 1);
    cv::GaussianBlur(texels_, texels_, cv::Size(0, 0), feature_um / texel_um);
    cv::Scalar mean, sd;
    cv::meanStdDev(texels_, mean, sd);
    texels_ = (texels_ - mean[0]) / sd[0];
  }
  const cv::Mat& texels() const { return texels_; }
  double texel_um() const { return texel_um_; }

 private:
  cv::Mat texels_;
  double texel_um_;
};

// Renders at stage pose (x_um, y_um, rz_rad) with square pixels of size
// pixel_um; u0, v0 at the image centre. CV_32F, grey = 128 + 40 * texture.
inline Frame RenderSynthetic(const NoiseTexture& tex, int size, double pixel_um, const Pose6& q) {
  Frame f;
  f.pixel_size_um = pixel_um;
  f.stage_pose = q;
  const double c = 0.5 * (size - 1), tc = 0.5 * (tex.texels().cols - 1);
  const double cr = std::cos(q.rz_rad), sr = std::sin(q.rz_rad);
  cv::Mat mx(size, size, CV_32F), my(size, size, CV_32F);
  for (int v = 0; v < size; ++v)
    for (int u = 0; u < size; ++u) {
      // Camera metric -> stage (X_c = x_F, Y_c = -y_F) -> plate (inverse of Trans(t) R(rz)).
      const double xf = (u - c) * pixel_um - q.x_um, yf = -(v - c) * pixel_um - q.y_um;
      const double xo = cr * xf + sr * yf, yo = -sr * xf + cr * yf;
      mx.at<float>(v, u) = float(tc + xo / tex.texel_um());
      my.at<float>(v, u) = float(tc - yo / tex.texel_um());
    }
  cv::Mat a;
  cv::remap(tex.texels(), a, mx, my, cv::INTER_CUBIC, cv::BORDER_REFLECT);
  f.image = 128 + 40 * a;
  return f;
}

}  // namespace semvs::servo::testing
