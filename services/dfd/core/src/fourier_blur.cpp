#include "semvs/dfd/fourier_blur.h"

#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "internal.h"
#include "semvs/common/noise_level.h"

namespace semvs::dfd {
namespace {

constexpr int kMinSide = 16;

// Mean-removed, optionally windowed ROI → the low-frequency part of its
// spectrum: columns u = 0..u_max of the 2-D DFT (CV_32FC2, (u_max+1) × H,
// row u holds F(u, v) for v = 0..H−1). Only R_c is needed, so the column
// transforms are done for u ≤ u_max only (exact, about half the cost of a
// full 2-D DFT at the default R_c).
void LowSpectrum(const cv::Mat& f, const cv::Mat& window, int u_max, cv::Mat* spectrum) {
  const int w = f.cols, h = f.rows;
  double sum = 0;
  for (int y = 0; y < h; ++y) {
    const float* r = f.ptr<float>(y);
    double acc = 0;
    for (int x = 0; x < w; ++x) acc += r[x];
    sum += acc;
  }
  const float mean = static_cast<float>(sum / (static_cast<double>(w) * h));
  // Scratch buffers reused across calls on a thread (they carry no state into
  // the result): large per-frame allocations page-fault on every frame.
  thread_local cv::Mat centred, rows, cols;
  centred.create(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    const float* r = f.ptr<float>(y);
    float* o = centred.ptr<float>(y);
    if (window.empty()) {
      for (int x = 0; x < w; ++x) o[x] = r[x] - mean;
    } else {
      const float* wr = window.ptr<float>(y);
      for (int x = 0; x < w; ++x) o[x] = (r[x] - mean) * wr[x];
    }
  }
  // Row transforms of every row, then column transforms of the u ≤ u_max
  // columns only (one plan per call, not per row).
  cv::dft(centred, rows, cv::DFT_ROWS | cv::DFT_COMPLEX_OUTPUT);
  cv::transpose(rows.colRange(0, u_max + 1), cols);
  cv::dft(cols, *spectrum, cv::DFT_ROWS);
}

double WindowEnergy(const cv::Mat& window, const cv::Size& size) {
  if (window.empty()) return static_cast<double>(size.area());
  return cv::sum(window.mul(window))[0];
}

}  // namespace

bool FourierBlurOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(min_radius_cpp >= 0 && min_radius_cpp < 0.5)) return fail("min_radius_cpp must be in [0, 0.5)");
  if (!(max_radius_cpp > min_radius_cpp && max_radius_cpp <= 0.5))
    return fail("max_radius_cpp must be in (min_radius_cpp, 0.5]");
  if (!std::isfinite(noise_level)) return fail("noise_level must be finite");
  if (!(min_snr >= 0)) return fail("min_snr must be >= 0");
  if (!std::isfinite(bias_sigma_px)) return fail("bias_sigma_px must be finite");
  if (min_bins < 1) return fail("min_bins must be >= 1");
  return prefilter.IsValid(why);
}

Result<FourierReference> FourierReference::Create(const cv::Mat& reference, const cv::Rect& roi,
                                                  const FourierBlurOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("Fourier blur options: " + why);
  auto r = internal::CheckImageAndRoi(reference, roi, kMinSide);
  if (!r.ok()) return r.status();
  auto f = PrefilterRoi(reference, *r, options.prefilter);
  if (!f.ok()) return f.status();
  cv::Scalar mean, stddev;
  cv::meanStdDev(*f, mean, stddev);
  if (stddev[0] < 1.0) {
    return Refused("no focus information: the reference is texture-less (std " +
                   std::to_string(stddev[0]) + ")");
  }
  FourierReference ref;
  ref.roi_ = *r;
  ref.options_ = options;
  const int w = r->width, h = r->height;
  if (options.hann_window) cv::createHanningWindow(ref.window_, r->size(), CV_32F);
  ref.noise_level_ = options.noise_level >= 0 ? options.noise_level : RobustNoiseSigma(*f);
  // Confidence region R_c on the half plane u ≥ 0 (the spectrum of a real image is Hermitian).
  const double rmin = options.min_radius_cpp > 0 ? options.min_radius_cpp
                                                 : 2.0 / std::min(w, h);
  const double rmax = options.max_radius_cpp;
  ref.u_max_ = std::min(w / 2, static_cast<int>(std::floor(rmax * w)));
  cv::Mat spectrum;
  LowSpectrum(*f, ref.window_, ref.u_max_, &spectrum);
  for (int u = 0; u <= ref.u_max_; ++u) {
    const double fu = u / static_cast<double>(w);
    const cv::Vec2f* row = spectrum.ptr<cv::Vec2f>(u);
    for (int v = 0; v < h; ++v) {
      const double fv = (v <= h / 2 ? v : v - h) / static_cast<double>(h);
      const double rho2 = fu * fu + fv * fv;
      if (rho2 < rmin * rmin || rho2 > rmax * rmax) continue;
      ref.bin_index_.push_back(u * h + v);
      ref.rho_sq_.push_back(static_cast<float>(rho2));
      ref.ref_power_.push_back(row[v][0] * row[v][0] + row[v][1] * row[v][1]);
    }
  }
  if (static_cast<int>(ref.bin_index_.size()) < options.min_bins) {
    return InvalidInput("Fourier blur: the confidence region holds too few bins for this ROI");
  }
  return ref;
}

Result<BlurEstimate> EstimateBlurWithBias(const FourierReference& reference, const cv::Mat& current,
                                          double bias_sigma_px) {
  const FourierBlurOptions& o = reference.options_;
  if (!std::isfinite(bias_sigma_px)) return InvalidInput("bias_sigma_px must be finite");
  if (current.empty()) return InvalidInput("empty image");
  auto r = internal::CheckImageAndRoi(current, reference.roi_, kMinSide);
  if (!r.ok()) return r.status();
  thread_local cv::Mat f32, spectrum;
  if (o.prefilter.filter == PreFilter::kNone) {
    current(reference.roi_).convertTo(f32, CV_32F);
  } else {
    auto f = PrefilterRoi(current, reference.roi_, o.prefilter);
    if (!f.ok()) return f.status();
    f32 = *f;
  }
  LowSpectrum(f32, reference.window_, reference.u_max_, &spectrum);
  const double cur_noise = o.noise_level >= 0 ? o.noise_level : RobustNoiseSigma(f32);
  const double energy = WindowEnergy(reference.window_, reference.roi_.size());
  const double n_ref = reference.noise_level_ * reference.noise_level_ * energy;
  const double n_cur = cur_noise * cur_noise * energy;
  // Weighted least squares through the origin of y_k = ½ ln(P*_k / P_k)
  // against a_k = 2π²ρ_k², weights P*_k (eq. 4.46 averaged over R_c).
  // Pass 1 keeps the bins whose measured power clears min_snr·N; that choice
  // favours bins where the noise happened to add power (σ biased low where
  // few bins clear it: large blur). Pass 2 keeps them by the power that pass
  // 1's σ predicts, P*·e^{−2aσ²}, which does not depend on this frame's noise.
  const auto* bins = reinterpret_cast<const cv::Vec2f*>(spectrum.data);
  SEMVS_DEMAND(spectrum.isContinuous(), "dft output must be continuous");
  const double two_pi_sq = 2.0 * M_PI * M_PI;
  struct Sums {
    double swa2 = 0, sway = 0, sw = 0, swy2a = 0;
    int used = 0;
  };
  auto fit = [&](double predict_sigma_sq) {
    Sums q;
    for (size_t i = 0; i < reference.bin_index_.size(); ++i) {
      const cv::Vec2f c = bins[reference.bin_index_[i]];
      double p = static_cast<double>(c[0]) * c[0] + static_cast<double>(c[1]) * c[1];
      double ps = reference.ref_power_[i];
      const double a = two_pi_sq * reference.rho_sq_[i];
      if (o.subtract_noise_power) {
        const double expected = predict_sigma_sq < 0 ? p : (ps - n_ref) * std::exp(-2.0 * a * predict_sigma_sq) + n_cur;
        if (expected < o.min_snr * n_cur || ps < o.min_snr * n_ref) continue;
        p -= n_cur;
        ps -= n_ref;
      }
      if (!(p > 0) || !(ps > 0)) continue;
      const double y = 0.5 * std::log(ps / p);
      const double w = ps;
      q.swa2 += w * a * a;
      q.sway += w * a * y;
      q.swy2a += w * y * y;  // Σ w a² (y/a)²
      q.sw += w;
      ++q.used;
    }
    return q;
  };
  Sums q = fit(-1);
  if (o.subtract_noise_power && q.used >= o.min_bins && q.swa2 > 0 && q.sway > 0) {
    const Sums q2 = fit(q.sway / q.swa2);
    if (q2.used >= o.min_bins && q2.swa2 > 0) q = q2;
  }
  const double swa2 = q.swa2, sway = q.sway, swy2a = q.swy2a;
  const int used = q.used;
  if (used < o.min_bins || !(swa2 > 0)) {
    std::ostringstream oss;
    oss << "no focus information: only " << used << " usable frequency bins (need " << o.min_bins
        << ")";
    return Refused(oss.str());
  }
  BlurEstimate out;
  out.bins_used = used;
  out.noise_level = cur_noise;
  out.sigma_sq_px2 = sway / swa2;
  // Weighted spread of the per-bin σ²_k = y_k/a_k with weights w a².
  const double mean_sq = swy2a / swa2;
  out.sigma_sq_std_px2 = std::sqrt(std::max(0.0, mean_sq - out.sigma_sq_px2 * out.sigma_sq_px2));
  out.sigma_raw_px = std::copysign(std::sqrt(std::abs(out.sigma_sq_px2)), out.sigma_sq_px2);
  out.sigma_px = std::max(0.0, out.sigma_raw_px - bias_sigma_px);
  return out;
}

Result<BlurEstimate> EstimateBlur(const FourierReference& reference, const cv::Mat& current) {
  return EstimateBlurWithBias(reference, current, reference.options_.bias_sigma_px);
}

Result<double> CalibrateNoiseBias(const FourierReference& reference,
                                  const std::vector<cv::Mat>& same_depth_images) {
  if (same_depth_images.size() < 2) return InvalidInput("noise bias: need at least 2 images");
  double sum = 0;
  for (const cv::Mat& img : same_depth_images) {
    auto e = EstimateBlurWithBias(reference, img, 0.0);
    if (!e.ok()) return e.status();
    sum += e->sigma_raw_px;
  }
  return sum / static_cast<double>(same_depth_images.size());
}

}  // namespace semvs::dfd
