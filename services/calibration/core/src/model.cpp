#include "semvs/calibration/model.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace semvs::calibration {

const char* ToString(ProjectionModel model) {
  return model == ProjectionModel::kParallel ? "parallel" : "perspective";
}

Result<ProjectionModel> ParseProjectionModel(const std::string& text) {
  if (text == "parallel") return ProjectionModel::kParallel;
  if (text == "perspective") return ProjectionModel::kPerspective;
  return InvalidInput("model '" + text + "': expected parallel or perspective");
}

Result<DistortionTerms> DistortionTerms::Parse(const std::string& text) {
  DistortionTerms terms;
  if (text.empty() || text == "none") return terms;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "radial") {
      terms.radial = true;
    } else if (item == "skew") {
      terms.skew = true;
    } else if (item == "spiral") {
      terms.spiral = true;
    } else {
      return InvalidInput("distortion term '" + item + "': expected radial, skew or spiral");
    }
  }
  return terms;
}

std::string DistortionTerms::ToString() const {
  std::string out;
  auto add = [&out](const char* s) { out += out.empty() ? s : std::string(",") + s; };
  if (radial) add("radial");
  if (skew) add("skew");
  if (spiral) add("spiral");
  return out.empty() ? "none" : out;
}

const char* IntrinsicName(int index) {
  static const char* kNames[kNumIntrinsics] = {"px", "py", "u0", "v0", "k1", "skew", "s1", "s2"};
  return index >= 0 && index < kNumIntrinsics ? kNames[index] : "?";
}

std::array<double, kNumIntrinsics> Intrinsics::AsArray() const {
  return {px, py, u0, v0, k1, skew, s1, s2};
}

Intrinsics Intrinsics::FromArray(const double* xi) {
  Intrinsics out;
  out.px = xi[kPx];
  out.py = xi[kPy];
  out.u0 = xi[kU0];
  out.v0 = xi[kV0];
  out.k1 = xi[kK1];
  out.skew = xi[kSkew];
  out.s1 = xi[kS1];
  out.s2 = xi[kS2];
  return out;
}

bool Intrinsics::AllFinite() const {
  const auto a = AsArray();
  return std::all_of(a.begin(), a.end(), [](double v) { return std::isfinite(v); });
}

Eigen::Matrix<double, 2, kNumIntrinsics> IntrinsicsJacobian(const Intrinsics& xi, double x, double y) {
  const double r2 = x * x + y * y;
  const double spiral_x = x * x * y + y * y * y;  // ∂x_d/∂s1
  const double spiral_y = x * x * x + x * y * y;  // ∂y_d/∂s2
  const double xd = x + xi.k1 * x * r2 + xi.s1 * spiral_x;
  const double yd = y + xi.k1 * y * r2 + xi.s2 * spiral_y;
  Eigen::Matrix<double, 2, kNumIntrinsics> J = Eigen::Matrix<double, 2, kNumIntrinsics>::Zero();
  // u = u0 + p_x x_d + γ y_d
  J(0, kPx) = xd;
  J(0, kU0) = 1.0;
  J(0, kK1) = xi.px * x * r2 + xi.skew * y * r2;
  J(0, kSkew) = yd;
  J(0, kS1) = xi.px * spiral_x;
  J(0, kS2) = xi.skew * spiral_y;
  // v = v0 + p_y y_d
  J(1, kPy) = yd;
  J(1, kV0) = 1.0;
  J(1, kK1) = xi.py * y * r2;
  J(1, kS2) = xi.py * spiral_y;
  return J;
}

double MaxDistortionPx(ProjectionModel model, const Intrinsics& xi, int width, int height) {
  (void)model;  // the distortion acts on normalized coordinates for both models
  if (!(xi.px != 0 && xi.py != 0) || width <= 0 || height <= 0) return 0;
  const auto a = xi.AsArray();
  double worst = 0;
  constexpr int kSteps = 16;
  for (int i = 0; i <= kSteps; ++i) {
    for (int j = 0; j <= kSteps; ++j) {
      const double u = (width - 1) * i / double(kSteps);
      const double v = (height - 1) * j / double(kSteps);
      const double x = (u - xi.u0) / xi.px;
      const double y = (v - xi.v0) / xi.py;
      double uv[2];
      DistortAndScale(a.data(), x, y, uv);
      worst = std::max(worst, std::hypot(uv[0] - u, uv[1] - v));
    }
  }
  return worst;
}

}  // namespace semvs::calibration
