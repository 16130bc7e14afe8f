#pragma once
// The embedded SEM + stage simulator: the ground truth of every test and
// benchmark (see ../shared/brief/PHYSICS.md). It must never call the algorithms
// it is used to test (dfd, servo, autofocus, calibration, tracker).
//
// Geometry (all lengths in micrometres, angles in radians):
//  - Sample frame F_o: fixed to the stage's top plate; the sample surface is
//    z_o = h(x_o, y_o) (the height map), its texture a(x_o, y_o) in [0, 1].
//  - Stage frame F_F: the hexapod's base. The stage pose q (a Pose6) gives
//    F_T_o = Trans(q.t) * Trans(pivot) * R(q.r) * Trans(-pivot): rotations
//    act about the pivot point (default: the plate origin, on the sample surface).
//  - Camera frame F_c: origin at the pole piece, z along the beam towards the
//    sample, x to the image's right, y down. c_T_F (cM_F) is a configuration
//    value; by default the beam looks down the stage's -z axis and the stage
//    origin lies at Z_c = nominal working distance: X_c = x_F, Y_c = -y_F,
//    Z_c = W0 - z_F. Moving the stage +z brings the sample towards the column.
//  - Parallel projection (default): u = u0 + p_x X_c, v = v0 + p_y Y_c, with
//    p = k M (px/um), k scaled with the frame width (k = 0.00897 px/um/x at
//    1024 px wide, Zeiss AURIGA, thesis Table 2.3); u0, v0 at the image centre
//    ((w-1)/2, (h-1)/2).
//  - Perspective: u = u0 + f_px X_c / Z_c (and v likewise) with an effective
//    focal length chosen so that p = f_px / Z_c at the nominal distance.
//  - Defocus: the surface point at depth Z_c is blurred by a Gaussian of
//    sigma_um = sqrt(probe_um^2 + (0.5 * alpha * |Z_c - W|)^2), alpha = beam
//    half-angle = aperture_radius / W; depth of field D = 2 s / alpha (eq. 1.2)
//    with s = 1/p the pixel size on the sample.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/frame.h"
#include "semvs/common/pose.h"

namespace semvs::sim {

enum class Projection { kParallel, kPerspective };

// What the column is set to. Validated by IsValid; the service refuses
// commands that would make it invalid.
struct ColumnState {
  double magnification = 1000;
  double working_distance_mm = 10.0;   // focus distance W
  double dwell_time_us = 1.0;          // per pixel
  double probe_current_pa = 100;
  int frame_averaging = 1;
  int width = 512;
  int height = 512;
  Projection projection = Projection::kParallel;

  bool IsValid(std::string* why) const;
  double PixelsPerUm() const;          // p = k M at this width (parallel)
  double PixelSizeUm() const { return 1.0 / PixelsPerUm(); }
  double FrameTimeS() const;           // dwell x pixels x averaging + line flyback
};

// Options of the physics; defaults follow PHYSICS.md and the thesis.
struct PhysicsOptions {
  double k_px_per_um_per_x_at_1024 = 0.00897;
  double aperture_radius_um = 90;     // alpha = R_a / W ~ 9 mrad at 10 mm
  double probe_size_um = 0.0;         // in-focus probe (Gaussian sigma), um
  double nominal_wd_mm = 10.0;        // W0: where the stage origin sits
  // Noise
  // Mean detected SE count per pixel of full-scale signal = this * I * dwell
  // (x averaging). 10 gives a noise sigma of about 3.5 grey levels on a
  // mid-grey surface at the medium scan speed (3.3 us, 100 pA), the level of
  // Table 5.2's unfiltered Image-1 (3.375), and about 11 at the fast 0.25 us.
  double electrons_per_pa_us = 10.0;
  double detector_noise = 2.0;        // Gaussian sigma, grey levels (0..255)
  double line_correlation = 0.0;      // 0..1, horizontal AR(1) noise coefficient
  double brightness = 0.0, contrast = 1.0;  // grey = 255 * (offset + gain * signal)
  bool brightness_wander = false;     // slow gain/offset wander
  bool brightness_steps = false;      // sudden steps
  bool drift = false;                 // random walk + linear image drift
  bool wd_rotation_scale = false;     // small rotation/scale with WD (§6.4.3)
  bool edge_tilt_contrast = true;     // SE yield ~ 1/cos(theta) and edges
  double lens_hysteresis_um = 0.0;    // WD lag when reversing direction

  // Parameters of the switchable effects above (used only when switched on).
  double edge_gain = 0.5;                 // SE edge brightening per um^-1 of convexity
  double max_tilt_factor = 4.0;           // cap of the 1/cos(theta) yield
  double drift_rate_x_um_per_s = 0.002;   // linear image drift (on the sample)
  double drift_rate_y_um_per_s = -0.001;
  double drift_walk_um = 0.05;            // rms of the slow random walk
  double wander_gain = 0.03;              // rms relative gain wander
  double wander_offset = 0.02;            // rms offset wander (fraction of full scale)
  double wander_period_s = 60;            // typical period of the wander
  double step_interval_s = 30;            // brightness steps happen every this long
  double step_size = 0.08;                // rms of a step (relative gain and offset)
  double wd_rotation_rad_per_mm = 0.0017; // image rotation per mm of WD change (~0.1 deg)
  double wd_scale_per_mm = 0.004;         // relative image scale change per mm of WD

  // Render border: the frame is rendered with a margin so the defocus blur at
  // its edge sees the sample beyond it. Margin = blur_margin_sigmas x the
  // largest blur sigma found on a (blur_margin_grid + 1)^2 grid of rays, at
  // most max_blur_margin_px (a larger blur is cut at the border).
  int blur_margin_grid = 8;               // [1, 64]
  double blur_margin_sigmas = 3;          // (0, 10]
  int max_blur_margin_px = 48;            // [0, 512]

  bool IsValid(std::string* why) const;
};

class Sample;  // samples.h

// A scenario (deploy/scenarios/NAME.yaml): sample, column, physics, frame
// size, goal stage pose and the start offset from the goal.
struct Scenario {
  std::string name;
  std::string description;
  std::shared_ptr<const Sample> sample;
  ColumnState column;
  PhysicsOptions physics;
  Pose6 goal_pose;          // stage pose at the desired image
  Pose6 start_offset;       // start = goal + offset (per component)
  // LoadScenario sets DefaultCameraTStage(W0) (times camera_T_stage_error);
  // a Scenario built by hand must set it (Identity would put the sample at Z_c = 0).
  Eigen::Isometry3d camera_T_stage = Eigen::Isometry3d::Identity();  // truth cM_F
  Eigen::Vector3d pivot_um = Eigen::Vector3d::Zero();               // in the plate frame
  uint64_t seed = 1;
};

// Loads deploy/scenarios/NAME.yaml (or a path ending in .yaml); throws
// InputError with the reason on unknown names or bad fields.
Scenario LoadScenario(const std::string& name_or_path);
std::vector<std::string> ListScenarios();

// One rendered frame plus the truth behind it.
struct SimImage {
  Frame frame;              // mono8 image + metadata (stage_pose = truth)
  cv::Mat depth_um;         // CV_32F: Z_c of the surface point seen by each pixel
  cv::Mat sigma_px;         // CV_32F: defocus blur sigma per pixel
  cv::Mat signal;           // CV_32F: noise-free grey level (0..255, unclipped,
                            // before quantisation), for finite differences
};

// The default truth cM_F of the header comment: the beam looks down the
// stage's -z axis and the stage origin sits at Z_c = nominal WD
// (X_c = x_F, Y_c = -y_F, Z_c = W0 - z_F). LoadScenario uses it; set it on a
// Scenario you build by hand.
Eigen::Isometry3d DefaultCameraTStage(double nominal_wd_mm);

// Lens hysteresis (PHYSICS.md): the focus actually reached lags the commanded
// working distance by `hysteresis_um` / 2 in the direction of the last move.
// A pure step: the service keeps the state between commands.
struct LensHysteresisState {
  double effective_wd_mm = 0;
  int last_direction = 0;  // -1, 0, +1
};
LensHysteresisState StepLensHysteresis(double commanded_wd_mm, double hysteresis_um,
                                       const LensHysteresisState& state);

// The simulated microscope looking at a sample on the simulated stage.
// Deterministic: the same inputs and seed give the same bytes.
class Microscope {
 public:
  explicit Microscope(const Scenario& scenario);

  // Renders the sample at stage pose `stage_pose` with column `column`.
  // `seed` drives the noise (and drift/wander when on); `time_s` drives the
  // time-dependent effects (drift, wander).
  SimImage Render(const Pose6& stage_pose, const ColumnState& column, uint64_t seed,
                double time_s = 0) const;
  // Same geometry and blur, no noise and no time effects.
  SimImage RenderNoiseFree(const Pose6& stage_pose, const ColumnState& column) const;
  // A frame scanned while the stage moves (continuous servoing): the raster
  // takes FrameTimeS(), line y is written at time_s + (y + ½)/height × that,
  // when the stage is at pose_at(t − time_s). Rendered in `bands` horizontal
  // bands, each at the pose of its middle line, with the same noise seed (so
  // a stage at rest gives Render's bytes). frame.stage_pose is the pose at
  // scan start; depth_um/sigma_px/signal are stitched the same way.
  SimImage RenderDuringMotion(const std::function<Pose6(double)>& pose_at, const ColumnState& column, uint64_t seed,
                              double time_s = 0, int bands = 8) const;

  // Working distance (mm) that brings the sample surface point on the optical
  // axis into focus at this stage pose.
  double InFocusWorkingDistanceMm(const Pose6& stage_pose) const;
  double DepthOfFieldUm(const ColumnState& column) const;  // eq. 1.2
  // The image drift at time_s (physics.drift; zero when off), in camera-frame
  // um on the sample: a frame rendered at time_s shows the sample shifted by
  // this. For reporting the beam-relative error only (the truth).
  Eigen::Vector2d DriftUm(double time_s) const;
  // p = k M (px/um) with this scenario's physics k (ColumnState::PixelsPerUm
  // uses the default k).
  double PixelsPerUm(const ColumnState& column) const;
  // Defocus blur sigma (px) of a surface point at depth depth_um (eq. of the header).
  double DefocusSigmaPx(const ColumnState& column, double depth_um) const;
  const Scenario& scenario() const { return scenario_; }

 private:
  Scenario scenario_;
};

}  // namespace semvs::sim
