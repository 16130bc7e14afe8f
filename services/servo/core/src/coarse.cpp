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

#include "semvs/common/padded_spectrum.h"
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
// rotation). Both images are zero-padded to twice their size, so a shift of
// up to the frame size is not wrapped around, and tapered only over a narrow
// border (a full Hanning window would erase the overlap of a far start,
// which lies at the frame edges): semvs/common/padded_spectrum.h.
struct PeakResult {
  cv::Point2d shift;  // moving = reference shifted by this (px)
  double peak = 0;    // height of the normalized correlation peak (0..1)
};

// The correlation peak among shifts whose overlap is at least `min_overlap`
// of the frame (a far-out peak over a sliver of overlap is noise).
PeakResult PhaseCorrelationPeak(const cv::Mat& ref_spectrum, const cv::Mat& moving, const cv::Mat& taper,
                                double min_overlap) {
  const cv::Mat spec = PaddedSpectrum(moving, taper);
  const cv::Mat surface = PhaseCorrelationSurface(spec, ref_spectrum);
  const int w = surface.cols, h = surface.rows, fw = moving.cols, fh = moving.rows;
  double max_v = -1e300;
  cv::Point loc(0, 0);
  for (int y = 0; y < h; ++y) {
    const double oy = 1.0 - std::abs(SignedShift(y, h)) / double(fh);
    if (oy <= 0) continue;
    const float* row = surface.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const double ox = 1.0 - std::abs(SignedShift(x, w)) / double(fw);
      if (ox <= 0 || ox * oy < min_overlap) continue;
      if (row[x] > max_v) max_v = row[x], loc = cv::Point(x, y);
    }
  }
  auto at = [&](int x, int y) { return surface.at<float>((y + h) % h, (x + w) % w); };
  auto parabola = [](double m, double c, double p) {
    const double den = m - 2 * c + p;
    return den < 0 ? std::clamp(0.5 * (m - p) / den, -0.5, 0.5) : 0.0;
  };
  const double sx = parabola(at(loc.x - 1, loc.y), max_v, at(loc.x + 1, loc.y));
  const double sy = parabola(at(loc.x, loc.y - 1), max_v, at(loc.x, loc.y + 1));
  PeakResult r;
  r.peak = max_v;
  r.shift.x = SignedShift(loc.x, w) + sx;
  r.shift.y = SignedShift(loc.y, h) + sy;
  return r;
}

struct OverlapScore {
  double zncc = -1;     // over the overlap minus a margin
  double fraction = 0;  // overlap area / frame area
};

// Zero-mean normalized cross-correlation of `ref` and `moving` where moving
// = ref shifted by `shift` (px), over their overlap minus a margin.
OverlapScore Overlap(const cv::Mat& ref, const cv::Mat& moving, cv::Point2d shift, int margin) {
  const int sx = int(std::lround(shift.x)), sy = int(std::lround(shift.y));
  const cv::Rect full(0, 0, ref.cols, ref.rows);
  cv::Rect r = full & (full - cv::Point(sx, sy));  // ref pixels whose shifted partner exists
  OverlapScore s;
  s.fraction = double(r.area()) / full.area();
  r = cv::Rect(r.x + margin, r.y + margin, r.width - 2 * margin, r.height - 2 * margin);
  if (r.width < 16 || r.height < 16) return s;
  const cv::Mat A = ref(r), B = moving(r + cv::Point(sx, sy));
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(A, ma, sa);
  cv::meanStdDev(B, mb, sb);
  if (sa[0] <= 0 || sb[0] <= 0) return s;
  cv::Mat prod;
  cv::multiply(A - ma[0], B - mb[0], prod);
  s.zncc = cv::mean(prod)[0] / (sa[0] * sb[0]);
  return s;
}

// `img` rotated by `angle_rad` about its centre (getRotationMatrix2D's
// convention), the uncovered corners filled with the mean grey level.
void Rotate(const cv::Mat& img, double angle_rad, int interpolation, cv::Mat* out) {
  const cv::Point2f c(0.5f * (img.cols - 1), 0.5f * (img.rows - 1));
  cv::warpAffine(img, *out, cv::getRotationMatrix2D(c, angle_rad * kRadToDeg, 1.0), img.size(), interpolation,
                 cv::BORDER_CONSTANT, cv::Scalar(cv::mean(img)[0]));
}

// theta_z by search: de-rotate the current image by each candidate (at <=
// 128 px), align by phase correlation, score by the overlap's ZNCC (the
// whitened peak height hardly depends on a degree of rotation and favours
// the un-interpolated null candidate); refined on a 4x finer grid and by a
// parabola.
double SearchRotation(const cv::Mat& cur, const cv::Mat& des, const CoarseOptions& options) {
  const double f2 = std::max(1.0, double(std::max(cur.cols, cur.rows)) / 128.0);
  cv::Mat cs, ds;
  cv::resize(cur, cs, cv::Size(), 1.0 / f2, 1.0 / f2, cv::INTER_AREA);
  cv::resize(des, ds, cv::Size(), 1.0 / f2, 1.0 / f2, cv::INTER_AREA);
  // Low-pass both so that the interpolation of the de-rotation matters little.
  cv::GaussianBlur(cs, cs, cv::Size(0, 0), 1.0);
  cv::GaussianBlur(ds, ds, cv::Size(0, 0), 1.0);
  const cv::Mat taper = BorderTaper(cs.size(), std::max(2, cs.cols / 16));
  const cv::Mat ds_spec = PaddedSpectrum(ds, taper);
  const int margin = std::max(2, cs.cols / 16);
  cv::Mat rotated;
  auto score = [&](double a) {
    Rotate(cs, a, cv::INTER_CUBIC, &rotated);
    return Overlap(ds, rotated, PhaseCorrelationPeak(ds_spec, rotated, taper, options.min_overlap).shift, margin).zncc;
  };
  const int n = int(std::ceil(options.max_rotation_rad / options.rotation_step_rad));
  int best = -n;
  double best_r = -2;
  for (int i = -n; i <= n; ++i) {
    const double r = score(i * options.rotation_step_rad);
    if (r > best_r) best_r = r, best = i;
  }
  const double a0 = best * options.rotation_step_rad, fine = options.rotation_step_rad / 4;
  double fr[9];
  int fbest = 4;
  for (int j = 0; j < 9; ++j) {
    fr[j] = score(a0 + (j - 4) * fine);
    if (fr[j] > fr[fbest]) fbest = j;
  }
  double offset = 0;
  if (fbest > 0 && fbest < 8) {
    const double den = fr[fbest - 1] - 2 * fr[fbest] + fr[fbest + 1];
    if (den < 0) offset = std::clamp(0.5 * (fr[fbest - 1] - fr[fbest + 1]) / den, -0.5, 0.5);
  }
  return a0 + (fbest - 4 + offset) * fine;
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

  CoarseEstimate est;
  if (options.estimate_rotation && options.max_rotation_rad > 0) est.rotation_rad = SearchRotation(cur, des, options);
  // Undo the rotation, then the shift: cur_r(q) = cur(R(phi)(q - c) + c)
  // equals des shifted by t' = R(-phi) t. getRotationMatrix2D's positive
  // angle turns the image towards -phi in our (u right, v down) convention,
  // so passing +phi maps cur -> des frame.
  cv::Mat cur_r = cur;
  if (est.rotation_rad != 0) Rotate(cur, est.rotation_rad, cv::INTER_LINEAR, &cur_r);
  const cv::Mat taper = BorderTaper(cur.size(), std::max(2, cur.cols / 32));
  const PeakResult pk = PhaseCorrelationPeak(PaddedSpectrum(des, taper), cur_r, taper, options.min_overlap);
  const OverlapScore ov = Overlap(des, cur_r, pk.shift, std::max(2, cur.cols / 32));
  const cv::Point2d t_prime = pk.shift;
  const double cphi = std::cos(est.rotation_rad), sphi = std::sin(est.rotation_rad);
  est.shift_px = factor * Eigen::Vector2d(cphi * t_prime.x - sphi * t_prime.y, sphi * t_prime.x + cphi * t_prime.y);
  est.response = pk.peak;
  est.confidence = ov.zncc;
  est.overlap = ov.fraction;
  if (!est.shift_px.allFinite()) return Refused("coarse alignment: no finite estimate");
  if (!(est.overlap >= options.min_overlap))
    return Refused("coarse alignment: the aligned overlap " + std::to_string(est.overlap) + " is below " +
                   std::to_string(options.min_overlap) + " of the frame");
  if (!(est.confidence >= options.min_confidence) || !(est.response >= options.min_response))
    return Refused("coarse alignment: not sure (overlap ZNCC " + std::to_string(est.confidence) + ", minimum " +
                   std::to_string(options.min_confidence) + "; correlation peak " + std::to_string(est.response) +
                   ", minimum " + std::to_string(options.min_response) + ")");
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
