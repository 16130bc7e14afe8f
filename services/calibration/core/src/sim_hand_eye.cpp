#include "semvs/calibration/sim_hand_eye.h"

#include <chrono>

namespace semvs::calibration {
namespace {
double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

bool HandEyeCaptureOptions::IsValid(std::string* why) const {
  if (!(xy_move_px > 0) || !(z_move_px > 0)) {
    if (why) *why = "xy_move_px and z_move_px must be > 0";
    return false;
  }
  return registration.IsValid(why);
}

void HandEyeMoveLengths(const HandEyeCaptureOptions& options, double nominal_px_per_um, double* xy_um,
                        double* z_um) {
  *xy_um = options.xy_move_px / nominal_px_per_um;
  *z_um = options.z_move_px / nominal_px_per_um;
}

Result<HandEyeCapture> CaptureHandEyeMoves(const sim::Microscope& microscope, const sim::ColumnState& column,
                                           const Pose6& base_pose, const HandEyeCaptureOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("hand-eye capture options: " + why);
  if (!column.IsValid(&why)) return InvalidInput("column: " + why);
  HandEyeCapture cap;
  cap.nominal_px_per_um = column.PixelsPerUm();
  HandEyeMoveLengths(options, cap.nominal_px_per_um, &cap.xy_move_um, &cap.z_move_um);
  auto render = [&](const Pose6& q, uint64_t i) {
    const auto t0 = std::chrono::steady_clock::now();
    sim::SimImage img = options.noise_free ? microscope.RenderNoiseFree(q, column)
                                           : microscope.Render(q, column, options.seed * 1000003ull + i);
    cap.render_ms += Ms(t0);
    return img.frame.image;
  };
  const cv::Mat base = render(base_pose, 0);
  const auto set = HandEyeMoveSet(cap.xy_move_um, cap.z_move_um);
  for (size_t i = 0; i < set.size(); ++i) {
    Pose6 q = base_pose;
    q.x_um += set[i].x();
    q.y_um += set[i].y();
    q.z_um += set[i].z();
    const cv::Mat img = render(q, i + 1);
    const auto t0 = std::chrono::steady_clock::now();
    auto reg = RegisterTranslation(base, img, options.registration);
    cap.register_ms += Ms(t0);
    const std::string name = "move " + std::to_string(i) + " (" + std::to_string(set[i].x()) + ", " +
                             std::to_string(set[i].y()) + ", " + std::to_string(set[i].z()) + ") um";
    if (!reg.ok()) {
      cap.rejected.push_back(name + ": " + reg.status().message());
      continue;
    }
    cap.moves.push_back({set[i], reg->shift_px, name});
  }
  return cap;
}

}  // namespace semvs::calibration
