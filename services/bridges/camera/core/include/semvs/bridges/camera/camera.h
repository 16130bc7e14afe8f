#pragma once
// The hardware boundary of the camera bridge: a GenICam camera as the bridge
// sees it. The Aravis implementation (services/bridges/camera/aravis) is the
// one real one; the core (options, settings checks, frame accounting, the
// acquisition worker) knows only this interface and never links Aravis or
// Fast DDS.
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "semvs/common/status.h"

namespace semvs::bridges::camera {

// Inclusive bounds of a numeric feature, as the camera reports them.
struct Bounds {
  double min = 0;
  double max = 0;
  bool Contains(double v) const { return v >= min && v <= max; }
};

// What the connected camera says it can do (read from its feature nodes).
struct CameraLimits {
  Bounds exposure_us;
  Bounds gain_db;
  Bounds frame_rate_hz;
  bool has_gain = true;
  bool has_frame_rate = true;
  int sensor_width = 0, sensor_height = 0;
  Bounds width, height, x_offset, y_offset;  // of the current ROI
  int width_increment = 1, height_increment = 1;
  std::vector<std::string> pixel_formats;    // GenICam names: "Mono8", "Mono16", ...
};

// Region of interest in sensor pixels. All zero: leave the camera's ROI;
// otherwise width/height 0 mean "to the sensor's edge".
struct Roi {
  int x = 0, y = 0, width = 0, height = 0;
  bool Unset() const { return x == 0 && y == 0 && width == 0 && height == 0; }
};

// What the bridge asks of the camera.
struct CameraSettings {
  double exposure_us = 0;   // 0: leave the camera's value
  double gain_db = -1;      // < 0: leave the camera's value
  double frame_rate_hz = 0; // streaming rate; 0: leave the camera's value
  Roi roi;
  std::string pixel_format = "Mono8";  // Mono8 → mono8 frames, Mono16 → mono16
};

// Identity of a connected camera.
struct CameraInfo {
  std::string id;      // the id Aravis knows it by ("Vendor-Serial" or an address)
  std::string vendor, model, serial;
};

// One frame as the camera delivered it.
struct CameraFrame {
  cv::Mat image;                 // CV_8UC1 (Mono8) or CV_16UC1 (Mono16), owned
  uint64_t frame_id = 0;         // the camera's block id (GigE Vision: 16 bit, 0 unused)
  uint64_t device_stamp_ns = 0;  // the camera's timestamp (its own clock)
  uint64_t host_stamp_ns = 0;    // arrival on the host, ns since the epoch
};

// Cumulative counters of the stream since it was created.
struct StreamCounters {
  uint64_t completed = 0;        // frames delivered whole
  uint64_t failed = 0;           // frames dropped incomplete (missing packets)
  uint64_t underruns = 0;        // frames lost for want of a free buffer
  uint64_t missing_packets = 0;  // packets never received (after resends)
  uint64_t resent_packets = 0;   // packets recovered by resend requests
};

// Outcome of waiting for a frame.
enum class FrameWait { kFrame, kTimeout, kBroken, kLost };

// A connected camera. Not thread-safe: one owner thread (the worker).
class CameraDevice {
 public:
  virtual ~CameraDevice() = default;
  virtual CameraInfo Info() const = 0;
  virtual Result<CameraLimits> ReadLimits() = 0;
  // Applies settings already checked against ReadLimits(); a camera error → kFailed.
  virtual Status Apply(const CameraSettings& s) = 0;
  // Exposure alone, also while streaming (already checked against the range).
  virtual Status SetExposure(double exposure_us) = 0;
  // Current values (what the camera reports after Apply).
  virtual Result<CameraSettings> ReadSettings() = 0;
  // Continuous acquisition on; frames arrive through WaitFrame.
  virtual Status StartStreaming() = 0;
  virtual Status StopStreaming() = 0;
  // One frame in single-frame mode (step mode): arms, exposes, returns.
  virtual Status SnapOne(CameraFrame* out, int timeout_ms) = 0;
  // Next streamed frame; kBroken: an incomplete frame was dropped (counted).
  virtual FrameWait WaitFrame(CameraFrame* out, int timeout_ms) = 0;
  virtual StreamCounters Counters() const = 0;
  // Cheap control-channel read; false when the camera no longer answers.
  virtual bool Alive() = 0;
};

// Opens cameras: by id (an Aravis device id, serial, or IPv4 address) or,
// with an empty id, the first one found.
class CameraOpener {
 public:
  virtual ~CameraOpener() = default;
  virtual Result<std::unique_ptr<CameraDevice>> Open(const std::string& id) = 0;
};

}  // namespace semvs::bridges::camera
