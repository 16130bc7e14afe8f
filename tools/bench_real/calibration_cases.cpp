// calibration[]: OpenCV's stereo chessboard sets (opencv-doc: left01..14.jpg,
// right01..14.jpg, 9 x 6 inner corners, 640 x 480). Our calibration (Ceres,
// perspective, k1) against cv::calibrateCamera with the same model (k1 only,
// no tangential terms, no skew) on (a) the same detections (ours) and (b)
// each pipeline on its own detections (OpenCV: findChessboardCorners +
// cornerSubPix, its documented recipe).
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "real_bench.h"
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/detect.h"
#include "semvs/common/check.h"

namespace semvs::bench_real {
namespace {

constexpr int kCols = 9, kRows = 6;
constexpr double kSquareUm = 1.0;  // the square size is not published (fx, fy do not depend on it): unit squares

struct OpencvFit {
  double fx = 0, fy = 0, rms = 0;
  int views = 0;
};

// cv::calibrateCamera with our model: fx, fy, cx, cy, k1.
OpencvFit CalibrateOpencv(const std::vector<std::vector<cv::Point3f>>& object,
                          const std::vector<std::vector<cv::Point2f>>& image, cv::Size size) {
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
  OpencvFit f;
  f.rms = cv::calibrateCamera(object, image, size, K, dist, rvecs, tvecs, flags);
  f.fx = K.at<double>(0, 0);
  f.fy = K.at<double>(1, 1);
  f.views = static_cast<int>(object.size());
  return f;
}

std::vector<cv::Point3f> BoardPoints() {
  std::vector<cv::Point3f> p;
  for (int r = 0; r < kRows; ++r)
    for (int c = 0; c < kCols; ++c)
      p.emplace_back(static_cast<float>(c * kSquareUm), static_cast<float>(r * kSquareUm), 0.f);
  return p;
}

nlohmann::json RunSet(const std::string& set, bool smoke) {
  const calibration::PatternSpec pattern{kCols, kRows, kSquareUm};
  calibration::DetectOptions det;
  std::vector<calibration::ViewObservation> ours;
  std::vector<std::vector<cv::Point3f>> obj_same, obj_cv;
  std::vector<std::vector<cv::Point2f>> img_same, img_cv;
  cv::Size size;
  int files = 0;
  std::vector<std::string> refused;
  for (int i = 1; i <= 14; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "/%s%02d.jpg", set.c_str(), i);
    const std::string path = OpencvDataDir() + name;
    if (!std::filesystem::exists(path)) continue;  // the set has no 10
    ++files;
    const cv::Mat img = LoadGrey(path);
    size = img.size();
    auto v = calibration::DetectChessboard(img, {pattern}, det, 0, name + 1);
    if (v.ok()) {
      ours.push_back(*v);
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> p;
      for (size_t k = 0; k < v->image_px.size(); ++k) {
        o.emplace_back(static_cast<float>(v->object_um[k].x()), static_cast<float>(v->object_um[k].y()), 0.f);
        p.emplace_back(static_cast<float>(v->image_px[k].x()), static_cast<float>(v->image_px[k].y()));
      }
      obj_same.push_back(o);
      img_same.push_back(p);
    } else {
      refused.push_back(v.status().message());  // names the view
    }
    std::vector<cv::Point2f> corners;
    if (cv::findChessboardCorners(img, {kCols, kRows}, corners,
                                  cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      cv::cornerSubPix(img, corners, {11, 11}, {-1, -1},
                       cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
      obj_cv.push_back(BoardPoints());
      img_cv.push_back(corners);
    }
    if (smoke && ours.size() >= 4 && obj_cv.size() >= 4) break;
  }
  SEMVS_THROW_UNLESS(ours.size() >= 3 && obj_cv.size() >= 3, "chessboards '" << set << "': too few views detected");
  calibration::CalibrationOptions co;
  co.model = calibration::ProjectionModel::kPerspective;
  co.distortion.radial = true;
  auto r = calibration::Calibrate(ours, co);
  SEMVS_THROW_UNLESS(r.ok(), "our calibration on '" << set << "': " << r.status().ToString());
  const OpencvFit same = CalibrateOpencv(obj_same, img_same, size);
  const OpencvFit own = CalibrateOpencv(obj_cv, img_cv, size);
  const double fx = r->intrinsics.px, fy = r->intrinsics.py;
  auto rel = [](double a, double b) { return std::abs(a / b - 1.0); };
  return {{"set", "opencv-doc " + set + "*.jpg"},
          {"images", files},
          {"model", "perspective, fx fy u0 v0 k1 (OpenCV: CALIB_FIX_K2|K3, ZERO_TANGENT_DIST)"},
          {"views_ours", ours.size()},
          {"views_opencv", obj_cv.size()},
          {"refused_ours", refused},
          {"fx_px", fx},
          {"fy_px", fy},
          {"rms_px", r->rms_px},
          {"opencv_same_detections", {{"fx_px", same.fx}, {"fy_px", same.fy}, {"rms_px", same.rms}}},
          {"fx_rel_diff_same_detections", rel(fx, same.fx)},
          {"fy_rel_diff_same_detections", rel(fy, same.fy)},
          {"opencv_own_detections", {{"fx_px", own.fx}, {"fy_px", own.fy}, {"rms_px", own.rms}, {"views", own.views}}},
          {"fx_rel_diff_own_detections", rel(fx, own.fx)},
          {"fy_rel_diff_own_detections", rel(fy, own.fy)},
          {"solve_ms", r->solve_ms}};
}

}  // namespace

nlohmann::json RunCalibrationCases(const RealOptions& options) {
  nlohmann::json out = nlohmann::json::array();
  out.push_back(RunSet("left", options.smoke));
  if (!options.smoke) out.push_back(RunSet("right", false));
  return out;
}

}  // namespace semvs::bench_real
