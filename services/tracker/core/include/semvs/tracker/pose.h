#pragma once
// Pose of the tracked object from the tracked points (thesis §7.4.1,
// eq. 7.19-7.23): registration of the projected model points with the
// points tracked in the image, by Gauss-Newton with a Gaussian prior.
//
// Frames: the object frame F_o sits at the template centre on the sample
// surface, axes parallel to the camera's at the reference frame (when the
// template was cut). r = camera_T_object. The update is a right (body-frame)
// twist, i.e. expressed at the object origin on the surface: with the
// parallel model a twist expressed at the camera origin would couple the
// rotations with translations through Z ~ W (PHYSICS.md).
//
// Observability: with the parallel projection (eq. 7.23) the depth does not
// move the points at all and a tilt of a planar template only foreshortens
// it to second order. Those DoFs keep the prior (mean and std), so the
// reported covariance says honestly what the image could not tell. The depth
// estimate of the dfd models enters through that prior: it is the fusion of
// depth into the pose.
#include <array>
#include <vector>

#include <Eigen/Geometry>

#include "semvs/common/pose.h"
#include "semvs/common/status.h"
#include "semvs/tracker/warp.h"

namespace semvs::tracker {

enum class ProjectionModel { kParallel, kPerspective };

// Intrinsics from the calibration result (eq. 7.19's K): parallel p_x, p_y in
// px/um; perspective: focal lengths in px. u0, v0 in px.
struct CameraIntrinsics {
  ProjectionModel model = ProjectionModel::kParallel;
  double px = 0, py = 0;
  double u0 = 0, v0 = 0;
  bool IsValid(std::string* why) const;
  // Projects a camera-frame point (um) to pixels.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_camera_um) const;
};

struct PosePrior {
  Pose6 mean;          // of camera_T_object (x_um.. rz_rad)
  Vector6d std;        // per DoF; +inf = no prior
};

struct PoseOptions {
  int max_iterations = 20;
  double gain = 1.0;              // lambda of eq. 7.21
  double pixel_std_px = 0.05;     // noise of one tracked point coordinate
  double tolerance = 1e-10;       // on the squared norm of the update
  bool IsValid(std::string* why) const;
};

struct PoseEstimate {
  Pose6 camera_T_object;
  Matrix6d covariance;            // in the body twist coordinates (x, y, z, rx, ry, rz)
  Vector6d std;                   // sqrt of the covariance diagonal
  std::array<bool, 6> observable{};  // the image constrains this DoF beyond its prior
  double rms_px = 0;              // reprojection error
  int iterations = 0;
};

// Object points of template points x (template px): parallel X = x/p,
// perspective X = x Z_ref / f; all on the plane z_o = 0.
std::vector<Eigen::Vector3d> ObjectPoints(const std::vector<Eigen::Vector2d>& template_points_px,
                                          const CameraIntrinsics& intrinsics,
                                          double reference_depth_um);
// camera_T_object at the reference: template centre `centre_image_px` seen at
// depth reference_depth_um, no rotation.
Eigen::Isometry3d ReferenceObjectPose(const Eigen::Vector2d& centre_image_px,
                                      const CameraIntrinsics& intrinsics,
                                      double reference_depth_um);
// A 3x3 grid over a w x h template (corners, edge midpoints, centre).
std::vector<Eigen::Vector2d> TemplateGrid(int width_px, int height_px);

// Registration (eq. 7.20-7.21): minimises the reprojection error of the
// object points against the tracked image points plus the prior.
// InvalidInput on fewer than 3 points, sizes that differ, bad intrinsics.
Result<PoseEstimate> EstimatePose(const std::vector<Eigen::Vector3d>& object_points_um,
                                  const std::vector<Eigen::Vector2d>& image_points_px,
                                  const CameraIntrinsics& intrinsics, const PosePrior& prior,
                                  const PoseOptions& options = {});

// The stage pose implied by the object motion since the reference:
//   camera_T_object_now * camera_T_object_ref^-1 = C F_T_o(q) F_T_o(q_ref)^-1 C^-1,
// with F_T_o(q) = Trans(t) Trans(pivot) R Trans(-pivot) (sim.h) and C =
// camera_T_stage. Returns q.
Pose6 StagePoseFromObjectMotion(const Eigen::Isometry3d& camera_T_object_ref,
                                const Eigen::Isometry3d& camera_T_object_now,
                                const Eigen::Isometry3d& camera_T_stage,
                                const Eigen::Vector3d& pivot_um, const Pose6& stage_pose_ref);
// Inverse of the above for the depth prior: camera_T_object for a stage pose.
Eigen::Isometry3d ObjectPoseFromStagePose(const Eigen::Isometry3d& camera_T_object_ref,
                                          const Eigen::Isometry3d& camera_T_stage,
                                          const Eigen::Vector3d& pivot_um,
                                          const Pose6& stage_pose_ref, const Pose6& stage_pose);

}  // namespace semvs::tracker
