// Fuzz target: every IDL -> core converter, fed bytes off the wire. The
// first byte picks a message type; the rest is a CDR payload (encapsulation
// included) that the type's generated TypeSupport deserialises exactly as a
// DataReader does, then the service's converter runs on the sample. Each
// converter must refuse (a Status, or the InputError its service turns into
// a refusal reply) or give values that hold the core type's invariants; the
// stage command is also executed, and the stage must stay finite and inside
// its travel. `SEMVS_FUZZ_WRITE_SEEDS=DIR` writes the seed corpus (valid
// messages of every type) and exits.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "semvs/common/check.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/types.h"
#include "semvs/stage/backend.h"
#include "semvs/tracker/session.h"
#include "servo/service/depth_map_input.h"
#include "calibration/service/calibration_msg.h"
#include "dfd/service/dfd_msg.h"
#include "imaging/service/imaging_msg.h"
#include "servo/service/servo_msg.h"
#include "stage/service/stage_msg.h"
#include "supervisor/service/supervisor_msg.h"
#include "tracker/service/tracker_msg.h"

namespace {
using namespace semvs;

void Require(bool ok) {
  if (!ok) std::abort();  // an invariant of the converted value failed
}
bool Finite(const Pose6& p) {
  return std::isfinite(p.x_um) && std::isfinite(p.y_um) && std::isfinite(p.z_um) && std::isfinite(p.rx_rad) &&
         std::isfinite(p.ry_rad) && std::isfinite(p.rz_rad);
}

// The sample a DataReader would hand over, or false (a malformed payload).
template <typename T>
bool Decode(const uint8_t* data, size_t size, T* out) {
  static typename dds::TypeSupportOf<T>::type type;
  if (size == 0) return false;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  return type.deserialize(&payload, out);
}

template <typename T>
std::vector<uint8_t> Encode(T m) {
  typename dds::TypeSupportOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&m)());
  if (!type.serialize(&m, &payload)) std::abort();
  return {payload.data, payload.data + payload.length};
}

// A length-prefixed chunk (u16 little endian) of the input, or the rest.
struct Chunks {
  const uint8_t* p;
  size_t left;
  std::pair<const uint8_t*, size_t> Next() {
    if (left < 2) return {p, 0};
    size_t n = p[0] | (size_t(p[1]) << 8);
    p += 2, left -= 2;
    n = std::min(n, left);
    const auto out = std::make_pair(p, n);
    p += n, left -= n;
    return out;
  }
};

// dds::FromMsg(Frame): a refusal, or an image of the header's size and
// encoding holding the payload's rows, with a finite non-negative pixel size.
void CheckFrame(const msg::Frame& m) {
  const Result<Frame> f = dds::FromMsg(m);
  if (!f.ok()) return;
  const bool mono16 = m.encoding() == "mono16";
  Require(f->image.type() == (mono16 ? CV_16UC1 : CV_8UC1));
  Require(f->image.cols == int(m.width()) && f->image.rows == int(m.height()));
  const size_t row = size_t(m.width()) * (mono16 ? 2 : 1);
  for (int r = 0; r < f->image.rows; ++r)
    Require(std::memcmp(f->image.ptr(r), m.pixels().data() + size_t(r) * m.step(), row) == 0);
  Require(std::isfinite(f->pixel_size_um) && f->pixel_size_um >= 0);
}

// stage::FromMsg then the simulated stage executes it: refused (InputError,
// or a Status) or run, and the stage stays finite and inside its travel.
void CheckStageCommand(const msg::StageCommand& m) {
  stage::Command c;
  try {
    c = stage::FromMsg(m, 1);
  } catch (const InputError&) {
    return;
  }
  Require(c.requester == m.id().requester());
  stage::StageOptions options;
  options.time_mode = stage::TimeMode::kRealTime;
  stage::SimStage s(options, 0.0);
  (void)s.Execute(c, 0.0);
  for (double t : {0.01, 0.5, 3.0}) {
    const Vector6d q = s.Poll(t).status.pose.AsVector();
    for (int i = 0; i < 6; ++i) {
      Require(std::isfinite(q[i]));
      const stage::Range& r = options.limits.travel[i];
      const double tol = 10 * options.Resolution(i);
      Require(q[i] >= r.min - tol && q[i] <= r.max + tol);
    }
  }
}

// WithGains / WithLaw: InputError, or options that are valid.
void CheckServoRequest(const msg::ServoRequest& m) {
  for (int which = 0; which < 2; ++which) {
    try {
      const servo::ServoOptions o = which ? servo::WithLaw(m, {}) : servo::WithGains(m, {});
      std::string why;
      Require(o.IsValid(&why));
      Require(std::isfinite(o.gain) && std::isfinite(o.mu));
    } catch (const InputError&) {
    }
  }
  if (m.use_frame()) CheckFrame(m.desired());
}

// tracker::FromMsg then a session on its reference (the service's path):
// InputError or a refusal, never a crash; the enums come back in range.
void CheckTrackerRequest(const msg::TrackerRequest& m) {
  tracker::TemplateRequest r;
  try {
    r = tracker::FromMsg(m);
  } catch (const InputError&) {
    return;
  }
  Require(tracker::ToMsg(r.method) != msg::TRACK_METHOD_UNSET && tracker::ToMsg(r.warp) != msg::TRACK_WARP_UNSET);
  Frame ref;
  if (r.reference) {
    ref = *r.reference;
  } else {
    ref.image.create(48, 64, CV_8UC1);
    for (int y = 0; y < ref.image.rows; ++y)
      for (int x = 0; x < ref.image.cols; ++x) ref.image.at<uint8_t>(y, x) = uint8_t((x * 37 + y * 91) ^ (x * y));
    ref.pixel_size_um = 0.5;
  }
  tracker::SessionOptions so;
  so.tracker.method = r.method;
  so.tracker.warp = r.warp;
  so.intrinsics = {tracker::ProjectionModel::kParallel, 1, 1, (ref.image.cols - 1) * 0.5, (ref.image.rows - 1) * 0.5};
  so.reference_depth_um = 10000;
  so.camera_T_stage = tracker::SessionOptions::DefaultCameraTStage(so.reference_depth_um);
  so.depth_source = tracker::DepthSource::kNone;
  (void)tracker::TrackingSession::Create(ref, r.roi, so);
}

// The tracker's calibration input: a refusal, nothing, or valid intrinsics.
void CheckCalibrationResult(const msg::CalibrationResult& m) {
  const auto k = tracker::IntrinsicsFromMsg(m);
  if (!k.ok() || !k->has_value()) return;
  std::string why;
  Require((*k)->IsValid(&why));
  Require(std::isfinite((*k)->px) && (*k)->px > 0 && std::isfinite((*k)->py) && (*k)->py > 0);
}

// The tracker's depth input: nothing, or a finite depth with a positive finite std.
void CheckSharpnessEstimate(const msg::SharpnessEstimate& m) {
  const auto d = tracker::DepthFromMsg(m);
  if (!d) return;
  Require(std::isfinite(d->first) && std::isfinite(d->second) && d->second > 0);
}

// dfd::FromMsg(DfdFunction): a refusal or a function that maps back to the same value.
void CheckDfdRequest(const msg::DfdRequest& m) {
  const auto f = dfd::FromMsg(m.function());
  if (f.ok()) Require(dfd::ToMsg(*f) == m.function());
}

// calibration::FromMsg copies the request (the service then refuses any
// `views` outside [3, 12], a wrapped negative one included, and parses the
// pattern and model names with their own checks).
void CheckCalibrationRequest(const msg::CalibrationRequest& m) {
  const calibration::CalibrationJobRequest r = calibration::FromMsg(m);
  Require(r.images_dir == m.images_dir() && r.pattern == m.pattern() && r.model == m.model());
  Require(r.hand_eye == m.hand_eye() && r.views == static_cast<int>(m.views()));
}

// imaging::SettingOf then the column control: a refusal or a valid state.
void CheckColumnCommand(const msg::ColumnCommand& m) {
  const auto setting = imaging::SettingOf(m.kind());
  if (!setting.ok()) return;
  const auto state = sim::ApplyColumnSetting(sim::ColumnState{}, *setting, m.value());
  if (!state.ok()) return;
  std::string why;
  Require(state->IsValid(&why));
  Require(std::isfinite(state->working_distance_mm) && std::isfinite(state->magnification) &&
          std::isfinite(state->dwell_time_us) && state->frame_averaging >= 1);
}

// The supervisor's mode and law: InputError, nothing (UNSET), or a value that maps back.
void CheckSupervisorRequest(const msg::SupervisorRequest& m) {
  try {
    if (const auto mode = supervisor::ModeFromMsg(m.mode())) Require(supervisor::ToMsg(*mode) == m.mode());
  } catch (const InputError&) {
  }
  try {
    if (const auto law = supervisor::LawFromMsg(m.law())) Require(supervisor::ToMsg(*law) == m.law());
  } catch (const InputError&) {
  }
}

// supervisor::ToAcquired over a frame, a servo output, a dfd estimate and a
// tracker state from the wire: a refusal or an 8-bit image of the frame's size.
void CheckAcquired(const uint8_t* data, size_t size) {
  if (size < 1) return;
  const bool with_servo = data[0] & 1, with_tracker = data[0] & 2;
  Chunks in{data + 1, size - 1};
  supervisor::AcquiredMsg a;
  const auto [f, nf] = in.Next();
  if (!Decode(f, nf, &a.frame)) return;
  const auto [s, ns] = in.Next();
  if (ns && !Decode(s, ns, &a.servo)) return;
  const auto [d, nd] = in.Next();
  if (nd && !Decode(d, nd, &a.dfd)) return;
  if (in.left && !Decode(in.p, in.left, &a.tracker)) return;
  const Result<supervisor::Acquired> r = supervisor::ToAcquired(a, with_servo, with_tracker);
  if (!r.ok()) return;
  Require(r->image.type() == CV_8UC1 && r->image.cols == int(a.frame.width()) && r->image.rows == int(a.frame.height()));
  if (with_servo) Require(r->servo.period_s > 0);
}

// The servo's desired depth from the dfd's depth map: a refusal, or a depth
// image of the map's size, finite and > 0 everywhere, with a 0/255 mask.
void CheckDepthMap(const msg::DepthMap& m) {
  const Result<servo::DesiredDepth> d = servo::DesiredDepthFromMsg(m);
  if (!d.ok()) return;
  Require(d->depth_um.type() == CV_32FC1 && d->mask.type() == CV_8UC1);
  Require(d->depth_um.cols == int(m.width()) && d->depth_um.rows == int(m.height()) &&
          d->mask.size() == d->depth_um.size());
  for (int r = 0; r < d->depth_um.rows; ++r)
    for (int c = 0; c < d->depth_um.cols; ++c) {
      const float z = d->depth_um.at<float>(r, c);
      Require(std::isfinite(z) && z > 0);
      const uint8_t k = d->mask.at<uint8_t>(r, c);
      Require(k == 0 || k == 255);
    }
}

struct Entry {
  const char* name;
  std::function<void(const uint8_t*, size_t)> run;
  std::vector<std::vector<uint8_t>> seeds;
};

template <typename T>
std::function<void(const uint8_t*, size_t)> Run(void (*check)(const T&)) {
  return [check](const uint8_t* d, size_t n) {
    T m;
    if (Decode(d, n, &m)) check(m);
  };
}

msg::Frame SmallFrame(const char* encoding, uint32_t w, uint32_t h) {
  msg::Frame f;
  const uint32_t bpp = std::string(encoding) == "mono16" ? 2 : 1;
  f.width(w), f.height(h), f.step(w * bpp), f.encoding(encoding), f.pixel_size_um(0.5);
  f.magnification(1000), f.working_distance_mm(10);
  std::vector<uint8_t> px(size_t(w) * h * bpp);
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(i * 31 + 7);
  f.pixels(px);
  return f;
}

std::vector<uint8_t> Prefixed(const std::vector<uint8_t>& b) {
  std::vector<uint8_t> out{uint8_t(b.size() & 0xff), uint8_t(b.size() >> 8)};
  out.insert(out.end(), b.begin(), b.end());
  return out;
}

std::vector<Entry> MakeEntries() {
  std::vector<Entry> e;
  e.push_back({"frame", Run(&CheckFrame), {Encode(SmallFrame("mono8", 8, 4)), Encode(SmallFrame("mono16", 4, 4))}});
  msg::StageCommand sc;
  sc.kind(msg::STAGE_MOVE_ABSOLUTE), sc.target().x_um(100), sc.target().rz_rad(0.01);
  msg::StageCommand sv;
  sv.kind(msg::STAGE_VELOCITY), sv.twist().vx_um_s(50), sv.timeout_s(0.5), sv.id().requester("0f0e");
  e.push_back({"stage_command", Run(&CheckStageCommand), {Encode(sc), Encode(sv)}});
  msg::ServoRequest sr;
  sr.kind(msg::SERVO_SET_LAW), sr.law(msg::SERVO_LAW_LM), sr.jacobian(msg::SERVO_JACOBIAN_MEAN), sr.gain(0.5),
      sr.mu(0.01), sr.dof_mask(0x3f);
  e.push_back({"servo_request", Run(&CheckServoRequest), {Encode(sr)}});
  msg::TrackerRequest tr;
  tr.roi_x(8), tr.roi_y(8), tr.roi_width(32), tr.roi_height(24), tr.track_method(msg::TRACK_METHOD_ZNCC);
  msg::TrackerRequest tf = tr;
  tf.use_frame(true), tf.reference(SmallFrame("mono8", 40, 40)), tf.track_warp(msg::TRACK_WARP_AFFINE);
  e.push_back({"tracker_request", Run(&CheckTrackerRequest), {Encode(tr), Encode(tf)}});
  msg::CalibrationResult cr;
  cr.valid(true), cr.model("parallel"), cr.px(2), cr.py(2), cr.u0(256), cr.v0(256);
  e.push_back({"calibration_result", Run(&CheckCalibrationResult), {Encode(cr)}});
  msg::SharpnessEstimate se;
  se.depth_valid(true), se.depth_um(12.5), se.depth_std_um(2), se.function("brenner");
  e.push_back({"sharpness_estimate", Run(&CheckSharpnessEstimate), {Encode(se)}});
  msg::DfdRequest dr;
  dr.function(msg::DFD_FUNCTION_BRENNER);
  e.push_back({"dfd_request", Run(&CheckDfdRequest), {Encode(dr)}});
  msg::CalibrationRequest cq;
  cq.model("perspective"), cq.pattern("chessboard:7x5:100"), cq.views(6), cq.distortion("radial");
  e.push_back({"calibration_request", Run(&CheckCalibrationRequest), {Encode(cq)}});
  msg::ColumnCommand cc;
  cc.kind(msg::COLUMN_SET_WORKING_DISTANCE), cc.value(12);
  e.push_back({"column_command", Run(&CheckColumnCommand), {Encode(cc)}});
  msg::SupervisorRequest sq;
  sq.mode(msg::SUP_MODE_CONTINUOUS), sq.law(msg::SUP_LAW_POSE);
  e.push_back({"supervisor_request", Run(&CheckSupervisorRequest), {Encode(sq)}});
  std::vector<uint8_t> acq{3};
  for (const auto& part : {Encode(SmallFrame("mono8", 8, 8)), Encode(msg::ServoOutput{}), Encode(msg::SharpnessEstimate{})}) {
    const auto p = Prefixed(part);
    acq.insert(acq.end(), p.begin(), p.end());
  }
  const auto ts = Encode(msg::TrackerState{});
  acq.insert(acq.end(), ts.begin(), ts.end());
  e.push_back({"acquired", CheckAcquired, {acq}});
  msg::DepthMap dm;
  dm.width(3), dm.height(2), dm.height_um({1, 2, 3, 4, 5, 6}), dm.mask({255, 255, 0, 255, 0, 255});
  dm.working_distance_mm(10), dm.best_focus_z_um(20), dm.coverage(4.0 / 6);
  e.push_back({"depth_map", Run(&CheckDepthMap), {Encode(dm)}});
  return e;
}

const std::vector<Entry>& Entries() {
  static const std::vector<Entry> e = MakeEntries();
  return e;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("SEMVS_FUZZ_WRITE_SEEDS");
  if (!dir) return 0;
  const auto& entries = Entries();
  for (size_t i = 0; i < entries.size(); ++i)
    for (size_t k = 0; k < entries[i].seeds.size(); ++k) {
      std::ofstream out(std::string(dir) + "/" + entries[i].name + "-" + std::to_string(k) + ".bin", std::ios::binary);
      out.put(char(i));
      out.write(reinterpret_cast<const char*>(entries[i].seeds[k].data()), std::streamsize(entries[i].seeds[k].size()));
    }
  std::exit(0);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 16) return -1;
  const auto& entries = Entries();
  entries[data[0] % entries.size()].run(data + 1, size - 1);
  return 0;
}
