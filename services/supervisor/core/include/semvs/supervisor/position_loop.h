#pragma once
// The positioning loop (thesis ch. 5), the only one: DDS-free, driven through
// a narrow port, PositionIo. The service implements the port over DDS
// (service/position_io_dds.cpp), the in-process simulation with the renderer
// and the stage core (tools/sim/sim_io.cpp); `semvs bench position`,
// `semvs position-sim` and the service therefore run this same code.
//
// One iteration: acquire a frame with the servo's output and G for it →
// MakeObservation → HybridStep → step mode: a relative move, waited until
// settled; continuous mode: a velocity (ContinuousVelocity) with its watchdog,
// nothing waits. Coarse alignment is switched on at the servo only once the
// law has left the depth stage; the pose law starts the tracker then too.
// On every exit path (done, abort, a lost service, any error) the stage is
// stopped through PositionIo::StopStage before RunPosition returns.
//
// Units: µm, rad, seconds; a step is a displacement in the stage's
// coordinates (x, y, z, rx, ry, rz), applied as a relative move.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/pose.h"
#include "semvs/common/status.h"
#include "semvs/supervisor/hybrid.h"
#include "semvs/supervisor/iteration_record.h"

namespace semvs::supervisor {

enum class Mode { kStep, kContinuous };
bool ParseMode(const std::string& text, Mode* mode);
const char* ToString(Mode m);

// hybrid: the five in-plane/tilt DoFs by intensity (the servo's twist);
// pose: x, y, θz from the tracker's pose estimate (PoseLawStep), tilt held.
enum class Law { kHybrid, kPose };
bool ParseLaw(const std::string& text, Law* law);
const char* ToString(Law l);

// Which step the servo took on a frame (its schedule).
enum class ServoPhase { kFine, kCoarse };

// The servo's output for one frame, as the loop reads it.
struct ServoReading {
  bool ok = false;                    // not ok: the twist must not be applied
  Twist6 twist = Twist6::Zero();      // µm/s, rad/s; × period_s is the step
  double period_s = 1.0;              // the servo's loop period (its twist's time base)
  ServoPhase phase = ServoPhase::kFine;
  uint8_t held_dof_mask = 0;          // weakly observable DoFs held at zero velocity
  bool dofs_pending = false;          // held DoFs it will release once the others settle
  double error_mean_abs = 0;          // intensity error per pixel
  double condition_number = 0;
  double frame_path_ms = 0;           // transport imaging → servo (service only)
  double compute_ms = 0;              // the servo's own processing of the frame
};

struct TrackReading {
  bool ok = false;
  Pose6 pose;                         // stage coordinates, goal-relative frame of the teach
};

// One acquisition: the frame and the analyses of it.
struct Acquired {
  uint64_t frame_seq = 0;
  cv::Mat image;                      // 8-bit grey
  std::optional<Pose6> stage_pose;    // the stage readback stamped on the frame (scan start)
  double scan_s = 0;                  // the frame's scan time (continuous mode: the image shows mid-scan)
  bool g_ok = false;
  double g = 0;                       // gradient feature per pixel
  std::string g_message;              // why G is missing
  ServoReading servo;                 // when asked with_servo
  TrackReading track;                 // when asked with_tracker
  double acquire_ms = 0, servo_ms = 0, dfd_ms = 0;
  double dfd_compute_ms = 0;          // the G estimator's own processing of the frame
  // When the frame was published (imaging's header stamp), on the io's clock
  // (NowS); < 0: unknown. The loop measures frame → stage command from it.
  double frame_stamp_s = -1;
  double frame_receipt_ms = 0;        // frame published → received by the loop's io (transport; service only)
};

struct AcquireRequest {
  // Step mode: the pose the stage settled at; a frame stamped elsewhere
  // (scanned before the settled state reached imaging) is taken again.
  std::optional<Pose6> expected_pose;
  bool with_servo = true;
  bool with_tracker = false;
};

struct StopReport {
  double halt_ms = -1;                // until the stage reported rest; −1: no state after the stop
  std::optional<Pose6> rest;          // where it came to rest
};
// "stage stopped in N ms (its state after the stop)" or the lost-stage text.
std::string HaltText(const StopReport& r);

// What the loop publishes once per iteration (and at phase changes).
struct LoopStatus {
  std::string phase;                  // "move-to-start", a Stage name, "done"
  int iteration = 0;
  const IterationRecord* record = nullptr;  // null outside iterations
  std::string message;
};

// The port. Every call may fail; a failure ends the run (stage stopped).
// Check() returns kCancelled for an abort, another error for a lost service.
class PositionIo {
 public:
  virtual ~PositionIo() = default;
  virtual Result<Acquired> Acquire(const AcquireRequest& request) = 0;
  // A point-to-point relative move (coordinates); returns the settled pose.
  virtual Result<Pose6> MoveRelative(const Pose6& delta) = 0;
  // One velocity command (replaces the last): stage twist, watchdog (s).
  virtual Status SendVelocity(const Twist6& twist, double watchdog_s) = 0;
  // The stage's latest pose (at most one state period old).
  virtual Result<Pose6> StagePose() = 0;
  // Zero velocity if one was streaming, then stop; never refused.
  virtual StopReport StopStage(const std::string& reason) = 0;
  // The servo's coarse alignment on/off (restarts the servo's state).
  virtual Status SetServoCoarse(bool on) = 0;
  // The tracker's template from the taught view (pose law).
  virtual Status StartTracking() = 0;
  virtual void Publish(const LoopStatus& status) = 0;
  virtual Status Check() = 0;
  // The io's clock (s): wall time in the service, simulated lab time in the sim.
  virtual double NowS() = 0;
};

// The loop's options. `hybrid.depth_of_field_um` and `g_peak_offset_um` are
// taken from the Teach.
struct PositionOptions {
  Mode mode = Mode::kStep;
  Law law = Law::kHybrid;
  bool coarse = false;                // the servo's coarse alignment once z is found
  std::optional<Pose6> start_offset;  // move this far (relative) before the loop
  HybridOptions hybrid;
  // Continuous mode: aim each velocity at (frame pose + step) from where the
  // stage is when it is sent, not at the step from the frame.
  bool latency_compensation = true;
  // Per-coordinate rate limits (µm/s, rad/s): the command is scaled down,
  // direction kept, so that no coordinate exceeds its limit.
  Vector6d max_rates = (Vector6d() << 1000, 1000, 1000, 0.0873, 0.0873, 0.0873).finished();
  double velocity_timeout_periods = 3;  // watchdog = this × loop period ...
  double min_watchdog_s = 0.05;         // ... clamped to [min, max]
  double max_watchdog_s = 5.0;
  double period_smoothing = 0.3;        // exponential smoothing of the measured loop period
  double pose_gain = 0.8;               // pose law: step = −gain × pose error
  int snapshot_every = -1;              // |I − I*| images: −1 log-spaced, 0 none, N every N

  bool IsValid(std::string* why) const;
};

struct Teach {
  cv::Mat desired;                    // 8-bit grey
  double g_desired = 0;               // G* of the desired image
  double g_peak_offset_um = 0;        // MeasureGPeak
  double depth_of_field_um = 0;
  std::optional<Pose6> goal_pose;     // the stage readback at teach (pose law, error records)
};

struct StageVisit {
  Stage stage = Stage::kDepth;
  int first_iteration = 0;
};

struct RunSummary {
  Stage outcome = Stage::kDepth;
  bool converged = false;
  int iterations = 0;
  std::vector<StageVisit> stages;     // the stage sequence, in order (ends with the outcome)
  std::vector<IterationRecord> history;
  cv::Mat initial;
  std::vector<std::pair<int, cv::Mat>> error_images;  // (iteration, |I − I*|)
  std::optional<Pose6> final_pose;    // at rest (continuous) or the last frame's stamp
  std::optional<Pose6> final_error;   // final_pose − goal_pose when both are known
  double period_s = 0;                // continuous: the measured loop period
  StopReport rest;                    // continuous: the stop that ended the run
  double compute_ms_mean = 0;         // servo + dfd + supervisor per iteration
  static constexpr const char* kLoop = "semvs::supervisor::RunPosition";
};

// Runs the loop to convergence, divergence or the iteration limit. Errors
// (abort: kCancelled; a lost service; a refused command) come back with the
// stop's HaltText appended; the stage is stopped in every case.
Result<RunSummary> RunPosition(PositionIo& io, const PositionOptions& options, const Teach& teach);

// Teach-time G about the goal: z offsets −2h..2h (h = step_fraction × depth
// of field), `frames` frames each, then back to the goal.
struct GPeakOptions {
  double step_fraction = 0.15;        // z step of the sweep, fraction of the depth of field
  int frames = 2;                     // frames averaged at each z (one per pass, up and down)
  // A sweep whose frame mean grey level changed by more than this fraction
  // between consecutive frames mixed two brightnesses (a gain or offset
  // step: G per unit variance is not invariant to it) and is taken again,
  // up to `attempts` sweeps; the steadiest one is used.
  double max_brightness_change = 0.01;
  int attempts = 3;
  bool IsValid(std::string* why) const;
};
struct GPeak {
  bool measured = false;              // false: G could not be measured (why), the stage is back
  double offset_um = 0;               // where G peaks relative to the goal
  int sweeps = 0;                     // sweeps taken (> 1: a brightness change was seen)
  double brightness_change = 0;       // of the sweep used: max |Δ mean| / mean between frames
  std::string why;
};
// An io failure (abort, lost service, a refused move) is an error; a G that
// cannot be measured or fitted is GPeak{measured = false}.
Result<GPeak> MeasureGPeak(PositionIo& io, double depth_of_field_um, const GPeakOptions& options = {});

// --- pure helpers (unit-tested) ---

// Where the stage was at mid-scan: the frame's stamp (scan start) moved on by
// the coordinate rates in force for half the scan. The image shows this pose,
// so the step is from it (the frame's stamp alone leaves a period-2
// oscillation of the continuous loop: measured, with the stage core).
Pose6 MidScanPose(const Pose6& scan_start, const Vector6d& rates_in_force, double scan_s);

struct ObservationContext {
  Stage stage = Stage::kDepth;        // the law's stage before this frame
  Law law = Law::kHybrid;
  bool tracking = false;              // pose law: the tracker has its template
  double pose_gain = 0.8;
  std::optional<Pose6> goal_pose;     // pose law
  std::optional<double> z_measured_um;  // continuous: frame z − run-start z
};
// What the law sees of one acquisition. Pose law outside the depth stage:
// a coarse servo step is taken as is; otherwise the tracker's pose replaces
// the twist (invalid until the track runs).
Observation MakeObservation(const Acquired& a, const Teach& teach, const ObservationContext& ctx);

struct VelocityCommand {
  Vector6d coord_rates = Vector6d::Zero();  // after the limit
  Twist6 twist = Twist6::Zero();            // the stage's command (stage::TwistFromCoordRates)
  double scale = 1;                          // ≤ 1: the rate limit's factor
  double watchdog_s = 0;
};
// The continuous-mode command for `step` (from the frame at `frame_pose`),
// reached over one `period_s`; `stage_now` is where the stage is as it is sent.
VelocityCommand ContinuousVelocity(const Pose6& frame_pose, const Pose6& stage_now, const Vector6d& step,
                                   double period_s, const PositionOptions& options);

// The largest factor ≤ 1 that keeps every |rate_i| ≤ max_rates_i.
double RateLimitScale(const Vector6d& rates, const Vector6d& max_rates);

}  // namespace semvs::supervisor
