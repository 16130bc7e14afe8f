#include "semvs/calibration/pattern.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace semvs::calibration {

bool PatternSpec::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (cols < 2 || rows < 2) return fail("a chessboard needs at least 2x2 inner corners");
  if (cols > 200 || rows > 200) return fail("more than 200 inner corners per side");
  if (!(square_um > 0) || !std::isfinite(square_um)) return fail("square size must be > 0 µm");
  return true;
}

Result<PatternSpec> PatternSpec::Parse(const std::string& text) {
  // chessboard:COLSxROWS:SQUARE_UM
  const std::string kPrefix = "chessboard:";
  if (text.rfind(kPrefix, 0) != 0)
    return InvalidInput("pattern '" + text + "': expected chessboard:COLSxROWS:SQUARE_UM");
  PatternSpec spec;
  char x = 0, colon = 0;
  std::istringstream ss(text.substr(kPrefix.size()));
  std::string rest;
  if (!(ss >> spec.cols >> x >> spec.rows >> colon >> spec.square_um) || (x != 'x' && x != 'X') ||
      colon != ':' || (ss >> rest))
    return InvalidInput("pattern '" + text + "': expected chessboard:COLSxROWS:SQUARE_UM, e.g. chessboard:9x7:10");
  std::string why;
  if (!spec.IsValid(&why)) return InvalidInput("pattern '" + text + "': " + why);
  return spec;
}

std::string PatternSpec::ToString() const {
  char buf[96];
  std::snprintf(buf, sizeof buf, "chessboard:%dx%d:%g", cols, rows, square_um);
  return buf;
}

std::vector<Eigen::Vector3d> PatternSpec::ObjectPoints() const {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<size_t>(cols) * rows);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) pts.emplace_back(c * square_um, r * square_um, 0.0);
  return pts;
}

std::vector<PatternSpec> MultiScaleRig(int cols, int rows) {
  std::vector<PatternSpec> out;
  for (double s : {25.0, 10.0, 5.0, 2.0, 1.0}) out.push_back(PatternSpec{cols, rows, s});
  return out;
}

}  // namespace semvs::calibration
