#include "semvs/calibration/sim_capture.h"

#include <chrono>
#include <cmath>

#include "semvs/imaging/samples.h"

namespace semvs::calibration {

bool SimCaptureOptions::IsValid(std::string* why) const {
  if (views < 1 || views > 12) {
    if (why) *why = "views must be in [1, 12]";
    return false;
  }
  if (!(rz_span_deg > 0 && rz_span_deg <= 90)) {
    if (why) *why = "rz_span_deg must be in (0, 90]";
    return false;
  }
  return detect.IsValid(why) && field.IsValid(why);
}

std::vector<RigFieldSpec> RigFields(const sim::Scenario& scenario) {
  std::vector<RigFieldSpec> out;
  if (!scenario.sample) return out;
  for (const auto& f : scenario.sample->rig_fields())
    out.push_back({f.square_um, f.squares_x, f.squares_y, f.centre_x_um, f.centre_y_um});
  return out;
}

namespace {
double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Result<SimCapture> CaptureRigViews(const sim::Microscope& microscope, const sim::ColumnState& column,
                                   const SimCaptureOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("capture options: " + why);
  if (!column.IsValid(&why)) return InvalidInput("column: " + why);
  const auto fields = RigFields(microscope.scenario());
  if (fields.empty())
    return InvalidInput("scenario '" + microscope.scenario().name + "' has no calibration rig (sample kind " +
                        "chessboard_rig)");
  SimCapture cap;
  cap.truth_px_per_um = column.PixelsPerUm();
  // The magnification setting gives the nominal pixel size used to pick the
  // field; the calibration then measures the true one.
  auto field = ChooseRigField(fields, cap.truth_px_per_um, column.width, column.height, options.field);
  if (!field.ok()) return field.status();
  cap.field = field.value();
  cap.stage_poses = RigStagePoses(cap.field, options.views, options.rz_span_deg);
  // Detection minimum: a quarter of the field's corners may be cut off.
  const PatternSpec full = cap.field.Pattern();
  const PatternSpec minimum{std::max(3, full.cols - 3), std::max(3, full.rows - 2), full.square_um};
  double noise_ss = 0;
  int noise_n = 0;
  for (size_t i = 0; i < cap.stage_poses.size(); ++i) {
    auto t0 = std::chrono::steady_clock::now();
    const uint64_t seed = options.seed * 1000003ull + i;
    const sim::SimImage img = options.noise_free ? microscope.RenderNoiseFree(cap.stage_poses[i], column)
                                                 : microscope.Render(cap.stage_poses[i], column, seed);
    cap.render_ms += Ms(t0);
    t0 = std::chrono::steady_clock::now();
    const std::string name = "pose " + std::to_string(i) + " (" + cap.stage_poses[i].ToStringDegrees() + ")";
    // The whole field first, then whatever part of it is visible.
    auto obs = DetectChessboard(img.frame.image, {full}, options.detect, cap.truth_px_per_um, name);
    if (!obs.ok()) obs = DetectChessboard(img.frame.image, {minimum}, options.detect, cap.truth_px_per_um, name);
    cap.detect_ms += Ms(t0);
    if (!obs.ok()) {
      cap.rejected.push_back(obs.status().message());
      continue;
    }
    ViewObservation v = std::move(obs).value();
    v.pattern.square_um = full.square_um;
    if (options.measure_corner_noise && !options.noise_free) {
      const sim::SimImage clean = microscope.RenderNoiseFree(cap.stage_poses[i], column);
      auto ref = DetectChessboard(clean.frame.image, {full}, options.detect, cap.truth_px_per_um, name);
      if (!ref.ok()) ref = DetectChessboard(clean.frame.image, {minimum}, options.detect, cap.truth_px_per_um, name);
      if (ref.ok() && ref->image_px.size() == v.image_px.size()) {
        for (size_t k = 0; k < v.image_px.size(); ++k) {
          // Same grid, possibly listed from another corner: match by nearest.
          double best = 1e300;
          for (const auto& q : ref->image_px) best = std::min(best, (q - v.image_px[k]).squaredNorm());
          if (best < 4.0) {
            noise_ss += best;
            noise_n += 2;
          }
        }
      }
    }
    cap.views.push_back(std::move(v));
  }
  if (noise_n > 0) cap.corner_noise_px = std::sqrt(noise_ss / noise_n);
  return cap;
}

}  // namespace semvs::calibration
