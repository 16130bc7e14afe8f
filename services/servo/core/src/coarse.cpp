// Coarse global alignment: brings a far start into the fine servo's basin
// (the thesis stops at suggesting it, §5.3.4). In-plane rotation by a search
// of the phase-correlation peak over candidate angles, then the x-y shift by
// phase correlation of the de-rotated image. (A polar resampling of the
// magnitude spectra, Fourier-Mellin style, was tried first: with band-limited
// SEM-like textures and 50 % overlap it locked onto leakage, see docs/servo.md.)
#include <cmath>
#include <algorithm>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "semvs/servo/photometric.h"

namespace semvs::servo {
namespace {

cv::Mat ToFloat(const cv::Mat& in, double factor) {
  cv::Mat f;
  in.convertTo(f, CV_32F);
  if (factor > 1) {
    cv::Mat small;
    cv::resize(f, small, cv::Size(), 1.0 / factor, 1.0 / factor, cv::INTER_AREA);
    return small;
  }
  return f;
}

// Phase correlation with the peak *height* as its score (OpenCV's response
// sums a 5x5 neighbourhood, which hardly drops under a few degrees of
// rotation). `ref_spectrum` is the DFT of the windowed reference.
struct PeakResult {
  cv::Point2d shift;  // moving = reference shifted by this (px)
  double peak = 0;    // height of the normalized correlation peak (0..1)
};

cv::Mat WindowedSpectrum(const cv::Mat& img, const cv::Mat& window) {
  cv::Mat x = (img - cv::mean(img)[0]).mul(window);
  cv::Mat spec;
  cv::dft(x, spec, cv::DFT_COMPLEX_OUTPUT);
  return spec;
}

PeakResult PhaseCorrelationPeak(const cv::Mat& ref_spectrum, const cv::Mat& moving, const cv::Mat& window) {
  const cv::Mat spec = WindowedSpectrum(moving, window);
  cv::Mat cross;
  cv::mulSpectrums(spec, ref_spectrum, cross, 0, /*conjB=*/true);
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
  double max_v = 0;
  cv::Point loc;
  cv::minMaxLoc(surface, nullptr, &max_v, nullptr, &loc);
  const int w = surface.cols, h = surface.rows;
  auto at = [&](int x, int y) { return surface.at<float>((y + h) % h, (x + w) % w); };
  auto parabola = [](double m, double c, double p) {
    const double den = m - 2 * c + p;
    return den < 0 ? std::clamp(0.5 * (m - p) / den, -0.5, 0.5) : 0.0;
  };
  const double sx = parabola(at(loc.x - 1, loc.y), max_v, at(loc.x + 1, loc.y));
  const double sy = parabola(at(loc.x, loc.y - 1), max_v, at(loc.x, loc.y + 1));
  PeakResult r;
  r.peak = max_v;
  r.shift.x = loc.x + sx > w / 2 ? loc.x + sx - w : loc.x + sx;
  r.shift.y = loc.y + sy > h / 2 ? loc.y + sy - h : loc.y + sy;
  return r;
}

// Zero-mean normalized cross-correlation of `ref` and `moving` where moving
// = ref shifted by `shift` (px), over their overlap minus a margin.
double OverlapZncc(const cv::Mat& ref, const cv::Mat& moving, cv::Point2d shift, int margin) {
  const int sx = int(std::lround(shift.x)), sy = int(std::lround(shift.y));
  const cv::Rect full(0, 0, ref.cols, ref.rows);
  cv::Rect r = full & (full - cv::Point(sx, sy));  // ref pixels whose shifted partner exists
  r = cv::Rect(r.x + margin, r.y + margin, r.width - 2 * margin, r.height - 2 * margin);
  if (r.width < 16 || r.height < 16) return -1;
  const cv::Mat A = ref(r), B = moving(r + cv::Point(sx, sy));
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(A, ma, sa);
  cv::meanStdDev(B, mb, sb);
  if (sa[0] <= 0 || sb[0] <= 0) return -1;
  cv::Mat prod;
  cv::multiply(A - ma[0], B - mb[0], prod);
  return cv::mean(prod)[0] / (sa[0] * sb[0]);
}

}  // namespace

Result<CoarseEstimate> CoarseAlign(const cv::Mat& current, const cv::Mat& desired, const CoarseOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("coarse options: " + why);
  if (current.empty() || desired.empty() || current.size() != desired.size() || current.channels() != 1 ||
      desired.channels() != 1)
    return InvalidInput("coarse alignment needs two non-empty single-channel images of the same size");
  const double factor = std::max(1.0, double(std::max(current.cols, current.rows)) / options.max_size_px);
  cv::Mat cur = ToFloat(current, factor), des = ToFloat(desired, factor);
  cv::Mat window;
  cv::createHanningWindow(window, cur.size(), CV_32F);
  const cv::Point2f centre(0.5f * (cur.cols - 1), 0.5f * (cur.rows - 1));

  CoarseEstimate est;
  if (options.estimate_rotation && options.max_rotation_rad > 0) {
    // theta_z by search: de-rotate the current image by each candidate (at
    // <= 128 px), align by phase correlation, keep the best-matching one;
    // refined on a finer grid and by a parabola.
    const double f2 = std::max(1.0, double(std::max(cur.cols, cur.rows)) / 128.0);
    cv::Mat cs, ds;
    cv::resize(cur, cs, cv::Size(), 1.0 / f2, 1.0 / f2, cv::INTER_AREA);
    cv::resize(des, ds, cv::Size(), 1.0 / f2, 1.0 / f2, cv::INTER_AREA);
    // Low-pass both so that the interpolation of the de-rotation matters little.
    cv::GaussianBlur(cs, cs, cv::Size(0, 0), 1.0);
    cv::GaussianBlur(ds, ds, cv::Size(0, 0), 1.0);
    cv::Mat win_s;
    cv::createHanningWindow(win_s, cs.size(), CV_32F);
    const cv::Point2f cs_centre(0.5f * (cs.cols - 1), 0.5f * (cs.rows - 1));
    const cv::Mat ds_spec = WindowedSpectrum(ds, win_s);
    // Score: the overlap's ZNCC after the phase-correlation shift. (The
    // whitened peak height hardly depends on a degree of rotation and favours
    // the un-interpolated null candidate.)
    const int margin = std::max(2, cs.cols / 16);
    const int n = int(std::ceil(options.max_rotation_rad / options.rotation_step_rad));
    std::vector<double> resp(2 * n + 1);
    cv::Mat rotated;
    int best = n;
    for (int i = -n; i <= n; ++i) {
      const double a = i * options.rotation_step_rad;
      cv::warpAffine(cs, rotated, cv::getRotationMatrix2D(cs_centre, a * kRadToDeg, 1.0), cs.size(), cv::INTER_CUBIC,
                     cv::BORDER_REFLECT);
      const PeakResult pk = PhaseCorrelationPeak(ds_spec, rotated, win_s);
      const double r = OverlapZncc(ds, rotated, pk.shift, margin);
      resp[i + n] = r;
      if (r > resp[best]) best = i + n;
    }
    // Refine on a 4x finer grid around the best, then a parabola.
    const double a0 = (best - n) * options.rotation_step_rad, fine = options.rotation_step_rad / 4;
    double fr[9];
    int fbest = 4;
    for (int j = 0; j < 9; ++j) {
      const double a = a0 + (j - 4) * fine;
      cv::warpAffine(cs, rotated, cv::getRotationMatrix2D(cs_centre, a * kRadToDeg, 1.0), cs.size(), cv::INTER_CUBIC,
                     cv::BORDER_REFLECT);
      fr[j] = OverlapZncc(ds, rotated, PhaseCorrelationPeak(ds_spec, rotated, win_s).shift, margin);
      if (fr[j] > fr[fbest]) fbest = j;
    }
    double offset = 0;
    if (fbest > 0 && fbest < 8) {
      const double den = fr[fbest - 1] - 2 * fr[fbest] + fr[fbest + 1];
      if (den < 0) offset = std::clamp(0.5 * (fr[fbest - 1] - fr[fbest + 1]) / den, -0.5, 0.5);
    }
    est.rotation_rad = a0 + (fbest - 4 + offset) * fine;
  }
  // Undo the rotation, then the shift: cur_r(q) = cur(R(phi)(q - c) + c)
  // equals des shifted by t' = R(-phi) t.
  cv::Mat cur_r = cur;
  if (est.rotation_rad != 0) {
    // getRotationMatrix2D's positive angle turns the image towards -phi in
    // our (u right, v down) convention, so passing +phi maps cur -> des frame.
    const cv::Mat M = cv::getRotationMatrix2D(centre, est.rotation_rad * kRadToDeg, 1.0);
    cv::warpAffine(cur, cur_r, M, cur.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  }
  const PeakResult pk = PhaseCorrelationPeak(WindowedSpectrum(des, window), cur_r, window);
  const cv::Point2d t_prime = pk.shift;
  const double response = pk.peak;
  const double cphi = std::cos(est.rotation_rad), sphi = std::sin(est.rotation_rad);
  est.shift_px = factor * Eigen::Vector2d(cphi * t_prime.x - sphi * t_prime.y, sphi * t_prime.x + cphi * t_prime.y);
  est.response = response;
  if (!(response >= options.min_response) || !est.shift_px.allFinite())
    return Refused("coarse alignment: phase-correlation peak " + std::to_string(response) + " below " +
                   std::to_string(options.min_response));
  return est;
}

Twist6 CoarseTwist(const CoarseEstimate& est, const DesiredImage& desired, double period_s) {
  // A desired point p* appears at p = R(phi)(p* - c) + c + t. The reference
  // point must travel from its current image position back to its desired one
  // while the sample turns by -phi about it (camera z).
  const double p = desired.pixels_per_um();
  const Eigen::Vector3d ref_c = desired.reference_point_camera_um();
  const Eigen::Vector2d r_px = ref_c.head<2>() * p;  // relative to the image centre
  const Eigen::Rotation2Dd R(est.rotation_rad);
  const Eigen::Vector2d r_cur_px = R * r_px + est.shift_px;
  const Eigen::Vector2d v_um = (r_px - r_cur_px) / p;
  Vector6d xi_c;
  xi_c << v_um.x(), v_um.y(), 0, 0, 0, -est.rotation_rad;
  const Eigen::Matrix3d c_R_F = desired.options().camera_T_stage.linear();
  Vector6d xi_F;
  xi_F.head<3>() = c_R_F.transpose() * xi_c.head<3>();
  xi_F.tail<3>() = c_R_F.transpose() * xi_c.tail<3>();
  return xi_F / period_s;
}

}  // namespace semvs::servo
