#pragma once
// IDL ↔ core for the supervisor adapter: the request's mode and law, an
// acquisition's messages as the loop's Acquired, the loop's stages and
// iteration records as SupervisorStatus / SupervisorReply fields, the dfd's
// learned optics. The rest of the adapter reads no msg:: field to decide.
#include <optional>
#include <string>

#include "Dfd.h"
#include "Imaging.h"
#include "Servo.h"
#include "Supervisor.h"
#include "Tracker.h"
#include "semvs/supervisor/position_loop.h"

namespace semvs::supervisor {

// What one acquisition brought back, as messages.
struct AcquiredMsg {
  msg::Frame frame;
  msg::ServoOutput servo;
  msg::SharpnessEstimate dfd;
  msg::TrackerState tracker;          // pose law only
  double acquire_ms = 0, servo_ms = 0, dfd_ms = 0;
  double frame_stamp_s = -1;          // the frame's header stamp on the io's (steady) clock
  double frame_receipt_ms = 0;        // the frame's header stamp → received here
};

// msg → the loop's types; InvalidInput when the frame's header disagrees
// with its pixels (dds::FromMsg's checks).
Result<Acquired> ToAcquired(const AcquiredMsg& a, bool with_servo, bool with_tracker);
msg::SupervisorStage ToMsg(Stage s);

// The request's mode and law; UNSET → std::nullopt (the service's). An
// out-of-range value throws InputError (the request is refused).
std::optional<Mode> ModeFromMsg(msg::SupervisorMode m);
std::optional<Law> LawFromMsg(msg::SupervisorLaw l);
msg::SupervisorMode ToMsg(Mode m);
msg::SupervisorLaw ToMsg(Law l);

// One SupervisorStatus: phase, iteration, the record's errors and timings.
msg::SupervisorStatus StatusMsg(const std::string& phase, uint32_t iteration, const IterationRecord& rec,
                                const std::string& message, uint64_t seq);

}  // namespace semvs::supervisor
