#include "semvs/autofocus/focus_measures.h"

#include <opencv2/imgproc.hpp>

#include "semvs/common/noise_level.h"

#include <cmath>
#include <sstream>

namespace semvs::autofocus {
namespace {

// Gaussian pre-filter with a kernel of 2*ceil(3σ)+1 taps; identity for σ = 0.
cv::Mat Prefilter(const cv::Mat& src_32f, double sigma_px) {
  if (sigma_px <= 0) return src_32f;
  const int half = static_cast<int>(std::ceil(3.0 * sigma_px));
  cv::Mat dst;
  cv::GaussianBlur(src_32f, dst, cv::Size(2 * half + 1, 2 * half + 1), sigma_px, sigma_px,
                   cv::BORDER_REFLECT);
  return dst;
}

// Per-pixel means of |∇I|² (central differences) and (ΔI)² (5-point), over the
// interior (one-pixel border dropped, nothing read outside the image).
void GradientAndLaplacian(const cv::Mat& f, double* g_per_px, double* l_per_px) {
  double g = 0, l = 0;
  long n = 0;
  for (int y = 1; y + 1 < f.rows; ++y) {
    const float* up = f.ptr<float>(y - 1);
    const float* row = f.ptr<float>(y);
    const float* down = f.ptr<float>(y + 1);
    for (int x = 1; x + 1 < f.cols; ++x) {
      const double ix = 0.5 * (row[x + 1] - row[x - 1]);
      const double iy = 0.5 * (down[x] - up[x]);
      const double lap = row[x + 1] + row[x - 1] + up[x] + down[x] - 4.0 * row[x];
      g += ix * ix + iy * iy;
      l += lap * lap;
      ++n;
    }
  }
  *g_per_px = n > 0 ? g / n : 0;
  *l_per_px = n > 0 ? l / n : 0;
}

}  // namespace

bool MeasureOptions::IsValid(std::string* why) const {
  std::ostringstream os;
  if (!(prefilter_sigma_px >= 0 && prefilter_sigma_px <= 10))
    os << "prefilter_sigma_px must be in [0, 10], got " << prefilter_sigma_px;
  else if (!(texture_sigma_px > 0 && texture_sigma_px <= 20))
    os << "texture_sigma_px must be in (0, 20], got " << texture_sigma_px;
  if (why) *why = os.str();
  return os.str().empty();
}

FocusMeter::FocusMeter(const MeasureOptions& options) : options_(options) {
  // Noise gains: filter a unit impulse and sum the squared responses of the
  // gradient and Laplacian operators (white noise of variance 1 in, mean
  // output energy out).
  const int size = 2 * static_cast<int>(std::ceil(3.0 * options.prefilter_sigma_px)) + 9;
  cv::Mat impulse = cv::Mat::zeros(size, size, CV_32F);
  impulse.at<float>(size / 2, size / 2) = 1.0f;
  const cv::Mat h = Prefilter(impulse, options.prefilter_sigma_px);
  double g = 0, l = 0;
  GradientAndLaplacian(h, &g, &l);
  const double interior = static_cast<double>(size - 2) * (size - 2);
  gradient_noise_gain_ = g * interior;
  laplacian_noise_gain_ = l * interior;
}

Result<FocusMeter> FocusMeter::Create(const MeasureOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("measure options: " + why);
  return FocusMeter(options);
}

Result<FocusMeasures> FocusMeter::Measure(const cv::Mat& image, const cv::Rect& roi_in) const {
  if (image.empty()) return InvalidInput("empty image");
  if (image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    return InvalidInput("image must be mono8 or mono16");
  const cv::Rect full(0, 0, image.cols, image.rows);
  const cv::Rect roi = roi_in.area() == 0 ? full : roi_in;
  if ((roi & full) != roi) return InvalidInput("ROI not inside the image");
  if (roi.width < 8 || roi.height < 8) return InvalidInput("ROI smaller than 8x8 pixels");

  FocusMeasures m;
  m.full_scale = image.depth() == CV_8U ? 255.0 : 65535.0;
  cv::Mat raw;
  image(roi).convertTo(raw, CV_32F);

  // Saturation: pixels at either end of the grey range.
  const double lo = 0.5, hi = m.full_scale - 0.5;
  cv::Mat sat = (raw <= lo) | (raw >= hi);
  m.saturated_fraction = static_cast<double>(cv::countNonZero(sat)) / raw.total();

  cv::Scalar mean, stddev;
  m.mean = cv::mean(raw)[0];
  m.noise_std = RobustNoiseSigma(image(roi));  // raw: saturated blocks are known
  cv::meanStdDev(Prefilter(raw, options_.texture_sigma_px), mean, stddev);
  m.texture_std = stddev[0];

  const cv::Mat f = Prefilter(raw, options_.prefilter_sigma_px);
  GradientAndLaplacian(f, &m.g_per_px, &m.laplacian_per_px);
  const double var = m.noise_std * m.noise_std;
  m.g_signal_per_px = std::max(0.0, m.g_per_px - var * gradient_noise_gain_);
  m.laplacian_signal_per_px = std::max(0.0, m.laplacian_per_px - var * laplacian_noise_gain_);
  if (m.g_signal_per_px > 0 && m.laplacian_signal_per_px > 0) {
    m.sigma_px = std::sqrt(m.g_signal_per_px / m.laplacian_signal_per_px);
    m.dg_dsigma_per_px = -2.0 * m.sigma_px * m.laplacian_signal_per_px;  // eq. 4.26 via ∂I/∂σ = σΔI
  }
  return m;
}

}  // namespace semvs::autofocus
