#pragma once
// One tracking run (thesis Fig. 7.9): the template tracker, the pose by
// registration (§7.4.1) and the depth from the dfd models (§7.4.2: sigma -> Z,
// G -> Z; §7.4.3: particle filter on G), fused into one stage-pose estimate
// with its uncertainty. A thin holder of explicit state used by the CLI, the
// benchmark and the service; the algorithms are the pure functions it calls.
#include <memory>
#include <optional>

#include "semvs/common/frame.h"
#include "semvs/dfd/depth.h"
#include "semvs/dfd/gradient.h"
#include "semvs/dfd/particle_filter.h"
#include "semvs/tracker/pose.h"
#include "semvs/tracker/template_tracker.h"

namespace semvs::tracker {

enum class DepthSource { kNone, kSigma, kGradient, kParticleFilter };
const char* ToString(DepthSource s);

struct SessionOptions {
  TrackerOptions tracker;
  PoseOptions pose;
  // From the latest calibration result; px/um (parallel) or focal px.
  CameraIntrinsics intrinsics;
  double reference_depth_um = 10000;   // Z_c of the template plane at the reference
  // Stage geometry, to express the estimate as a stage pose (sim.h conventions).
  Eigen::Isometry3d camera_T_stage = DefaultCameraTStage(10000);
  Eigen::Vector3d pivot_um = Eigen::Vector3d::Zero();
  // Priors of the DoFs the image hardly sees (parallel model): tilt.
  double tilt_prior_std_rad = 0.05;
  DepthSource depth_source = DepthSource::kParticleFilter;
  dfd::ParticleFilterOptions particle_filter;
  bool IsValid(std::string* why) const;

  // The simulator's default: beam down the stage's -z axis, stage origin at Z_c = W0.
  static Eigen::Isometry3d DefaultCameraTStage(double nominal_wd_um);
};

struct FrameEstimate {
  uint64_t frame_seq = 0;
  TrackResult track;
  bool pose_valid = false;
  Pose6 stage_pose;              // fused estimate (x, y, z, rx, ry, rz)
  Vector6d stage_std = Vector6d::Constant(std::numeric_limits<double>::infinity());
  double g_per_pixel = 0;        // gradient G on the tracked zone of the image (dfd, eq. 4.20)
  std::optional<double> z_sigma_um, z_gradient_um, z_particle_filter_um;
  double z_particle_filter_std_um = 0;
  double time_ms = 0;            // tracking + pose + depth
  double track_ms = 0;           // the template tracker alone
};

class TrackingSession {
 public:
  // reference: the frame the template is cut from (its stage_pose, when
  // known, is the reference pose of the estimates; else zero).
  static Result<TrackingSession> Create(const Frame& reference, const cv::Rect& roi,
                                        const SessionOptions& options);
  // Trained depth models (dfd::TrainDepthModel); without one no depth is estimated.
  Status SetDepthModel(const dfd::DepthModel& model);
  // Training sample for this frame at known z (uses the session's tracker on
  // a copy of the state; does not advance the track).
  Result<dfd::TrainingSample> MeasureForTraining(const Frame& frame, double z_um);

  // external_depth: (stage z, std) in um measured elsewhere (e.g. the dfd
  // service) for this frame; it replaces the session's own depth as the z prior.
  FrameEstimate Step(const Frame& frame,
                     const std::optional<std::pair<double, double>>& external_depth = std::nullopt);

  const TrackState& state() const { return state_; }
  const Template& tmpl() const { return *tmpl_; }
  const SessionOptions& options() const { return options_; }
  Pose6 reference_stage_pose() const { return stage_ref_; }

 private:
  TrackingSession() = default;
  double GradientOfZone(const cv::Mat& image, const Warp& warp);
  SessionOptions options_;
  std::shared_ptr<const Template> tmpl_;
  std::shared_ptr<Tracker> tracker_;
  std::shared_ptr<dfd::GradientWorkspace> gradient_ws_ = std::make_shared<dfd::GradientWorkspace>();
  TrackState state_;
  Pose6 stage_ref_;
  Eigen::Isometry3d object_ref_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector2d> grid_;
  std::vector<Eigen::Vector3d> object_points_;
  std::optional<dfd::DepthModel> depth_model_;
  std::optional<dfd::ParticleFilterState> pf_;
  double last_stamp_s_ = 0;
  bool have_stamp_ = false;
  Pose6 last_pose_;
};

}  // namespace semvs::tracker
