// Translation registration of two frames for the hand-eye moves
// (hand_eye.h): phase correlation, then ECC refinement.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "semvs/calibration/hand_eye.h"
#include "semvs/common/padded_spectrum.h"

namespace semvs::calibration {
namespace {

cv::Mat ToFloat(const cv::Mat& in) {
  cv::Mat f;
  in.convertTo(f, CV_32F);
  return f;
}

// Integer shift d maximising the phase correlation of mov(x + d) with ref(x),
// and the peak height (0..1).
cv::Point2d PhaseCorrelationShift(const cv::Mat& ref, const cv::Mat& mov, double* peak) {
  const cv::Mat taper = BorderTaper(ref.size(), std::max(4, std::min(ref.cols, ref.rows) / 16));
  const cv::Mat surface = PhaseCorrelationSurface(PaddedSpectrum(mov, taper), PaddedSpectrum(ref, taper));
  cv::Point at;
  cv::minMaxLoc(surface, nullptr, peak, nullptr, &at);
  return {double(SignedShift(at.x, surface.cols)), double(SignedShift(at.y, surface.rows))};
}

}  // namespace

bool RegistrationOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(max_shift_fraction > 0 && max_shift_fraction < 0.5)) return fail("max_shift_fraction must be in (0, 0.5)");
  if (!(min_correlation > 0 && min_correlation < 1)) return fail("min_correlation must be in (0, 1)");
  if (!(min_texture_sd >= 0)) return fail("min_texture_sd must be >= 0");
  if (ecc_iterations < 1) return fail("ecc_iterations must be >= 1");
  if (!(ecc_epsilon > 0)) return fail("ecc_epsilon must be > 0");
  if (gauss_filter_px < 0 || (gauss_filter_px > 0 && gauss_filter_px % 2 == 0))
    return fail("gauss_filter_px must be 0 or odd");
  return true;
}

Result<Registration> RegisterTranslation(const cv::Mat& reference, const cv::Mat& moved,
                                         const RegistrationOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidInput("registration options: " + why);
  if (reference.empty() || moved.empty() || reference.size() != moved.size() || reference.channels() != 1 ||
      moved.channels() != 1)
    return InvalidInput("registration: two one-channel frames of the same size are needed");
  const cv::Mat ref = ToFloat(reference), mov = ToFloat(moved);
  // Texture, not noise: the grey-level spread after a σ = 2 px blur.
  auto texture_sd = [](const cv::Mat& f) {
    cv::Mat b;
    cv::GaussianBlur(f, b, cv::Size(0, 0), 2.0);
    cv::Scalar mean, sd;
    cv::meanStdDev(b, mean, sd);
    return sd[0];
  };
  const double sd_ref = texture_sd(ref), sd_mov = texture_sd(mov);
  if (!(sd_ref >= o.min_texture_sd && sd_mov >= o.min_texture_sd))
    return Refused("registration: the frames have no texture (grey-level sd after a 2 px blur " +
                   std::to_string(sd_ref) + ", " + std::to_string(sd_mov) + " < " + std::to_string(o.min_texture_sd) +
                   ")");
  Registration r;
  const cv::Point2d pc = PhaseCorrelationShift(ref, mov, &r.phase_peak);
  const double max_x = o.max_shift_fraction * ref.cols, max_y = o.max_shift_fraction * ref.rows;
  if (std::abs(pc.x) > max_x || std::abs(pc.y) > max_y)
    return Refused("registration: shift (" + std::to_string(pc.x) + ", " + std::to_string(pc.y) +
                   ") px exceeds " + std::to_string(o.max_shift_fraction) + " of the frame");
  // ECC: mov(x + t) ≈ ref(x) over the overlap (OpenCV masks what falls outside).
  cv::Mat warp = (cv::Mat_<float>(2, 3) << 1, 0, static_cast<float>(pc.x), 0, 1, static_cast<float>(pc.y));
  try {
    r.correlation = cv::findTransformECC(
        ref, mov, warp, cv::MOTION_TRANSLATION,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, o.ecc_iterations, o.ecc_epsilon), cv::noArray(),
        o.gauss_filter_px);
  } catch (const cv::Exception& e) {
    return Refused(std::string("registration: ECC did not converge: ") + e.what());
  }
  r.shift_px = Eigen::Vector2d(warp.at<float>(0, 2), warp.at<float>(1, 2));
  if (!r.shift_px.allFinite() || std::abs(r.shift_px.x()) > max_x || std::abs(r.shift_px.y()) > max_y)
    return Refused("registration: ECC left the frame");
  if (!(r.correlation >= o.min_correlation))
    return Refused("registration: correlation " + std::to_string(r.correlation) + " < " +
                   std::to_string(o.min_correlation) + " (frames do not show the same scene)");
  return r;
}

}  // namespace semvs::calibration
