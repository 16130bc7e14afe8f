#pragma once
// IDL ↔ JSON for the console gateway, in one place. Field names are the IDL's
// (units in the names), enums travel as their IDL names (integers are accepted
// on input), nested structs as objects. A channel's or service's JSON Schema
// is derived from the JSON of a default-constructed sample (SchemaOf), so the
// schema and the encoding cannot disagree.
//
// Frames travel as foxglove.RawImage (raw pixels, base64) with the semvs
// fields beside the standard ones; previews as foxglove.CompressedImage.
#include <nlohmann/json.hpp>

#include <string>

#include "Autofocus.h"
#include "Calibration.h"
#include "Common.h"
#include "Dfd.h"
#include "Image.h"
#include "Imaging.h"
#include "Servo.h"
#include "Stage.h"
#include "Supervisor.h"
#include "Tracker.h"

namespace semvs::console {

using nlohmann::json;

json ToJson(const msg::Health& m);
json ToJson(const msg::StageState& m);
json ToJson(const msg::StageStop& m);
json ToJson(const msg::StageReply& m);
json ToJson(const msg::ColumnState& m);
json ToJson(const msg::ColumnReply& m);
json ToJson(const msg::SharpnessEstimate& m);
json ToJson(const msg::DfdModel& m);
json ToJson(const msg::DfdReply& m);
json ToJson(const msg::ServoOutput& m);
json ToJson(const msg::ServoDesired& m);
json ToJson(const msg::ServoReply& m);
json ToJson(const msg::AutofocusProgress& m);
json ToJson(const msg::AutofocusReply& m);
json ToJson(const msg::CalibrationResult& m);
json ToJson(const msg::CalibrationReply& m);
json ToJson(const msg::TrackerState& m);
json ToJson(const msg::TrackerReply& m);
json ToJson(const msg::SupervisorStatus& m);
json ToJson(const msg::SupervisorReply& m);
// Requests (for their schemas; FromJson reads them).
json ToJson(const msg::StageCommand& m);
json ToJson(const msg::ColumnCommand& m);
json ToJson(const msg::GrabRequest& m);
json ToJson(const msg::DfdRequest& m);
json ToJson(const msg::ServoRequest& m);
json ToJson(const msg::AutofocusRequest& m);
json ToJson(const msg::CalibrationRequest& m);
json ToJson(const msg::TrackerRequest& m);
json ToJson(const msg::SupervisorRequest& m);

// foxglove.RawImage (+ semvs fields) of a frame / a sensor_msgs image.
json FrameToJson(const msg::Frame& m);
json ImageRawToJson(const sensor_msgs::msg::Image& m);

// Requests from JSON: absent fields keep their defaults; a field of the wrong
// type or an unknown enum name throws InputError naming it. The request id is
// never read (the gateway's client assigns it).
void FromJson(const json& j, msg::StageCommand* m);
void FromJson(const json& j, msg::ColumnCommand* m);
void FromJson(const json& j, msg::GrabRequest* m);
void FromJson(const json& j, msg::DfdRequest* m);
void FromJson(const json& j, msg::ServoRequest* m);
void FromJson(const json& j, msg::AutofocusRequest* m);
void FromJson(const json& j, msg::CalibrationRequest* m);
void FromJson(const json& j, msg::TrackerRequest* m);
void FromJson(const json& j, msg::SupervisorRequest* m);

// JSON Schema (draft 2020-12 subset: type, properties) of a sample's JSON.
std::string SchemaFromExample(const json& example, const std::string& title);
template <typename T>
std::string SchemaOf(const std::string& title) {
  return SchemaFromExample(ToJson(T()), title);
}

// Nanoseconds since the epoch of an IDL time.
uint64_t StampNs(const msg::Time& t);

}  // namespace semvs::console
