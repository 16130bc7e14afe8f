#pragma once
// PositionIo in one process: the simulator's renderer as imaging, the servo,
// dfd (and tracker) cores as those services, and the stage core's motion
// model (semvs_stage_core: synchronised trapezoids, settling, velocity ramps
// with the watchdog, repeatability, resolution) as the stage. Time is
// simulated lab time: a scan takes the column's frame time, a move its
// profile plus settling, and the compute of the servo, dfd and the loop
// (wall-clock measured) passes as lab time too.
//
// The frame's stage pose is the stage's quantised readback at scan start,
// as semvs-imaging stamps it; nothing else of the simulator's truth reaches
// the loop.
#include <chrono>
#include <memory>
#include <optional>
#include <random>

#include "semvs/dfd/gradient.h"
#include "semvs/dfd/optics.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/photometric.h"
#include "semvs/stage/motion.h"
#include "semvs/supervisor/position_loop.h"

namespace semvs::tracker {
class TrackingSession;
}

namespace semvs::supervisor {

struct SimIoOptions {
  bool noise = true;
  bool normalize = false;             // G per unit grey-level variance; servo intensity matching
  bool use_depth = false;             // the servo gets the height map of the taught view
  bool coarse_available = true;       // SetServoCoarse(true) may enable it
  int dof_mask = 0;                   // 0: 5 DoF
  int motion_bands = 8;               // a frame scanned while moving: bands at their own time
  uint64_t seed = 1;
  bool pose_tracker = false;          // StartTracking is available (built with the tracker)
  // The desired image is scanned with this frame averaging (the column's
  // own, as a lab integrates frames at teach): its noise is frozen into
  // I* and biases every DoF whose signal is near the noise (optical tilt).
  int teach_frame_averaging = 1;
};

class SimIo final : public PositionIo {
 public:
  // The stage starts at rest at `start_pose` (stage coordinates).
  SimIo(const sim::Scenario& scenario, const sim::ColumnState& column, const Pose6& start_pose,
        const SimIoOptions& options);
  ~SimIo() override;

  // Teach: a frame at the current pose becomes the servo's desired image.
  Result<Teach> TeachHere(double depth_of_field_um);
  // The column's optics learned the way dfd's training sweep learns them
  // (LearnOpticsFromSweep): `frames` frames scanned at stage z offsets
  // −half_um..+half_um about the current pose, the stage brought back. Never
  // the scenario's aperture.
  Result<dfd::LearnedOptics> LearnOptics(double half_um, int frames);
  sim::ColumnState& column() { return column_; }
  Pose6 TruePose() const { return stage::ToPose(stage_.q); }  // for the report's errors only
  double sim_time_s() const { return sim_time_s_; }

  Result<Acquired> Acquire(const AcquireRequest& request) override;
  Result<Pose6> MoveRelative(const Pose6& delta) override;
  Status SendVelocity(const Twist6& twist, double watchdog_s) override;
  Result<Pose6> StagePose() override;
  StopReport StopStage(const std::string& reason) override;
  Status SetServoCoarse(bool on) override;
  Status StartTracking() override;
  void Publish(const LoopStatus&) override {}
  Status Check() override { return Status::Ok(); }
  double NowS() override;

 private:
  void ChargeCompute();               // wall time since the last io call passes as lab time
  void MarkWall() { wall_mark_ = std::chrono::steady_clock::now(); }
  void AdvanceTime(double dt_s);
  sim::SimImage Scan();
  double GOf(const cv::Mat& image, bool* ok, std::string* why);
  void ServoOn(const sim::SimImage& cur, Acquired* a);
  Pose6 Readback() const;

  sim::Scenario scenario_;
  sim::Microscope mic_;
  sim::ColumnState column_;
  SimIoOptions o_;
  stage::StageOptions stage_options_;
  stage::MotionState stage_;
  uint64_t command_id_ = 0;
  std::mt19937_64 rng_;
  double sim_time_s_ = 0;
  uint64_t frames_ = 0;
  std::chrono::steady_clock::time_point wall_mark_;
  servo::FeatureOptions features_;
  servo::ServoOptions servo_options_;
  std::optional<servo::DesiredImage> desired_;
  sim::SimImage desired_image_;
  servo::ServoState servo_state_;
  servo::ServoWorkspace servo_ws_;
  dfd::GradientOptions gradient_;
  dfd::GradientWorkspace gradient_ws_;
  std::unique_ptr<tracker::TrackingSession> session_;
};

}  // namespace semvs::supervisor
