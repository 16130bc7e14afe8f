#include "semvs/servo/kinematic_stage.h"

#include <cmath>

namespace semvs::servo {

Eigen::Isometry3d StageTPlate(const Pose6& q, const Eigen::Vector3d& pivot_o_um) {
  const Eigen::Isometry3d Tq = q.ToIsometry();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Tq.linear();
  T.translation() = Tq.translation() + pivot_o_um - Tq.linear() * pivot_o_um;
  return T;
}

Pose6 StagePoseFromPlate(const Eigen::Isometry3d& F_T_o, const Eigen::Vector3d& pivot_o_um) {
  // F_T_o x = R x + (t + pivot - R pivot)  =>  t = T - pivot + R pivot.
  Eigen::Isometry3d Tq = F_T_o;
  Tq.translation() = F_T_o.translation() - pivot_o_um + F_T_o.linear() * pivot_o_um;
  return Pose6::FromIsometry(Tq);
}

Pose6 ApplyTwist(const Pose6& q, const Twist6& twist, double dt_s, const Eigen::Vector3d& pivot_o_um,
                 const Eigen::Vector3d& ref_o_um) {
  const Eigen::Isometry3d F_T_o = StageTPlate(q, pivot_o_um);
  const Eigen::Vector3d r = F_T_o * ref_o_um;
  const Eigen::Isometry3d step =
      Eigen::Translation3d(r) * IntegrateTwist(twist, dt_s) * Eigen::Translation3d(-r);
  return StagePoseFromPlate(step * F_T_o, pivot_o_um);
}

Pose6 PoseDifference(const Pose6& a, const Pose6& b) {
  auto wrap = [](double x) { return std::remainder(x, 2 * 3.14159265358979323846); };
  return {a.x_um - b.x_um, a.y_um - b.y_um, a.z_um - b.z_um, wrap(a.rx_rad - b.rx_rad), wrap(a.ry_rad - b.ry_rad),
          wrap(a.rz_rad - b.rz_rad)};
}

}  // namespace semvs::servo
