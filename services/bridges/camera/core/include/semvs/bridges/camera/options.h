#pragma once
// Options of the camera bridge and the checks of requested settings against
// what the connected camera reports (never clipped: refused with the range).
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <string>

#include "semvs/bridges/camera/camera.h"
#include "semvs/common/option_table.h"
#include "semvs/common/status.h"

namespace semvs::bridges::camera {

struct BridgeOptions {
  std::string camera_id;        // Aravis id, serial or IPv4 address; "": first found
  CameraSettings settings;      // exposure_us, gain_db, frame_rate_hz, roi, pixel_format
  bool streaming = false;       // start streaming (else step mode: one exposure per grab)
  // Optics of the rig (a camera knows none of them): the frame's metadata.
  double magnification = 1;         // of the lens
  double sensor_pixel_um = 5.86;    // pixel pitch of the sensor (acA1600-60gm: 5.86 um)
  double working_distance_mm = 0;   // of the lens, for the frame header
  // Stage pose on frames: follows rt/semvs/stage/state of this device.
  bool follow_stage = true;
  uint32_t device_id = 0;
  double stage_pose_max_age_s = 0.5;  // a stage state older than this is not the frame's pose
  // Acquisition.
  int frame_timeout_ms = 2000;       // a frame later than this: the camera is suspect
  double reconnect_period_s = 1.0;   // retry opening a lost camera this often
  double health_period_s = 1.0;      // counters on the health topic this often
  uint32_t max_grab_count = 1000;
  bool publish_image_raw = false;    // mirror frames on rt/semvs/imaging/image_raw
  // The adapter's: wait this long for the camera at start; the lens's
  // projection on the imaging state (parallel = telecentric | perspective).
  double connect_timeout_s = 10;
  std::string projection = "parallel";

  bool IsValid(std::string* why) const;  // every field (BridgeOptionTable().Validate)
  double PixelSizeUm() const { return sensor_pixel_um / magnification; }
};

// The bridge's options declared once (docs/bridges.md, generated from it).
const OptionTable<BridgeOptions>& BridgeOptionTable();

// Reads the bridge's YAML config (unknown keys refused: InputError); values
// are checked by IsValid.
BridgeOptions ReadBridgeOptions(const YAML::Node& node);

// Refuses settings the camera cannot take, naming the camera's range:
// exposure, gain, frame rate, ROI (bounds, increments, inside the sensor),
// pixel format (must be Mono8 or Mono16 and offered by the camera).
Status CheckSettings(const CameraSettings& s, const CameraLimits& limits);

// "mono8" / "mono16" for Mono8 / Mono16; InvalidInput otherwise.
Result<std::string> EncodingOf(const std::string& pixel_format);

}  // namespace semvs::bridges::camera
