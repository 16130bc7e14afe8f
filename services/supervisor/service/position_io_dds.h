#pragma once
// PositionIo over DDS: the supervisor service's port to imaging (grab +
// frame), servo (output + SET_LAW), dfd (G), tracker, and the stage (command
// client, stop topic, state). The loop itself is semvs::supervisor::RunPosition.
//
// Every blocking call ends within ~0.1 s of an abort or a required service's
// loss: the `check` the service passes throws RunAborted (abort) or
// std::runtime_error (a lost service); the PositionIo methods turn those into
// kCancelled / kFailed. The throwing methods (AcquireMsg, Move, ...) serve the
// service's teach and calibration.
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "semvs/dds/request_reply.h"
#include "semvs/dds/service.h"
#include "semvs/dds/writer_binding.h"
#include "semvs/supervisor/position_loop.h"
#include "supervisor_msg.h"
#include "supervisor_options.h"

namespace semvs::supervisor {

class RunAborted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A run that ended with the stage already stopped by the loop (its status says how).
struct RunStopped {
  Status status;
};

class DdsPositionIo final : public PositionIo {
 public:
  // `check` throws to end a blocking call (see above). Frames, outputs and
  // stage states are taken only from the writer `health` binds each service
  // to (writer_binding.h); others are counted (IgnoredSamples) and skipped.
  DdsPositionIo(dds::Participant& p, const Options& options, dds::HealthMonitor& health, std::function<void()> check);
  ~DdsPositionIo() override;

  // Throwing API (teach, calibrate).
  AcquiredMsg AcquireMsg(const std::optional<Pose6>& expected_pose, bool with_servo = true, bool with_tracker = false);
  Pose6 Move(msg::StageCommandKind kind, const Pose6& target);
  Pose6 CurrentStagePose();
  // Zero velocity (if streaming), stop topic; the time to rest (ms, −1: no state after the stop).
  double StopStageMs(const std::string& reason, std::optional<Pose6>* rest = nullptr);
  // One SupervisorStatus (supervisor_msg.h: StatusMsg); outside iterations `rec` is empty.
  void PublishStatus(const std::string& phase, uint32_t it, const IterationRecord& rec, const std::string& message);
  dds::Client<msg::ServoRequest, msg::ServoReply>& servo() { return *servo_; }
  void set_desired(const msg::Frame& f) { desired_ = f; }  // the tracker's template
  // Samples ignored from writers other than the bound ones: total, and "what: n ...; ..." ("" = none).
  uint64_t IgnoredSamples() const;
  std::string IgnoredReport() const;

  // PositionIo
  Result<Acquired> Acquire(const AcquireRequest& request) override;
  Result<Pose6> MoveRelative(const Pose6& delta) override;
  Status SendVelocity(const Twist6& twist, double watchdog_s) override;
  Result<Pose6> StagePose() override;
  StopReport StopStage(const std::string& reason) override;
  Status SetServoCoarse(bool on) override;
  Status StartTracking() override;
  void Publish(const LoopStatus& status) override;
  Status Check() override;
  double NowS() override;

 private:
  template <typename T, typename Pred>
  bool WaitFor(dds::Reader<T>& r, dds::WriterBinding& from, T* out, Pred pred, std::chrono::milliseconds timeout);
  Pose6 LatestStagePose();

  const Options& o_;
  std::function<void()> check_;
  bool stopping_ = false;             // StopStage runs: wait checks are off
  bool velocity_active_ = false;      // a velocity command may be in force
  std::optional<Pose6> latest_stage_pose_;
  std::optional<msg::Frame> desired_;
  uint64_t status_seq_ = 0;
  std::unique_ptr<dds::Writer<msg::SupervisorStatus>> status_;
  std::unique_ptr<dds::Writer<msg::StageStop>> stage_stop_;
  std::unique_ptr<dds::Client<msg::StageCommand, msg::StageReply>> stage_;
  std::unique_ptr<dds::Client<msg::GrabRequest, msg::ColumnReply>> grab_;
  std::unique_ptr<dds::Client<msg::ServoRequest, msg::ServoReply>> servo_;
  std::unique_ptr<dds::Client<msg::TrackerRequest, msg::TrackerReply>> tracker_;
  std::unique_ptr<dds::Reader<msg::TrackerState>> tracker_state_;
  std::unique_ptr<dds::Reader<msg::Frame>> frames_;
  std::unique_ptr<dds::Reader<msg::ServoOutput>> servo_out_;
  std::unique_ptr<dds::Reader<msg::SharpnessEstimate>> dfd_out_;
  std::unique_ptr<dds::Reader<msg::StageState>> stage_state_;
  dds::WriterBinding frames_from_, servo_from_, dfd_from_, tracker_from_, stage_from_;
  // The clients' replies: only from the bound service's process (a forged
  // reply echoing a request id is counted and ignored).
  dds::WriterBinding stage_replies_, grab_replies_, servo_replies_, tracker_replies_;
};

}  // namespace semvs::supervisor
