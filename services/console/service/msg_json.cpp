#include "service/msg_json.h"

#include <array>
#include <type_traits>

#include "semvs/common/check.h"
#include "semvs/console/preview.h"

namespace semvs::console {
namespace {

// ---- enums: IDL names, in declaration order ----
template <typename E, size_t N>
struct EnumNames {
  std::array<const char*, N> names;
  std::string Name(E v) const {
    const auto i = static_cast<size_t>(v);
    return i < N ? names[i] : std::to_string(i);
  }
  E Parse(const json& j, const char* key) const {
    if (j.is_number_unsigned() || j.is_number_integer()) {
      const auto i = j.get<int64_t>();
      SEMVS_THROW_UNLESS(i >= 0 && i < static_cast<int64_t>(N), "'" << key << "': enum value " << i << " out of range");
      return static_cast<E>(i);
    }
    SEMVS_THROW_UNLESS(j.is_string(), "'" << key << "' must be an enum name (string)");
    const std::string s = j.get<std::string>();
    for (size_t i = 0; i < N; ++i)
      if (s == names[i]) return static_cast<E>(i);
    SEMVS_THROW_UNLESS(false, "'" << key << "': unknown value '" << s << "'");
    return E{};
  }
};

const EnumNames<msg::ReplyCode, 6> kReplyCode{{"REPLY_OK", "REPLY_ACCEPTED", "REPLY_REFUSED", "REPLY_ERROR",
                                               "REPLY_CANCELLED", "REPLY_TIMEOUT"}};
const EnumNames<msg::HealthLevel, 5> kHealthLevel{
    {"HEALTH_STARTING", "HEALTH_OK", "HEALTH_DEGRADED", "HEALTH_ERROR", "HEALTH_STOPPING"}};
const EnumNames<msg::LifecycleState, 4> kLifecycle{
    {"LIFECYCLE_UNCONFIGURED", "LIFECYCLE_INACTIVE", "LIFECYCLE_ACTIVE", "LIFECYCLE_FINALIZED"}};
const EnumNames<msg::StageCommandKind, 4> kStageKind{
    {"STAGE_MOVE_ABSOLUTE", "STAGE_MOVE_RELATIVE", "STAGE_VELOCITY", "STAGE_STOP"}};
const EnumNames<msg::StageReplyPhase, 4> kStagePhase{
    {"STAGE_REPLY_ACCEPTED", "STAGE_REPLY_REFUSED", "STAGE_REPLY_DONE", "STAGE_REPLY_ABORTED"}};
const EnumNames<msg::MotionState, 4> kMotion{{"MOTION_SETTLED", "MOTION_MOVING", "MOTION_SETTLING", "MOTION_FAULT"}};
const EnumNames<msg::ProjectionModel, 2> kProjection{{"PROJECTION_PARALLEL", "PROJECTION_PERSPECTIVE"}};
const EnumNames<msg::ColumnCommandKind, 5> kColumnKind{
    {"COLUMN_SET_WORKING_DISTANCE", "COLUMN_SET_MAGNIFICATION", "COLUMN_SET_DWELL_TIME", "COLUMN_SET_AVERAGING",
     "COLUMN_SET_STREAMING"}};
const EnumNames<msg::DfdRequestKind, 5> kDfdKind{
    {"DFD_SET_REFERENCE", "DFD_SET_FUNCTION", "DFD_TRAIN_SWEEP", "DFD_RESET", "DFD_DEPTH_MAP"}};
const EnumNames<msg::DfdFunction, 11> kDfdFunction{
    {"DFD_FUNCTION_UNSET", "DFD_FUNCTION_THRESHOLD_ABSOLUTE_GRADIENT", "DFD_FUNCTION_SQUARED_GRADIENT",
     "DFD_FUNCTION_BRENNER", "DFD_FUNCTION_TENENGRAD", "DFD_FUNCTION_GAUSSIAN_DERIVATIVE",
     "DFD_FUNCTION_NORMALIZED_VARIANCE", "DFD_FUNCTION_VOLLATH_F4", "DFD_FUNCTION_VOLLATH_F5", "DFD_FUNCTION_RANGE",
     "DFD_FUNCTION_ENTROPY"}};
const EnumNames<msg::ServoRequestKind, 4> kServoKind{
    {"SERVO_SET_DESIRED", "SERVO_SET_GAINS", "SERVO_SET_LAW", "SERVO_CLEAR"}};
const EnumNames<msg::TrackStatus, 3> kTrack{{"TRACK_IDLE", "TRACK_OK", "TRACK_LOST"}};
const EnumNames<msg::TrackMethod, 4> kTrackMethod{
    {"TRACK_METHOD_UNSET", "TRACK_METHOD_SSD", "TRACK_METHOD_ZNCC", "TRACK_METHOD_DEFOCUS"}};
const EnumNames<msg::TrackWarp, 6> kTrackWarp{{"TRACK_WARP_UNSET", "TRACK_WARP_TRANSLATION", "TRACK_WARP_RIGID",
                                                "TRACK_WARP_SIMILARITY", "TRACK_WARP_AFFINE", "TRACK_WARP_HOMOGRAPHY"}};
const EnumNames<msg::SupervisorCommandKind, 5> kSupKind{
    {"SUP_TEACH", "SUP_POSITION", "SUP_AUTOFOCUS", "SUP_CALIBRATE", "SUP_ABORT"}};
const EnumNames<msg::SupervisorMode, 3> kSupMode{{"SUP_MODE_UNSET", "SUP_MODE_STEP", "SUP_MODE_CONTINUOUS"}};
const EnumNames<msg::SupervisorLaw, 3> kSupLaw{{"SUP_LAW_UNSET", "SUP_LAW_HYBRID", "SUP_LAW_POSE"}};
const EnumNames<msg::ServoLaw, 3> kServoLaw{{"SERVO_LAW_UNSET", "SERVO_LAW_GN", "SERVO_LAW_LM"}};
const EnumNames<msg::ServoJacobian, 4> kServoJacobian{
    {"SERVO_JACOBIAN_UNSET", "SERVO_JACOBIAN_DESIRED", "SERVO_JACOBIAN_CURRENT", "SERVO_JACOBIAN_MEAN"}};

// ---- reading request fields ----
template <typename V>
V ReadValue(const json& v, const char* key) {
  if constexpr (std::is_same_v<V, bool>) {
    SEMVS_THROW_UNLESS(v.is_boolean(), "'" << key << "' must be a boolean");
    return v.get<bool>();
  } else if constexpr (std::is_same_v<V, std::string>) {
    SEMVS_THROW_UNLESS(v.is_string(), "'" << key << "' must be a string");
    return v.get<std::string>();
  } else if constexpr (std::is_floating_point_v<V>) {
    SEMVS_THROW_UNLESS(v.is_number(), "'" << key << "' must be a number");
    return v.get<V>();
  } else {
    SEMVS_THROW_UNLESS(v.is_number_integer() || v.is_number_unsigned(), "'" << key << "' must be an integer");
    const auto i = v.get<int64_t>();
    SEMVS_THROW_UNLESS(i >= 0 && static_cast<uint64_t>(i) <= std::numeric_limits<V>::max(),
                       "'" << key << "' out of range");
    return static_cast<V>(i);
  }
}

// Applies j[key] through `set` when present; the type comes from `current`.
template <typename Cur, typename Set>
void Field(const json& j, const char* key, const Cur& current, Set set) {
  if (!j.contains(key)) return;
  set(ReadValue<std::decay_t<Cur>>(j[key], key));
}

void CheckObject(const json& j, const char* what) {
  SEMVS_THROW_UNLESS(j.is_object(), what << " request must be a JSON object");
}

#define SEMVS_READ(j, m, f) Field(j, #f, (m)->f(), [&](auto v) { (m)->f(v); })
#define SEMVS_PUT(j, m, f) (j)[#f] = (m).f()

json PoseJson(const msg::Pose6& p) {
  return {{"x_um", p.x_um()}, {"y_um", p.y_um()}, {"z_um", p.z_um()},
          {"rx_rad", p.rx_rad()}, {"ry_rad", p.ry_rad()}, {"rz_rad", p.rz_rad()}};
}
json TwistJson(const msg::Twist6& t) {
  return {{"vx_um_s", t.vx_um_s()}, {"vy_um_s", t.vy_um_s()}, {"vz_um_s", t.vz_um_s()},
          {"wx_rad_s", t.wx_rad_s()}, {"wy_rad_s", t.wy_rad_s()}, {"wz_rad_s", t.wz_rad_s()}};
}
json TimeJson(const msg::Time& t) { return {{"sec", t.sec()}, {"nsec", t.nanosec()}}; }
json HeaderJson(const msg::MsgHeader& h) {
  return {{"stamp", TimeJson(h.stamp())}, {"frame_id", h.frame_id()}, {"seq", h.seq()}};
}
json StatusOf(const msg::ReplyStatus& s) {
  return {{"request_id", s.id().request_id()}, {"code", kReplyCode.Name(s.code())}, {"message", s.message()}};
}

void ReadPose(const json& j, const char* key, msg::Pose6* p) {
  if (!j.contains(key)) return;
  const json& v = j[key];
  SEMVS_THROW_UNLESS(v.is_object(), "'" << key << "' must be an object of x_um .. rz_rad");
  SEMVS_READ(v, p, x_um); SEMVS_READ(v, p, y_um); SEMVS_READ(v, p, z_um);
  SEMVS_READ(v, p, rx_rad); SEMVS_READ(v, p, ry_rad); SEMVS_READ(v, p, rz_rad);
}
void ReadTwist(const json& j, const char* key, msg::Twist6* t) {
  if (!j.contains(key)) return;
  const json& v = j[key];
  SEMVS_THROW_UNLESS(v.is_object(), "'" << key << "' must be an object of vx_um_s .. wz_rad_s");
  SEMVS_READ(v, t, vx_um_s); SEMVS_READ(v, t, vy_um_s); SEMVS_READ(v, t, vz_um_s);
  SEMVS_READ(v, t, wx_rad_s); SEMVS_READ(v, t, wy_rad_s); SEMVS_READ(v, t, wz_rad_s);
}

json SchemaNode(const json& v) {
  if (v.is_object()) {
    json props = json::object();
    for (auto it = v.begin(); it != v.end(); ++it) props[it.key()] = SchemaNode(it.value());
    return {{"type", "object"}, {"properties", props}};
  }
  if (v.is_array()) return {{"type", "array"}, {"items", v.empty() ? json{{"type", "number"}} : SchemaNode(v[0])}};
  if (v.is_boolean()) return {{"type", "boolean"}};
  if (v.is_number_integer() || v.is_number_unsigned()) return {{"type", "integer"}};
  if (v.is_number()) return {{"type", "number"}};
  return {{"type", "string"}};
}

}  // namespace

uint64_t StampNs(const msg::Time& t) {
  return static_cast<uint64_t>(std::max<int32_t>(0, t.sec())) * 1000000000ull + t.nanosec();
}

std::string SchemaFromExample(const json& example, const std::string& title) {
  json s = SchemaNode(example);
  s["title"] = title;
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  return s.dump();
}

json ToJson(const msg::Health& m) {
  return {{"service", m.service().to_string()}, {"header", HeaderJson(m.header())}, {"lifecycle", kLifecycle.Name(m.lifecycle())},
          {"level", kHealthLevel.Name(m.level())}, {"message", m.message()}, {"pid", m.pid()}, {"host", m.host().to_string()}};
}
json ToJson(const msg::StageState& m) {
  return {{"device_id", m.device_id()}, {"header", HeaderJson(m.header())}, {"pose", PoseJson(m.pose())},
          {"velocity", TwistJson(m.velocity())}, {"motion", kMotion.Name(m.motion())},
          {"last_command_id", m.last_command_id()}, {"fault", m.fault()}};
}
json ToJson(const msg::StageStop& m) {
  return {{"device_id", m.device_id()}, {"header", HeaderJson(m.header())}, {"reason", m.reason()}};
}
json ToJson(const msg::StageReply& m) {
  return {{"status", StatusOf(m.status())}, {"phase", kStagePhase.Name(m.phase())}, {"pose", PoseJson(m.pose())}};
}
json ToJson(const msg::ColumnState& m) {
  json j = {{"header", HeaderJson(m.header())}, {"projection", kProjection.Name(m.projection())}};
  SEMVS_PUT(j, m, magnification); SEMVS_PUT(j, m, working_distance_mm); SEMVS_PUT(j, m, dwell_time_us);
  SEMVS_PUT(j, m, probe_current_pa); SEMVS_PUT(j, m, frame_averaging); SEMVS_PUT(j, m, width);
  SEMVS_PUT(j, m, height); SEMVS_PUT(j, m, pixel_size_um); SEMVS_PUT(j, m, streaming);
  SEMVS_PUT(j, m, frame_time_s); SEMVS_PUT(j, m, backend);
  return j;
}
json ToJson(const msg::ColumnReply& m) { return {{"status", StatusOf(m.status())}, {"state", ToJson(m.state())}}; }
json ToJson(const msg::SharpnessEstimate& m) {
  json j = {{"header", HeaderJson(m.header())}, {"status", kReplyCode.Name(m.status())}};
  SEMVS_PUT(j, m, frame_seq); SEMVS_PUT(j, m, function); SEMVS_PUT(j, m, value); SEMVS_PUT(j, m, value_per_pixel);
  SEMVS_PUT(j, m, roi_x); SEMVS_PUT(j, m, roi_y); SEMVS_PUT(j, m, roi_width); SEMVS_PUT(j, m, roi_height);
  SEMVS_PUT(j, m, gradient_g); SEMVS_PUT(j, m, dg_dz_per_um); SEMVS_PUT(j, m, sigma_valid); SEMVS_PUT(j, m, sigma_px);
  SEMVS_PUT(j, m, depth_valid); SEMVS_PUT(j, m, depth_um); SEMVS_PUT(j, m, depth_std_um);
  SEMVS_PUT(j, m, noise_level); SEMVS_PUT(j, m, message); SEMVS_PUT(j, m, compute_ms);
  return j;
}
json ToJson(const msg::DfdModel& m) {
  json j = {{"header", HeaderJson(m.header())}};
  SEMVS_PUT(j, m, trained); SEMVS_PUT(j, m, best_focus_z_um); SEMVS_PUT(j, m, sigma_coeffs); SEMVS_PUT(j, m, g_coeffs);
  return j;
}
json ToJson(const msg::DfdReply& m) { return {{"status", StatusOf(m.status())}}; }
json ToJson(const msg::ServoOutput& m) {
  json j = {{"header", HeaderJson(m.header())}, {"twist", TwistJson(m.twist())}, {"status", kReplyCode.Name(m.status())}};
  SEMVS_PUT(j, m, frame_seq); SEMVS_PUT(j, m, dof_mask); SEMVS_PUT(j, m, error_mean_abs); SEMVS_PUT(j, m, error_sq_sum);
  SEMVS_PUT(j, m, condition_number); SEMVS_PUT(j, m, singular_values); SEMVS_PUT(j, m, weak_dof_mask);
  SEMVS_PUT(j, m, message); SEMVS_PUT(j, m, frame_path_ms); SEMVS_PUT(j, m, compute_ms);
  return j;
}
json ToJson(const msg::ServoDesired& m) {
  json j = {{"header", HeaderJson(m.header())}};
  SEMVS_PUT(j, m, is_set); SEMVS_PUT(j, m, frame_seq); SEMVS_PUT(j, m, width); SEMVS_PUT(j, m, height);
  return j;
}
json ToJson(const msg::ServoReply& m) { return {{"status", StatusOf(m.status())}}; }
json ToJson(const msg::AutofocusProgress& m) {
  json j = {{"header", HeaderJson(m.header())}};
  SEMVS_PUT(j, m, request_id); SEMVS_PUT(j, m, images); SEMVS_PUT(j, m, working_distance_mm); SEMVS_PUT(j, m, g);
  SEMVS_PUT(j, m, epsilon);
  return j;
}
json ToJson(const msg::AutofocusReply& m) {
  json j = {{"status", StatusOf(m.status())}};
  SEMVS_PUT(j, m, working_distance_mm); SEMVS_PUT(j, m, images); SEMVS_PUT(j, m, time_s); SEMVS_PUT(j, m, confidence);
  return j;
}
json ToJson(const msg::CalibrationResult& m) {
  json j = {{"header", HeaderJson(m.header())}};
  SEMVS_PUT(j, m, valid); SEMVS_PUT(j, m, model); SEMVS_PUT(j, m, magnification); SEMVS_PUT(j, m, px);
  SEMVS_PUT(j, m, py); SEMVS_PUT(j, m, u0); SEMVS_PUT(j, m, v0); SEMVS_PUT(j, m, k1); SEMVS_PUT(j, m, skew);
  SEMVS_PUT(j, m, s1); SEMVS_PUT(j, m, s2); SEMVS_PUT(j, m, rms_px); SEMVS_PUT(j, m, view_rms_px);
  SEMVS_PUT(j, m, covariance);
  return j;
}
json ToJson(const msg::CalibrationReply& m) { return {{"status", StatusOf(m.status())}, {"result", ToJson(m.result())}}; }
json ToJson(const msg::TrackerState& m) {
  json j = {{"header", HeaderJson(m.header())}, {"status", kTrack.Name(m.status())}, {"pose", PoseJson(m.pose())},
            {"track_warp", kTrackWarp.Name(m.track_warp())}};
  SEMVS_PUT(j, m, frame_seq); SEMVS_PUT(j, m, warp); SEMVS_PUT(j, m, sigma_px);
  SEMVS_PUT(j, m, quality); SEMVS_PUT(j, m, pose_std); SEMVS_PUT(j, m, time_ms);
  return j;
}
json ToJson(const msg::TrackerReply& m) { return {{"status", StatusOf(m.status())}}; }
json ToJson(const msg::SupervisorStatus& m) {
  json j = {{"header", HeaderJson(m.header())}, {"error", PoseJson(m.error())}};
  SEMVS_PUT(j, m, phase); SEMVS_PUT(j, m, iteration); SEMVS_PUT(j, m, error_mean_abs); SEMVS_PUT(j, m, acquire_ms);
  SEMVS_PUT(j, m, servo_ms); SEMVS_PUT(j, m, dfd_ms); SEMVS_PUT(j, m, supervisor_ms); SEMVS_PUT(j, m, message);
  SEMVS_PUT(j, m, frame_path_ms); SEMVS_PUT(j, m, servo_compute_ms); SEMVS_PUT(j, m, dfd_compute_ms);
  SEMVS_PUT(j, m, frame_to_command_ms); SEMVS_PUT(j, m, frame_receipt_ms);
  return j;
}
json ToJson(const msg::SupervisorReply& m) {
  json j = {{"status", StatusOf(m.status())}, {"final_error", PoseJson(m.final_error())}};
  SEMVS_PUT(j, m, converged); SEMVS_PUT(j, m, iterations); SEMVS_PUT(j, m, wall_s);
  return j;
}

json ToJson(const msg::StageCommand& m) {
  return {{"kind", kStageKind.Name(m.kind())}, {"target", PoseJson(m.target())}, {"twist", TwistJson(m.twist())},
          {"timeout_s", m.timeout_s()}};
}
json ToJson(const msg::ColumnCommand& m) { return {{"kind", kColumnKind.Name(m.kind())}, {"value", m.value()}}; }
json ToJson(const msg::GrabRequest& m) { return {{"count", m.count()}}; }
json ToJson(const msg::DfdRequest& m) {
  return {{"kind", kDfdKind.Name(m.kind())}, {"function", kDfdFunction.Name(m.function())}, {"z_from_um", m.z_from_um()},
          {"z_to_um", m.z_to_um()}, {"z_step_um", m.z_step_um()}, {"output_file", m.output_file()}};
}
json ToJson(const msg::ServoRequest& m) {
  json j = {{"kind", kServoKind.Name(m.kind())}, {"law", kServoLaw.Name(m.law())},
            {"jacobian", kServoJacobian.Name(m.jacobian())}};
  SEMVS_PUT(j, m, gain); SEMVS_PUT(j, m, mu);
  SEMVS_PUT(j, m, dof_mask); SEMVS_PUT(j, m, coarse);
  return j;
}
json ToJson(const msg::AutofocusRequest& m) {
  json j;
  SEMVS_PUT(j, m, method); SEMVS_PUT(j, m, wd_min_mm); SEMVS_PUT(j, m, wd_max_mm); SEMVS_PUT(j, m, function);
  SEMVS_PUT(j, m, roi_x); SEMVS_PUT(j, m, roi_y); SEMVS_PUT(j, m, roi_width); SEMVS_PUT(j, m, roi_height);
  SEMVS_PUT(j, m, cancel);
  return j;
}
json ToJson(const msg::CalibrationRequest& m) {
  json j;
  SEMVS_PUT(j, m, model); SEMVS_PUT(j, m, distortion); SEMVS_PUT(j, m, pattern); SEMVS_PUT(j, m, images_dir);
  SEMVS_PUT(j, m, views);
  return j;
}
json ToJson(const msg::TrackerRequest& m) {
  json j = {{"track_method", kTrackMethod.Name(m.track_method())}, {"track_warp", kTrackWarp.Name(m.track_warp())}};
  SEMVS_PUT(j, m, roi_x); SEMVS_PUT(j, m, roi_y); SEMVS_PUT(j, m, roi_width); SEMVS_PUT(j, m, roi_height);
  return j;
}
json ToJson(const msg::SupervisorRequest& m) {
  json j = {{"kind", kSupKind.Name(m.kind())}, {"start_offset", PoseJson(m.start_offset())},
            {"mode", kSupMode.Name(m.mode())}, {"law", kSupLaw.Name(m.law())}};
  SEMVS_PUT(j, m, move_to_start); SEMVS_PUT(j, m, coarse); SEMVS_PUT(j, m, max_iterations);
  return j;
}

json FrameToJson(const msg::Frame& m) {
  json j = {{"timestamp", TimeJson(m.header().stamp())}, {"frame_id", m.header().frame_id()},
            {"seq", m.header().seq()}, {"width", m.width()}, {"height", m.height()}, {"encoding", m.encoding()},
            {"step", m.step()}, {"data", Base64(m.pixels().data(), m.pixels().size())},
            {"stage_pose", PoseJson(m.stage_pose())}};
  SEMVS_PUT(j, m, request_id); SEMVS_PUT(j, m, pixel_size_um); SEMVS_PUT(j, m, magnification);
  SEMVS_PUT(j, m, working_distance_mm); SEMVS_PUT(j, m, dwell_time_us); SEMVS_PUT(j, m, stage_pose_known);
  return j;
}
json ImageRawToJson(const sensor_msgs::msg::Image& m) {
  return {{"timestamp", {{"sec", m.header().stamp().sec()}, {"nsec", m.header().stamp().nanosec()}}},
          {"frame_id", m.header().frame_id()}, {"width", m.width()}, {"height", m.height()},
          {"encoding", m.encoding()}, {"step", m.step()}, {"data", Base64(m.data().data(), m.data().size())}};
}

void FromJson(const json& j, msg::StageCommand* m) {
  CheckObject(j, "stage command");
  if (j.contains("kind")) m->kind(kStageKind.Parse(j["kind"], "kind"));
  ReadPose(j, "target", &m->target());
  ReadTwist(j, "twist", &m->twist());
  SEMVS_READ(j, m, timeout_s);
}
void FromJson(const json& j, msg::ColumnCommand* m) {
  CheckObject(j, "column command");
  if (j.contains("kind")) m->kind(kColumnKind.Parse(j["kind"], "kind"));
  SEMVS_READ(j, m, value);
}
void FromJson(const json& j, msg::GrabRequest* m) {
  CheckObject(j, "grab");
  SEMVS_READ(j, m, count);
}
void FromJson(const json& j, msg::DfdRequest* m) {
  CheckObject(j, "dfd");
  if (j.contains("kind")) m->kind(kDfdKind.Parse(j["kind"], "kind"));
  if (j.contains("function")) m->function(kDfdFunction.Parse(j["function"], "function"));
  SEMVS_READ(j, m, z_from_um); SEMVS_READ(j, m, z_to_um); SEMVS_READ(j, m, z_step_um);
  SEMVS_READ(j, m, output_file);
}
void FromJson(const json& j, msg::ServoRequest* m) {
  CheckObject(j, "servo");
  if (j.contains("kind")) m->kind(kServoKind.Parse(j["kind"], "kind"));
  if (j.contains("law")) m->law(kServoLaw.Parse(j["law"], "law"));
  if (j.contains("jacobian")) m->jacobian(kServoJacobian.Parse(j["jacobian"], "jacobian"));
  SEMVS_READ(j, m, gain); SEMVS_READ(j, m, mu);
  SEMVS_READ(j, m, dof_mask); SEMVS_READ(j, m, coarse);
}
void FromJson(const json& j, msg::AutofocusRequest* m) {
  CheckObject(j, "autofocus");
  SEMVS_READ(j, m, method); SEMVS_READ(j, m, wd_min_mm); SEMVS_READ(j, m, wd_max_mm); SEMVS_READ(j, m, function);
  SEMVS_READ(j, m, roi_x); SEMVS_READ(j, m, roi_y); SEMVS_READ(j, m, roi_width); SEMVS_READ(j, m, roi_height);
  SEMVS_READ(j, m, cancel);
}
void FromJson(const json& j, msg::CalibrationRequest* m) {
  CheckObject(j, "calibration");
  SEMVS_READ(j, m, model); SEMVS_READ(j, m, distortion); SEMVS_READ(j, m, pattern); SEMVS_READ(j, m, images_dir);
  SEMVS_READ(j, m, views);
}
void FromJson(const json& j, msg::TrackerRequest* m) {
  CheckObject(j, "tracker");
  if (j.contains("track_method")) m->track_method(kTrackMethod.Parse(j["track_method"], "track_method"));
  if (j.contains("track_warp")) m->track_warp(kTrackWarp.Parse(j["track_warp"], "track_warp"));
  SEMVS_READ(j, m, roi_x); SEMVS_READ(j, m, roi_y); SEMVS_READ(j, m, roi_width); SEMVS_READ(j, m, roi_height);
}
void FromJson(const json& j, msg::SupervisorRequest* m) {
  CheckObject(j, "supervisor");
  if (j.contains("kind")) m->kind(kSupKind.Parse(j["kind"], "kind"));
  ReadPose(j, "start_offset", &m->start_offset());
  SEMVS_READ(j, m, move_to_start); SEMVS_READ(j, m, coarse); SEMVS_READ(j, m, max_iterations);
  if (j.contains("mode")) m->mode(kSupMode.Parse(j["mode"], "mode"));
  if (j.contains("law")) m->law(kSupLaw.Parse(j["law"], "law"));
}

}  // namespace semvs::console
