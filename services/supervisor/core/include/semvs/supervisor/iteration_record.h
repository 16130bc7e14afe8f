#pragma once
// One iteration of the positioning loop as recorded (RunSummary::history,
// SupervisorStatus, the run report). Units: µm, rad, ms.
#include <string>

#include "semvs/common/pose.h"

namespace semvs::supervisor {

struct IterationRecord {
  int iteration = 0;
  std::string stage;
  Pose6 error;                  // stage pose − goal (simulator truth, for the report only)
  Twist6 step = Twist6::Zero(); // commanded displacement (µm, rad)
  double error_mean_abs = 0;    // intensity error per pixel
  double g = 0, g_desired = 0;  // gradient feature and its desired value
  double condition_number = 0;
  double acquire_ms = 0, servo_ms = 0, dfd_ms = 0, supervisor_ms = 0;
  double frame_path_ms = 0;     // imaging's publish → servo's handler (the transport alone)
  double servo_compute_ms = 0;  // the servo's own processing of the frame (ServoOutput.compute_ms)
  double dfd_compute_ms = 0;    // the G estimator's (SharpnessEstimate.compute_ms)
  double frame_to_command_ms = -1;  // frame published → the stage command for it sent; < 0: none sent
  double frame_receipt_ms = 0;  // frame published → the supervisor received it (service only)
};

}  // namespace semvs::supervisor
