#pragma once
// Linear initialisation of the calibration (thesis §2.6: "a linear algorithm
// [Zhang, 2000] gives a first approximation").
#include <Eigen/Core>
#include <string>
#include <vector>

#include "semvs/calibration/model.h"
#include "semvs/calibration/pattern.h"
#include "semvs/common/status.h"

namespace semvs::calibration {

struct ViewPoseInit {
  Eigen::Vector3d angle_axis = Eigen::Vector3d::Zero();  // c_R_w, rad
  Eigen::Vector3d t_um = Eigen::Vector3d::Zero();        // c_t_w, µm
};

struct LinearInit {
  Intrinsics xi;
  std::vector<ViewPoseInit> poses;
  std::string method;  // which initialisation was used, and why
};

// Least-squares affine map (u, v) − centre = A (X, Y) + b of one view's
// planar pattern points; the exact model of a parallel projection (eq. 2.12)
// without distortion: A = diag(p_x, p_y) · (top-left 2x2 of c_R_w).
struct AffineFit {
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  double rms_px = 0;
};
AffineFit FitAffine(const ViewObservation& view, const Eigen::Vector2d& centre_px);

// Orthographic factorisation. With rows a1, a2 of A and q = 1/p², the
// orthonormality of c_R_w's rows gives per view
//   |a1|² q_x + |a2|² q_y − det(A)² (q_x q_y) = 1,
// linear in (q_x, q_y, w = q_x q_y); three or more views with different tilts
// determine it. Without enough tilt diversity (e.g. rotations about z only)
// it falls back to p_x = max |a1|, p_y = max |a2| (exact for untilted views).
// The pose's depth is set to 0: it is unobservable with this model.
Result<LinearInit> InitParallel(const std::vector<ViewObservation>& views);

// Zhang-style: plane-to-image homographies, principal point at the image
// centre, zero skew; each homography gives two linear constraints on
// (1/f_x², 1/f_y²) (the orthonormality of r1, r2). When the views are nearly
// affine (high magnification), f is not observable: the parallel
// initialisation is used with the pattern at `depth_guess_um` (f = p·Z).
Result<LinearInit> InitPerspective(const std::vector<ViewObservation>& views, double depth_guess_um);

}  // namespace semvs::calibration
