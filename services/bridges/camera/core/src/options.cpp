#include "semvs/bridges/camera/options.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "semvs/common/yaml_options.h"

namespace semvs::bridges::camera {
namespace {

std::string Range(const Bounds& b, const char* unit) {
  std::ostringstream o;
  o << "[" << b.min << ", " << b.max << "]" << (*unit ? " " : "") << unit;
  return o.str();
}

Status CheckRoi(const Roi& r, const CameraLimits& l) {
  if (r.x < 0 || r.y < 0 || r.width < 0 || r.height < 0)
    return InvalidInput("roi must have x, y >= 0 and width, height >= 0 (0: to the sensor's edge)");
  if (r.Unset()) return Status::Ok();  // the camera's own ROI
  const int w = r.width > 0 ? r.width : l.sensor_width - r.x;
  const int h = r.height > 0 ? r.height : l.sensor_height - r.y;
  if (r.x + w > l.sensor_width || r.y + h > l.sensor_height) {
    std::ostringstream o;
    o << "roi " << w << "x" << h << "+" << r.x << "+" << r.y << " does not fit the camera's "
      << l.sensor_width << "x" << l.sensor_height << " sensor";
    return InvalidInput(o.str());
  }
  if (!l.width.Contains(w)) return InvalidInput("roi width " + std::to_string(w) + " outside the camera's range " + Range(l.width, "px"));
  if (!l.height.Contains(h))
    return InvalidInput("roi height " + std::to_string(h) + " outside the camera's range " + Range(l.height, "px"));
  if (l.width_increment > 1 && w % l.width_increment != 0)
    return InvalidInput("roi width " + std::to_string(w) + " is not a multiple of the camera's increment " +
                        std::to_string(l.width_increment));
  if (l.height_increment > 1 && h % l.height_increment != 0)
    return InvalidInput("roi height " + std::to_string(h) + " is not a multiple of the camera's increment " +
                        std::to_string(l.height_increment));
  return Status::Ok();
}

}  // namespace

bool BridgeOptions::IsValid(std::string* why) const {
  if (!(magnification > 0 && std::isfinite(magnification))) return (*why = "magnification must be > 0", false);
  if (!(sensor_pixel_um > 0 && std::isfinite(sensor_pixel_um))) return (*why = "sensor_pixel_um must be > 0", false);
  if (!(working_distance_mm >= 0)) return (*why = "working_distance_mm must be >= 0", false);
  if (!(stage_pose_max_age_s > 0)) return (*why = "stage_pose_max_age_s must be > 0", false);
  if (frame_timeout_ms < 10 || frame_timeout_ms > 60000) return (*why = "frame_timeout_ms must be in [10, 60000]", false);
  if (!(reconnect_period_s >= 0.05 && reconnect_period_s <= 60)) return (*why = "reconnect_period_s must be in [0.05, 60]", false);
  if (!(health_period_s >= 0.1 && health_period_s <= 60)) return (*why = "health_period_s must be in [0.1, 60]", false);
  if (max_grab_count < 1) return (*why = "max_grab_count must be >= 1", false);
  if (!EncodingOf(settings.pixel_format).ok()) return (*why = EncodingOf(settings.pixel_format).status().message(), false);
  if (settings.exposure_us < 0) return (*why = "exposure_us must be > 0 (0: the camera's current value)", false);
  if (settings.frame_rate_hz < 0) return (*why = "frame_rate_hz must be > 0 (0: the camera's current value)", false);
  return true;
}

BridgeOptions ReadBridgeOptions(const YAML::Node& node) {
  BridgeOptions o;
  RejectUnknownKeys(node,
                    {"camera_id", "exposure_us", "gain_db", "frame_rate_hz", "roi", "pixel_format", "streaming",
                     "magnification", "sensor_pixel_um", "working_distance_mm", "follow_stage", "device_id",
                     "stage_pose_max_age_s", "frame_timeout_ms", "reconnect_period_s", "health_period_s",
                     "max_grab_count", "publish_image_raw"},
                    "camera bridge config");
  ReadOpt(node, "camera_id", &o.camera_id);
  ReadOpt(node, "exposure_us", &o.settings.exposure_us);
  ReadOpt(node, "gain_db", &o.settings.gain_db);
  ReadOpt(node, "frame_rate_hz", &o.settings.frame_rate_hz);
  ReadOpt(node, "pixel_format", &o.settings.pixel_format);
  if (node && node["roi"]) {
    const YAML::Node r = node["roi"];
    RejectUnknownKeys(r, {"x", "y", "width", "height"}, "camera bridge config: roi");
    ReadOpt(r, "x", &o.settings.roi.x);
    ReadOpt(r, "y", &o.settings.roi.y);
    ReadOpt(r, "width", &o.settings.roi.width);
    ReadOpt(r, "height", &o.settings.roi.height);
  }
  ReadOpt(node, "streaming", &o.streaming);
  ReadOpt(node, "magnification", &o.magnification);
  ReadOpt(node, "sensor_pixel_um", &o.sensor_pixel_um);
  ReadOpt(node, "working_distance_mm", &o.working_distance_mm);
  ReadOpt(node, "follow_stage", &o.follow_stage);
  ReadOpt(node, "device_id", &o.device_id);
  ReadOpt(node, "stage_pose_max_age_s", &o.stage_pose_max_age_s);
  ReadOpt(node, "frame_timeout_ms", &o.frame_timeout_ms);
  ReadOpt(node, "reconnect_period_s", &o.reconnect_period_s);
  ReadOpt(node, "health_period_s", &o.health_period_s);
  ReadOpt(node, "max_grab_count", &o.max_grab_count);
  ReadOpt(node, "publish_image_raw", &o.publish_image_raw);
  return o;
}

Result<std::string> EncodingOf(const std::string& pixel_format) {
  if (pixel_format == "Mono8") return std::string("mono8");
  if (pixel_format == "Mono16") return std::string("mono16");
  return InvalidInput("pixel_format '" + pixel_format + "' is not supported (Mono8 or Mono16)");
}

Status CheckSettings(const CameraSettings& s, const CameraLimits& l) {
  if (s.exposure_us != 0 && !l.exposure_us.Contains(s.exposure_us)) {
    std::ostringstream o;
    o << "exposure_us " << s.exposure_us << " outside the camera's range " << Range(l.exposure_us, "us");
    return InvalidInput(o.str());
  }
  if (s.gain_db >= 0) {
    if (!l.has_gain) return InvalidInput("gain_db set but the camera has no Gain feature");
    if (!l.gain_db.Contains(s.gain_db)) {
      std::ostringstream o;
      o << "gain_db " << s.gain_db << " outside the camera's range " << Range(l.gain_db, "dB");
      return InvalidInput(o.str());
    }
  }
  if (s.frame_rate_hz != 0) {
    if (!l.has_frame_rate) return InvalidInput("frame_rate_hz set but the camera has no AcquisitionFrameRate feature");
    if (!l.frame_rate_hz.Contains(s.frame_rate_hz)) {
      std::ostringstream o;
      o << "frame_rate_hz " << s.frame_rate_hz << " outside the camera's range " << Range(l.frame_rate_hz, "Hz");
      return InvalidInput(o.str());
    }
  }
  if (Status roi = CheckRoi(s.roi, l); !roi.ok()) return roi;
  if (Result<std::string> enc = EncodingOf(s.pixel_format); !enc.ok()) return enc.status();
  if (std::find(l.pixel_formats.begin(), l.pixel_formats.end(), s.pixel_format) == l.pixel_formats.end()) {
    std::string offered;
    for (const auto& f : l.pixel_formats) offered += (offered.empty() ? "" : ", ") + f;
    return InvalidInput("pixel_format " + s.pixel_format + " is not offered by the camera (it has: " + offered + ")");
  }
  return Status::Ok();
}

}  // namespace semvs::bridges::camera
