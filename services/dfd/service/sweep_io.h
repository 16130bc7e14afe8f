#pragma once
// The dfd service's port for a z sweep (DFD_TRAIN_SWEEP, DFD_DEPTH_MAP): a
// relative z move of the stage (rt/semvs/stage/command, waited for until
// done) and the next frame scanned at a commanded offset. A frame stamped
// with the stage's readback is taken only when that readback is at the
// commanded z (within the tolerance Begin sets): under load the imaging side
// can scan once more at the old pose.
//
// Threads: OnFrame and Begin on the dispatcher; MoveZ, CaptureAt and Drive
// on the sweep's worker (they Post() to the dispatcher and wait).
#include <atomic>
#include <functional>
#include <future>
#include <memory>
#include <optional>

#include "semvs/common/status.h"
#include "semvs/dds/frame_transport.h"
#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dfd/estimator.h"

namespace semvs::dfd {

// A sweep of `steps` offsets z_from_um + i·z_step_um from the start pose (µm).
struct SweepPlan {
  double z_from_um = 0;
  double z_step_um = 0;
  int steps = 0;
};

// One captured frame and its estimate (none when the estimator refused it).
struct Captured {
  Frame frame;
  std::optional<FrameEstimate> estimate;
};

struct SweepResult {
  Status status;  // of the sweep itself
  Status back;    // of the move back to the start
};

class SweepIo {
 public:
  SweepIo(dds::Participant& participant, dds::Dispatcher& dispatcher, double stage_timeout_s, double frame_timeout_s);

  // Dispatcher: every frame, after its estimate; completes a waiting capture.
  void OnFrame(const dds::FrameRef& ref, const EstimatorOutput& out);
  // Dispatcher: a sweep starts from the last seen stage z; frames must be
  // within max(0.5, z_step/4) µm of the commanded z.
  void Begin(double z_step_um);
  // The stage z of the last frame (none: no frame, or frames without a pose).
  const std::optional<double>& last_stage_z() const { return last_stage_z_; }
  // The stage z at Begin (the sweep's start).
  const std::optional<double>& start_z() const { return start_z_; }

  // Worker: one relative z move, waited for until done.
  Status MoveZ(double dz_um);
  // Worker: the next frame scanned at `offset_um` from the start.
  Result<Captured> CaptureAt(double offset_um);
  // Worker: one frame at the start (its pose the start z if Begin had
  // none), then move to each offset of `plan`, capture, on_frame(offset, frame);
  // stops at the first failure or when `cancel` is set. The stage returns to
  // the start on every path.
  SweepResult Drive(const SweepPlan& plan, const std::atomic<bool>& cancel,
                    const std::function<void(double, Captured&&)>& on_frame);

 private:
  using StageClient = dds::Client<msg::StageCommand, msg::StageReply>;
  // CaptureAt; `at_start` (before the first move): the frame's pose becomes
  // the start z when Begin saw none.
  Result<Captured> Capture(double offset_um, bool at_start);

  dds::Participant& participant_;
  dds::Dispatcher& dispatcher_;
  const double stage_timeout_s_, frame_timeout_s_;
  std::unique_ptr<StageClient> stage_;  // made at the first sweep
  // Dispatcher state.
  std::shared_ptr<std::promise<Captured>> capture_;
  uint64_t capture_min_seq_ = 0, last_seq_ = 0;
  std::optional<double> last_stage_z_, start_z_, capture_expect_z_;  // stage readback on frames
  double capture_tol_um_ = 0.5;
  bool capture_sets_start_ = false;
};

}  // namespace semvs::dfd
