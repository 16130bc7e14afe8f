#pragma once
// 6-DoF poses and twists shared by every core.
// Units: micrometres and radians. Rotation convention: fixed-axis X-Y-Z,
// R = Rz(rz) * Ry(ry) * Rx(rx) (the SmarPod's convention). Transforms are named
// after their frames, a_T_b maps coordinates in b to coordinates in a.
#include <Eigen/Geometry>
#include <array>
#include <string>

namespace semvs {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct Pose6 {
  double x_um = 0, y_um = 0, z_um = 0;
  double rx_rad = 0, ry_rad = 0, rz_rad = 0;

  Vector6d AsVector() const;  // (x, y, z, rx, ry, rz)
  static Pose6 FromVector(const Vector6d& v);
  Eigen::Isometry3d ToIsometry() const;
  static Pose6 FromIsometry(const Eigen::Isometry3d& T);
  // Parse "x_um,y_um,z_um,rx_deg,ry_deg,rz_deg" (the CLI form); throws InputError.
  static Pose6 ParseCliDegrees(const std::string& text);
  std::string ToStringDegrees() const;
  bool AllFinite() const;
};

// Twist (v; w): linear µm/s then angular rad/s, or a velocity-free increment.
using Twist6 = Vector6d;

// Twist transform (eq. 5.9 style) from frame b to frame a:
// V_a = [R, [t]x R; 0, R] V_b for a_T_b = (R, t).
Matrix6d TwistTransform(const Eigen::Isometry3d& a_T_b);

// Pose increment for a constant twist over dt (first-order exponential map,
// exact for the rotation part via angle-axis).
Eigen::Isometry3d IntegrateTwist(const Twist6& twist, double dt_s);

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

}  // namespace semvs
