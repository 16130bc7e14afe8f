#pragma once
// One calibration or hand-eye job of semvs-calibration, run on the service's
// worker thread: capture (images_dir, the sim backend in-process, or the
// stage and imaging services through TopicsCapture), then solve. No msg::
// type here: the adapter converts the request (calibration_msg.h).
#include <optional>
#include <string>
#include <vector>

#include "calibration_msg.h"
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/hand_eye.h"
#include "semvs/calibration/sim_capture.h"
#include "semvs/calibration/sim_hand_eye.h"
#include "semvs/common/status.h"
#include "topics_capture.h"

namespace semvs::calibration {

struct Job {
  CalibrationJobRequest req;
  CalibrationOptions options;
  int views = 8;
  std::optional<PatternSpec> pattern;  // required with req.images_dir
};

struct Finished {
  bool hand_eye = false;
  Status status;
  std::optional<CalibrationResult> result;
  std::optional<HandEyeResult> hand_eye_result;
  double magnification = 0;
  std::vector<std::string> rejected;  // views not detected, moves not registered
};

// Where the views come from; the pointers belong to the service and outlive the job.
struct JobBackend {
  bool sim = false;  // in-process simulator; else `topics`
  double rz_span_deg = 15;
  HandEyeCaptureOptions hand_eye;  // move lengths (the seed comes from the scene)
  const sim::Scenario* scenario = nullptr;
  sim::Microscope* microscope = nullptr;  // sim only
  const sim::Scenario* hand_eye_scene = nullptr;
  sim::Microscope* hand_eye_microscope = nullptr;  // sim only
  TopicsCapture* topics = nullptr;                 // topics only
};

// Never throws: an exception of a step becomes a failed status.
Finished RunJob(const Job& job, const JobBackend& backend);

}  // namespace semvs::calibration
