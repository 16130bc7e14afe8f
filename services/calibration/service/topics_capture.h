#pragma once
// The "topics" backend of semvs-calibration: the stage and imaging services
// reached over DDS (rt/semvs/stage/command MOVE_ABSOLUTE + wait DONE,
// rt/semvs/imaging/grab + rt/semvs/imaging/frame). All of its DDS entities
// live here, used by the calibration worker thread only.
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/hand_eye.h"
#include "semvs/calibration/detect.h"
#include "semvs/calibration/rig.h"
#include "semvs/calibration/sim_hand_eye.h"
#include "semvs/common/frame.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"
#include "semvs/dds/participant.h"

namespace semvs::calibration {

struct CapturedViews {
  std::vector<ViewObservation> views;
  std::vector<std::string> rejected;  // one message per pose without a detected rig
  double magnification = 0;           // of the first frame
};
struct CapturedMoves {
  std::vector<HandEyeMove> moves;
  std::vector<std::string> rejected;  // moves that did not register
  double magnification = 0;
};

class TopicsCapture {
 public:
  // `cancel` is polled between poses; it must outlive this object.
  TopicsCapture(dds::Participant& participant, double move_timeout_s, double grab_timeout_s,
                const std::atomic<bool>& cancel);
  ~TopicsCapture();

  // The §2.6 pose set over the rig field chosen from a first frame's pixel size.
  Result<CapturedViews> RigViews(const std::vector<RigFieldSpec>& fields, int views, double rz_span_deg);
  // Relative moves from the pose of a first frame, registered against it; the
  // stage goes back to the start pose at the end, also after an error.
  Result<CapturedMoves> HandEyeMoves(const HandEyeCaptureOptions& cap);

 private:
  struct Entities;
  Result<Frame> Grab();
  Result<Frame> MoveAndGrab(const Pose6& pose);

  std::unique_ptr<Entities> dds_;
  std::chrono::milliseconds move_timeout_, grab_timeout_;
  const std::atomic<bool>& cancel_;
};

}  // namespace semvs::calibration
