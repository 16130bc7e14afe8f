#pragma once
// Photometric (intensity-based) visual servoing, eye-to-hand, after thesis
// §3.2 and §5.1 (Collewet & Marchand's photometric servoing).
//
// Frames and signs (PHYSICS.md, sim.h):
//  - F_c camera: z along the beam towards the sample, x right, y down.
//  - F_F stage: the twist we output is the top plate's velocity, in stage
//    axes, expressed at a reference point P_ref near the sample surface
//    (default: the stage pivot on the plate surface): v = velocity of P_ref
//    (um/s), w = angular velocity (rad/s). Expressing it there keeps the
//    rotation columns decoupled from translation (PHYSICS.md, conditioning).
//  - camera_T_stage (cM_F) is the *estimate* the servo is given.
//
// The image motion of a sample point X (camera frame) under the object twist
// (v_c, w_c) at P_ref (camera frame X_r) is  dX/dt = v_c + w_c x (X - X_r).
// The eye-in-hand matrices of eq. 3.10 (perspective) and eq. 3.13 / 5.3
// (parallel) describe the *camera* moving; an object moving with (v, w) is the
// camera moving with -(v, w), which is the minus sign of eq. 5.9
// (J_I = -L_I cV_F FJ_n). Writing  dx/dt = W(x) dX/dt  with
//   parallel     W = [1 0 0; 0 1 0]                    (eq. 3.11)
//   perspective  W = (1/Z) [1 0 -x; 0 1 -y]            (eq. 3.6)
// and the luminance constancy  dI/dt = -grad(I) . dx/dt  (eq. 5.5, 5.6),
// each pixel's row of the image Jacobian in the camera twist is
//   J_c = -[ w^T , (d x w)^T ],  w = W^T grad(I),  d = X - X_r,
// i.e. -grad(I) L_x with L_x the object-motion form of eq. 3.10 / 3.13
// expressed at P_ref (Z in eq. 5.3 becomes the depth relative to P_ref, see
// ERRATA.md). With B = diag(c_R_F, c_R_F) (the rotation part of cV_F; the
// translation part is absorbed by expressing the twist at P_ref on both
// sides) the stage-frame Jacobian of eq. 5.9 is J = J_c B, and F J_n = I
// because the stage takes Cartesian twists.
//
// Gradients are in metric units: grey levels per um on the sample (parallel)
// or per unit of normalized image coordinate (perspective).
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semvs/common/frame.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::servo {

enum class ProjectionModel { kParallel, kPerspective };
enum class ControlLaw { kGaussNewton, kLevenbergMarquardt };
// Where the interaction matrix is evaluated (§3.2.1): at the desired image
// (computed once), at the current image, or the mean of both.
enum class JacobianAt { kDesired, kCurrent, kMean };

// DoF bits, in twist order (vx, vy, vz, wx, wy, wz) of the stage frame.
inline constexpr uint8_t kDofVx = 1u << 0, kDofVy = 1u << 1, kDofVz = 1u << 2, kDofWx = 1u << 3,
                         kDofWy = 1u << 4, kDofWz = 1u << 5;
inline constexpr uint8_t kDof5 = kDofVx | kDofVy | kDofWx | kDofWy | kDofWz;  // eq. 5.3
inline constexpr uint8_t kDof6 = kDof5 | kDofVz;                               // eq. 3.10
inline constexpr uint8_t kDofXyRz = kDofVx | kDofVy | kDofWz;

const char* ToString(ProjectionModel m);
const char* ToString(ControlLaw l);
const char* ToString(JacobianAt j);
// Parse "parallel|perspective", "gn|lm", "desired|current|mean"; false on unknown.
bool Parse(const std::string& s, ProjectionModel* out);
bool Parse(const std::string& s, ControlLaw* out);
bool Parse(const std::string& s, JacobianAt* out);
std::string DofMaskToString(uint8_t mask);  // e.g. "vx,vy,wx,wy,wz"

// Default cM_F of sim.h: X_c = x_F, Y_c = -y_F, Z_c = W0 - z_F.
Eigen::Isometry3d DefaultCameraTStage(double nominal_wd_mm = 10.0);

// What the feature and the interaction matrix need; baked into a DesiredImage.
struct FeatureOptions {
  ProjectionModel projection = ProjectionModel::kParallel;
  Eigen::Isometry3d camera_T_stage = DefaultCameraTStage();
  // P_ref in stage-frame coordinates at the desired pose (um). The default is
  // the stage origin, which sim.h puts on the pivot on the plate surface.
  Eigen::Vector3d reference_point_stage_um = Eigen::Vector3d::Zero();
  // Perspective only: effective focal length in pixels; 0 derives it from the
  // frame's pixel size at the reference depth (f = Z_ref / pixel_size).
  double focal_px = 0;
  int border_px = 10;        // pixels ignored at each image edge (>= 3)
  double blur_sigma_px = 1;  // Gaussian pre-filter of both images; 0 = none

  bool IsValid(std::string* why) const;
};

struct CoarseOptions {
  bool enabled = false;
  bool estimate_rotation = true;
  double max_rotation_rad = 15 * kDegToRad;  // theta_z search range (stage: about +-15 deg)
  double rotation_step_rad = 1 * kDegToRad;
  // Refuse (fall back to the fine servo) below this phase-correlation peak.
  // (The whitened peak falls with the overlap: 0.023 at a 30 % overlap and
  // 15 degrees on the synthetic texture, so the confidence below decides.)
  double min_response = 0.01;
  // Far starts (issue 16, §5.2.2: up to half the field): the correlations
  // are computed on zero-padded images (no wrap-around, shifts up to ±(1 −
  // min_overlap) of the field) with only a narrow border taper. The
  // confidence of an estimate is the ZNCC of the two images over their
  // overlap once aligned; refused below min_confidence or when the overlap
  // is below min_overlap (fraction of the frame area).
  double min_confidence = 0.3;
  double min_overlap = 0.15;
  // A coarse step is taken only while the estimate exceeds these.
  double trigger_shift_px = 2.0;
  double trigger_rotation_rad = 0.75 * kDegToRad;
  int max_steps = 3;
  int max_size_px = 256;  // images are downsampled to at most this (speed)

  bool IsValid(std::string* why) const;
};

// The control law (eq. 5.8, 5.10) and the loop; read at every step.
struct ServoOptions {
  static constexpr double kMaxGain = 100;  // 1/s
  static constexpr double kMaxMu = 1e6;
  ControlLaw law = ControlLaw::kLevenbergMarquardt;
  JacobianAt jacobian = JacobianAt::kDesired;
  double gain = 0.5;   // lambda (1/s)
  double mu = 1e-3;    // LM coefficient of eq. 5.10 (thesis: 1e-3 .. 1e-4)
  // 0 = default of the model: 5 DoF (parallel), 6 DoF (perspective).
  uint8_t dof_mask = 0;
  // Tikhonov floor on the scaled Hessian, relative to its largest eigenvalue
  // (parallel model; perspective_tikhonov_relative below): keeps an unobservable DoF (flat sample tilt) at zero velocity instead of
  // amplifying noise into it.
  // 1e-4: a DoF moving the image 100x less than a translation by the
  // characteristic length is damped by half (measured: the "flat" membrane's
  // tilt ran away at 1e-6; the relief membrane's tilt still converges).
  double tikhonov_relative = 1e-4;
  // A DoF is reported weakly observable when an eigenvector it dominates has
  // sqrt(lambda / lambda_max) below this (scaled Hessian, see ServoDiagnostics).
  double weak_dof_ratio = 0.05;
  // DoFs dominating an eigenvector below this ratio are held (zero velocity,
  // excluded from the solve): an unobservable DoF has no restoring force and
  // would random-walk (measured: flat-membrane tilt at ratio 0.002 drifted
  // tens of degrees). Relief-membrane tilt (ratio 0.04) is still servoed.
  double hold_dof_ratio = 0.01;
  // The same two floors under the perspective model (issue 16). There a tilt
  // moves the image to first order (keystone: a point at image radius r
  // shifts by ~ r^2 theta / Z), so its small eigenvalue is signal, not
  // the numerical residue of a flat sample seen in parallel projection; the
  // parallel floors above held it (optical 60x: tilt stayed at its 0.5 deg
  // start). Measured on thesis-optical-60x-tilt (512 px, semvs bench
  // position): tikhonov 1e-4 leaves 0.05 deg, 1e-5 0.0035 deg, 1e-6
  // 0.0034 deg; a hold ratio of 0 or 0.002 gives the same run.
  double perspective_tikhonov_relative = 1e-6;
  double perspective_hold_dof_ratio = 0.002;
  // A weak eigenvector's DoFs are those whose squared component exceeds this
  // share (unit eigenvector: the shares sum to 1; 0.25 = at most 4 DoFs per
  // eigenvector). In (0, 1).
  double weak_dof_share = 0.25;
  // Staged schedule (cf. §5.3.3's coarse-then-precise steps): weakly
  // observable DoFs are held until the others' commanded motion falls below
  // release_step_px per period; far from the goal their columns soak up the
  // in-plane mismatch (measured: relief-membrane tilt ran to -20 deg from the
  // §5.3.3 start at 512 px without it).
  // Released only once the error per pixel has also fallen below
  // release_error_fraction of the first fine step's: far outside the basin
  // the GN steps are small too, and releasing there let the tilt run away.
  bool staged_weak_dofs = true;
  double release_step_px = 0.3;
  double release_error_fraction = 0.5;
  double period_s = 1.0;  // loop period: coarse displacement -> velocity
  // Normalised intensities (thesis §5.2.4, issue 16): before the error, the
  // current image is mapped affinely onto the desired one's mean and
  // standard deviation over the used pixels, I' = mu* + (I - mu) sigma*/sigma,
  // so a detector gain/offset change (brightness wander, a sudden step) does
  // not enter e = I' - I*. The interaction matrix at the current image uses
  // the same scaling. Off: the raw e = I - I* of eq. 5.1.
  bool normalize_intensity = false;
  CoarseOptions coarse;

  bool IsValid(std::string* why) const;
};

// The desired image with everything that does not depend on the current
// image precomputed: the filtered intensities, the metric geometry of every
// pixel, the interaction matrix at the desired pose and its Hessian.
// Immutable once made; copies share the data.
class DesiredImage {
 public:
  // `depth_um` (optional, CV_32F, frame size): Z_c of the surface point seen
  // by each pixel at the desired pose. Without it the sample is taken planar
  // and fronto-parallel through P_ref. `mask` (optional, CV_8U, frame size):
  // non-zero pixels are used.
  static Result<DesiredImage> Make(const Frame& desired, const FeatureOptions& options,
                                   const cv::Mat& depth_um = cv::Mat(), const cv::Mat& mask = cv::Mat());

  int width() const;
  int height() const;
  uint64_t frame_seq() const;
  const FeatureOptions& options() const;
  int pixel_count() const;           // pixels used (border and mask applied)
  double pixels_per_um() const;      // at the reference depth
  double characteristic_length_um() const;  // half field of view, rotation scale
  Eigen::Vector3d reference_point_camera_um() const;
  // Interaction matrix at the desired pose in the stage twist, N x 6 (rows:
  // used pixels in row-major order; columns vx..wz). For tests and tools.
  Eigen::MatrixXd InteractionMatrix() const;
  Matrix6d Hessian() const;          // J*^T J* (all 6 DoFs)
  cv::Mat FilteredImage() const;     // CV_32F, full frame

  struct Data;
  const Data& data() const { return *data_; }

 private:
  explicit DesiredImage(std::shared_ptr<const Data> d) : data_(std::move(d)) {}
  std::shared_ptr<const Data> data_;
};

enum class ServoPhase { kFine, kCoarse };
const char* ToString(ServoPhase p);

// Explicit servo state carried from step to step (no hidden state).
struct ServoState {
  int iteration = 0;
  int coarse_steps = 0;
  bool coarse_done = false;
  bool weak_released = false;  // staged_weak_dofs: weak DoFs now servoed too
  double first_fine_error = 0; // error_mean_abs at the first fine step (0: none yet)
};

// Result of the coarse global alignment: current ~ desired rotated by
// `rotation_rad` about the image centre then shifted by `shift_px`.
struct CoarseEstimate {
  Eigen::Vector2d shift_px = Eigen::Vector2d::Zero();
  double rotation_rad = 0;
  double response = 0;  // phase-correlation peak (0..1)
  double confidence = 0;  // ZNCC of the aligned overlap (-1..1)
  double overlap = 0;     // overlap of the aligned images (fraction of the frame)
};

struct ServoDiagnostics {
  int n_pixels = 0;
  double error_mean_abs = 0;   // ||e||_1 / N, grey levels (thesis "per pixel")
  double error_rms = 0;        // sqrt(||e||^2 / N)
  double error_sq_sum = 0;     // ||e||^2
  // Of the Hessian of the controlled DoFs in scaled units (rotations times
  // the characteristic length, so every column is grey per um of motion),
  // descending; `singular_value_count` are valid.
  std::array<double, 6> singular_values{};
  int singular_value_count = 0;
  double condition_number = 0;       // of the (damped) matrix actually inverted
  double condition_number_raw = 0;   // of the undamped scaled Hessian
  uint8_t weak_dof_mask = 0;
  uint8_t held_dof_mask = 0;          // weak DoFs given zero velocity
};

struct ServoOutput {
  Status status;                  // not ok: twist is zero and must not be applied
  Twist6 twist = Twist6::Zero();  // stage frame, at P_ref; um/s and rad/s
  uint8_t dof_mask = 0;
  ServoPhase phase = ServoPhase::kFine;
  CoarseEstimate coarse;          // phase == kCoarse
  ServoDiagnostics diagnostics;
  ServoState next_state;
};

// Scratch memory reused across steps (no allocation per iteration once warm).
// Pass the same workspace to consecutive steps; it carries no semantic state.
struct ServoWorkspace {
  cv::Mat current_f, filtered;
  std::vector<float> error;
  Eigen::Matrix<float, Eigen::Dynamic, 6> block;
};

// One servo iteration (eq. 5.1, 5.8–5.10): error, interaction matrix as
// selected, control law, diagnostics. Frame size must match the desired.
ServoOutput ServoStep(const Frame& current, const DesiredImage& desired, const ServoOptions& options,
                      const ServoState& state, ServoWorkspace* workspace = nullptr);

// The coarse global alignment (phase correlation, polar spectrum for the
// rotation); refuses when the correlation peak is below min_response.
Result<CoarseEstimate> CoarseAlign(const cv::Mat& current, const cv::Mat& desired, const CoarseOptions& options);

// The stage-frame twist (at P_ref, over one `period_s`) that undoes a coarse
// estimate, using the desired image's geometry.
Twist6 CoarseTwist(const CoarseEstimate& estimate, const DesiredImage& desired, double period_s);

// Image Jacobian of a single image (its own gradients, the desired geometry)
// in the stage twist: N x 6. For tests (finite differences) and tools.
Eigen::MatrixXd InteractionMatrixOf(const cv::Mat& image, const DesiredImage& geometry);

}  // namespace semvs::servo
