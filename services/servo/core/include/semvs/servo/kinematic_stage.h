#pragma once
// A kinematic stage for closed-loop simulation: the commanded twist is
// integrated exactly (no speed limits, no lag). The full stage model belongs
// to the stage service; this is only what the servo's own loop tests need.
//
// Stage pose q -> plate pose, as in sim.h:
//   F_T_o = Trans(q.t) * Trans(pivot) * R(q.r) * Trans(-pivot).
#include <Eigen/Geometry>

#include "semvs/common/pose.h"

namespace semvs::servo {

Eigen::Isometry3d StageTPlate(const Pose6& q, const Eigen::Vector3d& pivot_o_um);
Pose6 StagePoseFromPlate(const Eigen::Isometry3d& F_T_o, const Eigen::Vector3d& pivot_o_um);

// Moves the plate with `twist` (stage axes; v is the velocity of the plate
// point `ref_o_um`, w the angular velocity) held for dt_s:
//   F_T_o' = Trans(r) Exp(twist dt) Trans(-r) F_T_o,  r = F_T_o ref_o.
Pose6 ApplyTwist(const Pose6& q, const Twist6& twist, double dt_s, const Eigen::Vector3d& pivot_o_um,
                 const Eigen::Vector3d& ref_o_um);

// Per-component difference a - b (angles wrapped to (-pi, pi]).
Pose6 PoseDifference(const Pose6& a, const Pose6& b);

}  // namespace semvs::servo
