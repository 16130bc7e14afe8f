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

const OptionTable<Roi>& RoiTable() {
  static const auto table = OptionTable<Roi>("camera bridge config: roi")
                                .Add("x", &Roi::x, AtLeast(0), "left edge (px)")
                                .Add("y", &Roi::y, AtLeast(0), "top edge (px)")
                                .Add("width", &Roi::width, AtLeast(0), "width (px); 0: to the sensor's edge")
                                .Add("height", &Roi::height, AtLeast(0), "height (px); 0: to the sensor's edge");
  return table;
}

// A number of the camera settings (CameraSettings), by reference.
template <typename V>
std::function<V&(BridgeOptions&)> Setting(V CameraSettings::*member) {
  return [member](BridgeOptions& o) -> V& { return o.settings.*member; };
}

}  // namespace

const OptionTable<BridgeOptions>& BridgeOptionTable() {
  using O = BridgeOptions;
  static const auto table =
      OptionTable<O>("camera bridge config")
          .Add("camera_id", &O::camera_id, "an Aravis id, serial, IPv4 address or empty", {},
               "the camera; empty: the first one discovery finds (`--camera` overrides)")
          .AddVia<double>("exposure_us", Setting(&CameraSettings::exposure_us), AtLeast(0),
                          "exposure (us); 0: the camera's current value; refused outside the camera's range")
          .AddVia<double>("gain_db", Setting(&CameraSettings::gain_db), AnyNumber(),
                          "gain (dB); < 0: the camera's current value")
          .AddVia<double>("frame_rate_hz", Setting(&CameraSettings::frame_rate_hz), AtLeast(0),
                          "streaming rate (Hz); 0: the camera's current value")
          .AddCustom("roi", "mapping {x, y, width, height}", "region of the sensor read (px); all 0: the camera's own",
                     [](const YAML::Node& n, O* o) { o->settings.roi = RoiTable().Read(n, o->settings.roi); },
                     [](const O& o) {
                       const Roi& r = o.settings.roi;
                       return "{x: " + std::to_string(r.x) + ", y: " + std::to_string(r.y) + ", width: " +
                              std::to_string(r.width) + ", height: " + std::to_string(r.height) + "}";
                     })
          .AddCustom("pixel_format", "Mono8 | Mono16", "GenICam pixel format: Mono8 → mono8 frames, Mono16 → mono16",
                     [](const YAML::Node& n, O* o) {
                       YAML::Node m;
                       m["pixel_format"] = n;
                       ReadOpt(m, "pixel_format", &o->settings.pixel_format);
                     },
                     [](const O& o) { return o.settings.pixel_format; })
          .Add("streaming", &O::streaming, "start streaming (else step mode: one exposure per grab)")
          .Add("magnification", &O::magnification, Above(0), "of the lens (frame metadata)")
          .Add("sensor_pixel_um", &O::sensor_pixel_um, Above(0), "pixel pitch of the sensor (um)")
          .Add("working_distance_mm", &O::working_distance_mm, AtLeast(0), "of the lens, for the frame header (mm)")
          .Add("follow_stage", &O::follow_stage, "stamp frames with the pose of rt/semvs/stage/state")
          .Add("device_id", &O::device_id, AnyNumber(), "the stage device followed")
          .Add("stage_pose_max_age_s", &O::stage_pose_max_age_s, Seconds(),
               "a stage state older than this is not the frame's pose (s)")
          .Add("frame_timeout_ms", &O::frame_timeout_ms, InRange(10, 60000),
               "a frame later than this: the camera is suspect (ms)")
          .Add("reconnect_period_s", &O::reconnect_period_s, InRange(0.05, 60), "retry opening a lost camera this often (s)")
          .Add("health_period_s", &O::health_period_s, InRange(0.1, 60), "counters on the health topic this often (s)")
          .Add("max_grab_count", &O::max_grab_count, InRange(1, 1e9), "frames one grab request may ask for")
          .Add("publish_image_raw", &O::publish_image_raw, "mirror frames on rt/semvs/imaging/image_raw")
          .Add("connect_timeout_s", &O::connect_timeout_s, InRange(0, 600), "wait this long for the camera at start (s)")
          .Add("projection", &O::projection, OneOf{{"parallel", "perspective"}},
               "of the lens, on the imaging state: parallel (telecentric) | perspective")
          .Rule([](const O& o) {
            std::string why;
            return RoiTable().Validate(o.settings.roi, &why) ? std::string() : "roi." + why;
          })
          .Rule([](const O& o) {
            const Result<std::string> enc = EncodingOf(o.settings.pixel_format);
            return enc.ok() ? std::string() : enc.status().message();
          });
  return table;
}

bool BridgeOptions::IsValid(std::string* why) const { return BridgeOptionTable().Validate(*this, why); }

BridgeOptions ReadBridgeOptions(const YAML::Node& node) { return BridgeOptionTable().Read(node); }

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
