#include "semvs/calibration/rig.h"

#include <cmath>

#include "semvs/calibration/synthetic.h"

namespace semvs::calibration {

bool FieldChoiceOptions::IsValid(std::string* why) const {
  if (!(min_square_px > 0)) {
    if (why) *why = "min_square_px must be > 0";
    return false;
  }
  if (!(max_fill > 0 && max_fill <= 1)) {
    if (why) *why = "max_fill must be in (0, 1]";
    return false;
  }
  return true;
}

Result<RigFieldSpec> ChooseRigField(const std::vector<RigFieldSpec>& fields, double px_per_um, int width,
                                    int height, const FieldChoiceOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("field choice: " + why);
  if (fields.empty()) return InvalidInput("the rig has no chessboard field");
  if (!(px_per_um > 0) || width <= 0 || height <= 0) return InvalidInput("field choice: bad frame geometry");
  const double room_px = options.max_fill * std::min(width, height);
  const RigFieldSpec* best_fit = nullptr;
  const RigFieldSpec* smallest_ok = nullptr;
  for (const auto& f : fields) {
    const double square_px = f.square_um * px_per_um;
    if (square_px < options.min_square_px) continue;
    const double diag_px = std::hypot(f.squares_x, f.squares_y) * square_px;
    if (diag_px <= room_px && (!best_fit || f.square_um > best_fit->square_um)) best_fit = &f;
    if (!smallest_ok || f.square_um < smallest_ok->square_um) smallest_ok = &f;
  }
  if (best_fit) return *best_fit;
  if (smallest_ok) return *smallest_ok;
  return Refused("no rig field has squares of at least " + std::to_string(options.min_square_px) +
                 " px at " + std::to_string(px_per_um) + " px/µm");
}

std::vector<Pose6> RigStagePoses(const RigFieldSpec& field, int n, double rz_span_deg) {
  std::vector<Pose6> out;
  for (const Pose6& o : ThesisPoseSet(n, rz_span_deg)) {
    // F_T_o = Trans(t) R: the field centre c maps to t + R c = 0.
    Pose6 q = o;
    const Eigen::Vector3d t = -(o.ToIsometry().linear() * Eigen::Vector3d(field.centre_x_um, field.centre_y_um, 0));
    q.x_um = t.x();
    q.y_um = t.y();
    q.z_um = t.z();
    out.push_back(q);
  }
  return out;
}

}  // namespace semvs::calibration
