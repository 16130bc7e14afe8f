#include "semvs/calibration/detect.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace semvs::calibration {

bool DetectOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (min_corners < 4) return fail("min_corners must be >= 4");
  if (subpix_window_px < 1) return fail("subpix_window_px must be >= 1");
  if (!(min_square_px > 0) || !(max_homography_rms_px > 0) || !(max_sharpness_px > 0))
    return fail("quality thresholds must be > 0");
  if (min_contrast < 0 || min_border_px < 0) return fail("min_contrast and min_border_px must be >= 0");
  return true;
}

namespace {

struct Grid {
  int cols = 0, rows = 0;
  std::vector<cv::Point2f> corners;  // row-major cols x rows
};

bool FindGrid(const cv::Mat& gray, const PatternSpec& spec, const DetectOptions& opt, Grid* grid) {
  const cv::Size size(spec.cols, spec.rows);
  std::vector<cv::Point2f> corners;
  cv::Mat meta;
  // Fast pass first (corners are refined by cornerSubPix afterwards), the
  // exhaustive search only when it finds nothing (3-4x slower).
  for (int extra : {0, int(cv::CALIB_CB_EXHAUSTIVE)}) {
    int flags = cv::CALIB_CB_NORMALIZE_IMAGE | extra;
    if (opt.allow_larger) flags |= cv::CALIB_CB_LARGER;
    corners.clear();
    if (cv::findChessboardCornersSB(gray, size, corners, flags, meta) && !corners.empty()) {
      grid->cols = opt.allow_larger && !meta.empty() ? meta.cols : spec.cols;
      grid->rows = opt.allow_larger && !meta.empty() ? meta.rows : spec.rows;
      if (static_cast<size_t>(grid->cols) * grid->rows == corners.size()) {
        grid->corners = std::move(corners);
        return true;
      }
    }
  }
  if (!opt.classic_fallback) return false;
  corners.clear();
  if (!cv::findChessboardCorners(gray, size, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return false;
  grid->cols = spec.cols;
  grid->rows = spec.rows;
  grid->corners = std::move(corners);
  return true;
}

// Sub-pixel refinement (gradient orthogonality, cv::cornerSubPix) with a
// window scaled to the squares: the sector-based detector alone leaves
// ~0.2 px errors on clean anti-aliased boards, ~0.04 px after this.
void RefineCorners(const cv::Mat& gray, double square_px, const DetectOptions& opt, Grid* grid) {
  const int half = std::clamp(static_cast<int>(0.3 * square_px), 2, opt.subpix_window_px);
  cv::cornerSubPix(gray, grid->corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
}

double MedianSpacingPx(const Grid& g) {
  std::vector<double> d;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const cv::Point2f& p = g.corners[r * g.cols + c];
      if (c + 1 < g.cols) d.push_back(cv::norm(g.corners[r * g.cols + c + 1] - p));
      if (r + 1 < g.rows) d.push_back(cv::norm(g.corners[(r + 1) * g.cols + c] - p));
    }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

}  // namespace

Result<ViewObservation> DetectChessboard(const cv::Mat& image, const std::vector<PatternSpec>& candidates,
                                         const DetectOptions& options, double nominal_px_per_um,
                                         const std::string& name) {
  const std::string who = name.empty() ? std::string("view") : name;
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("detect options: " + why);
  if (image.empty()) return InvalidInput(who + ": empty image");
  if (candidates.empty()) return InvalidInput(who + ": no pattern given");
  for (const auto& c : candidates)
    if (!c.IsValid(&why)) return InvalidInput(who + ": pattern " + c.ToString() + ": " + why);
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.depth() == CV_16U) {
    image.convertTo(gray, CV_8U, 1.0 / 256);
  } else {
    gray = image;
  }
  if (gray.type() != CV_8UC1) return InvalidInput(who + ": expected a mono8, mono16 or BGR image");

  // Candidates sharing a corner count are one detection; square size is chosen after.
  Grid grid;
  const PatternSpec* found = nullptr;
  for (const auto& c : candidates) {
    if (found && found->cols == c.cols && found->rows == c.rows) continue;
    if (FindGrid(gray, c, options, &grid)) {
      found = &c;
      break;
    }
  }
  if (!found) return Status(StatusCode::kNotFound, who + ": chessboard pattern not found");

  ViewQuality q;
  q.square_px = MedianSpacingPx(grid);
  RefineCorners(gray, q.square_px, options, &grid);
  PatternSpec chosen = *found;
  std::vector<const PatternSpec*> same_grid;
  for (const auto& c : candidates)
    if (c.cols == found->cols && c.rows == found->rows) same_grid.push_back(&c);
  if (same_grid.size() > 1) {
    if (!(nominal_px_per_um > 0))
      return InvalidInput(who + ": several pattern scales share this corner grid; a nominal pixel size "
                                "(px/µm) is needed to tell which one is visible");
    double best = 1e300;
    for (const PatternSpec* c : same_grid) {
      const double err = std::abs(std::log(q.square_px / (c->square_um * nominal_px_per_um)));
      if (err < best) {
        best = err;
        chosen = *c;
      }
    }
  }
  // The visible squares must have the size the nominal scale predicts (a
  // factor 1.5 either way): otherwise this is another field of a rig.
  if (nominal_px_per_um > 0) {
    const double expected_px = chosen.square_um * nominal_px_per_um;
    if (std::abs(std::log(q.square_px / expected_px)) > std::log(1.5))
      return Refused(who + ": squares of " + std::to_string(q.square_px) + " px, expected about " +
                     std::to_string(expected_px) + " px for " + std::to_string(chosen.square_um) +
                     " µm squares (another pattern in view?)");
  }
  chosen.cols = grid.cols;
  chosen.rows = grid.rows;

  ViewObservation obs;
  obs.name = who;
  obs.width = gray.cols;
  obs.height = gray.rows;
  obs.pattern = chosen;
  obs.object_um = chosen.ObjectPoints();
  obs.image_px.reserve(grid.corners.size());
  q.min_border_px = 1e300;
  std::vector<cv::Point2f> plane;
  for (size_t i = 0; i < grid.corners.size(); ++i) {
    const cv::Point2f& p = grid.corners[i];
    obs.image_px.emplace_back(p.x, p.y);
    plane.emplace_back(static_cast<float>(obs.object_um[i].x()), static_cast<float>(obs.object_um[i].y()));
    q.min_border_px = std::min({q.min_border_px, double(p.x), double(p.y), double(gray.cols - 1 - p.x),
                                double(gray.rows - 1 - p.y)});
  }

  // Quality checks: count, size, planar consistency, blur, contrast, border.
  const int n = static_cast<int>(grid.corners.size());
  if (n < options.min_corners)
    return Refused(who + ": only " + std::to_string(n) + " corners (need " + std::to_string(options.min_corners) + ")");
  if (q.square_px < options.min_square_px)
    return Refused(who + ": squares of " + std::to_string(q.square_px) + " px are too small (min " +
                   std::to_string(options.min_square_px) + ")");
  const cv::Mat H = cv::findHomography(plane, grid.corners, 0);
  if (H.empty()) return Refused(who + ": degenerate corner grid (no homography)");
  std::vector<cv::Point2f> back;
  cv::perspectiveTransform(plane, back, H);
  double ss = 0;
  for (int i = 0; i < n; ++i) ss += std::pow(cv::norm(back[i] - grid.corners[i]), 2);
  q.homography_rms_px = std::sqrt(ss / n);
  if (q.homography_rms_px > options.max_homography_rms_px)
    return Refused(who + ": corner grid inconsistent with a plane (homography rms " +
                   std::to_string(q.homography_rms_px) + " px)");
  const cv::Scalar sharp = cv::estimateChessboardSharpness(gray, cv::Size(grid.cols, grid.rows), grid.corners);
  // OpenCV reports 9999 when it cannot measure (some partial grids): no check then.
  const bool measurable = sharp[0] < 9999;
  q.sharpness_px = measurable ? sharp[0] : -1;
  q.contrast = measurable ? sharp[2] - sharp[1] : -1;
  if (measurable && q.sharpness_px > options.max_sharpness_px)
    return Refused(who + ": too blurred (edge width " + std::to_string(q.sharpness_px) + " px)");
  if (measurable && q.contrast < options.min_contrast)
    return Refused(who + ": contrast " + std::to_string(q.contrast) + " below " + std::to_string(options.min_contrast));
  if (q.min_border_px < options.min_border_px) return Refused(who + ": corners touch the image border");
  obs.quality = q;
  return obs;
}

}  // namespace semvs::calibration
