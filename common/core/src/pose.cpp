#include "semvs/common/pose.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "semvs/common/check.h"

namespace semvs {

Vector6d Pose6::AsVector() const {
  Vector6d v;
  v << x_um, y_um, z_um, rx_rad, ry_rad, rz_rad;
  return v;
}

Pose6 Pose6::FromVector(const Vector6d& v) { return {v[0], v[1], v[2], v[3], v[4], v[5]}; }

Eigen::Isometry3d Pose6::ToIsometry() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(rz_rad, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(ry_rad, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rx_rad, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x_um, y_um, z_um);
  return T;
}

Pose6 Pose6::FromIsometry(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d R = T.linear();
  // R = Rz(c) Ry(b) Rx(a): R(2,0) = -sin b.
  const double b = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double a = std::atan2(R(2, 1), R(2, 2));
  const double c = std::atan2(R(1, 0), R(0, 0));
  const Eigen::Vector3d t = T.translation();
  return {t.x(), t.y(), t.z(), a, b, c};
}

Pose6 Pose6::ParseCliDegrees(const std::string& text) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      values.push_back(std::stod(item, &used));
      SEMVS_THROW_UNLESS(used == item.size(), "not a number: '" << item << "'");
    } catch (const std::logic_error&) {
      SEMVS_THROW_UNLESS(false, "not a number: '" << item << "' in pose '" << text << "'");
    }
  }
  SEMVS_THROW_UNLESS(values.size() == 6, "a pose is x_um,y_um,z_um,rx_deg,ry_deg,rz_deg (6 values), got "
                                             << values.size() << " in '" << text << "'");
  Pose6 p{values[0], values[1], values[2], values[3] * kDegToRad, values[4] * kDegToRad,
          values[5] * kDegToRad};
  SEMVS_THROW_UNLESS(p.AllFinite(), "pose values must be finite: '" << text << "'");
  return p;
}

std::string Pose6::ToStringDegrees() const {
  char buf[200];
  std::snprintf(buf, sizeof buf, "x %.4f um, y %.4f um, z %.4f um, rx %.5f deg, ry %.5f deg, rz %.5f deg",
                x_um, y_um, z_um, rx_rad * kRadToDeg, ry_rad * kRadToDeg, rz_rad * kRadToDeg);
  return buf;
}

bool Pose6::AllFinite() const { return AsVector().allFinite(); }

Matrix6d TwistTransform(const Eigen::Isometry3d& a_T_b) {
  const Eigen::Matrix3d R = a_T_b.linear();
  const Eigen::Vector3d t = a_T_b.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Matrix6d W = Matrix6d::Zero();
  W.topLeftCorner<3, 3>() = R;
  W.topRightCorner<3, 3>() = tx * R;
  W.bottomRightCorner<3, 3>() = R;
  return W;
}

Eigen::Isometry3d IntegrateTwist(const Twist6& twist, double dt_s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = twist.tail<3>() * dt_s;
  const double angle = w.norm();
  if (angle > 0) T.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  T.translation() = twist.head<3>() * dt_s;
  return T;
}

}  // namespace semvs
