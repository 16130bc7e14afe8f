#pragma once
// What the console offers: its channel and service ids (stable across
// restarts: clients may cache schemas by id), the channel and service
// descriptions with their schemas, and the call bridges to the semvs
// request/reply pairs. No state: the adapter (console_service.cpp) owns it.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "semvs/console/options.h"
#include "semvs/console/protocol.h"
#include "semvs/dds/participant.h"
#include "service/calls.h"

namespace semvs::console {

enum ChannelId : uint32_t {
  kChHealth = 1, kChStageState, kChStageStop, kChImagingState, kChFrame, kChFrameCompressed, kChImageRaw,
  kChDfdEstimate, kChDfdModel, kChServoOutput, kChServoDesired, kChErrorImage, kChAutofocusProgress,
  kChCalibrationResult, kChTrackerState, kChSupervisorStatus, kChServices, kChReplies
};
enum ServiceId : uint32_t {
  kSvSupervisor = 1, kSvStage, kSvStageStop, kSvAutofocus, kSvImagingCommand, kSvImagingGrab, kSvDfd, kSvServo,
  kSvCalibration, kSvTracker
};

// "/semvs/stage/state" from "rt/semvs/stage/state".
std::string ChannelTopic(const std::string& dds_topic);

std::vector<Channel> ConsoleChannels();
std::vector<Service> ConsoleServices();

// One bridge per ServiceId that maps onto a request/reply pair (not the stop).
using CallBridges = std::map<uint32_t, std::unique_ptr<CallBridge>>;
CallBridges MakeCallBridges(dds::Participant& p, const ConsoleOptions& o);

}  // namespace semvs::console
