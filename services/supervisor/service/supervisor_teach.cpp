#include "supervisor_teach.h"

#include <chrono>
#include <cstdio>

#include "semvs/common/log.h"
#include "semvs/dds/convert.h"
#include "semvs/dds/topics.h"

namespace semvs::supervisor {

using namespace std::chrono_literals;
namespace topics = dds::topics;

Teacher::Teacher(dds::Participant& p, const Options& o, DdsPositionIo& io, dds::HealthMonitor& health,
                 std::function<void()> check)
    : o_(o), io_(io), health_(health), check_(std::move(check)),
      // Lenient: the model and column state are transient local, written once;
      // one that arrives before the writer's health is bound is still taken.
      dfd_from_(health, "dfd", "dfd models and depth maps", false),
      imaging_from_(health, "imaging", "imaging column states", false),
      dfd_replies_(health, "dfd", "dfd replies"),
      imaging_replies_(health, "imaging", "imaging command replies") {
  dfd_ = std::make_unique<dds::Client<msg::DfdRequest, msg::DfdReply>>(p, topics::kDfdRequest);
  imaging_command_ = std::make_unique<dds::Client<msg::ColumnCommand, msg::ColumnReply>>(p, topics::kImagingCommand);
  depth_map_ = p.MakeReader<msg::DepthMap>(topics::kDfdDepthMap, dds::qos::kState);
  dfd_model_ = p.MakeReader<msg::DfdModel>(topics::kDfdModel, dds::qos::kState);
  column_state_ = p.MakeReader<msg::ColumnState>(topics::kImagingState, dds::qos::kState);
  dfd_->SetWaitCheck(check_);
  dfd_->BindServer(dfd_replies_);
  imaging_command_->BindServer(imaging_replies_);
}

Teacher::~Teacher() = default;

// The desired image at the goal, its G*, the optics (learned or configured:
// refused with neither), the height map, the G peak.
TaughtGoal Teacher::Teach(msg::SupervisorReply* rep) {
  io_.PublishStatus("teach", 0, {}, "recording the desired image");
  // The servo still has no (or an old) desired image: its output is not used here.
  AcquiredMsg a = io_.AcquireMsg(std::nullopt, /*with_servo=*/false);
  if (a.dfd.status() != msg::REPLY_OK && a.dfd.status() != msg::REPLY_ACCEPTED)
    throw std::runtime_error("no gradient on the desired image: " + a.dfd.message());
  TaughtGoal goal;
  // The desired image first: viewers match it to the frames they just saw.
  std::string servo_said = SetDesired(a.frame);
  goal.optics = Optics(a.frame);
  FillOptics(goal.optics, rep);
  std::string map_note;
  if (WantDepthMap(servo_said, &map_note)) {
    const msg::DepthMap map = MeasureDepthMap(a.frame, goal.optics.depth_of_field_um, rep);
    servo_said = SetDesiredOnMap(a.frame, map);
    goal.map = map;
    map_note = "; height map measured (" + std::to_string(map.frames()) + " frames, coverage " +
               std::to_string(map.coverage()) + ")";
  }
  FillPriors(servo_said, rep);
  goal.desired = a.frame;
  goal.servo_writer = health_.BoundWriter("servo");
  io_.set_desired(a.frame);
  goal.g_desired = a.dfd.gradient_g();
  goal.goal_pose = a.frame.stage_pose_known() ? std::optional<Pose6>(dds::FromMsg(a.frame.stage_pose())) : std::nullopt;
  std::string peak_note;
  if (o_.teach_g_peak) {
    const GPeakOptions gpo;
    const double h = gpo.step_fraction * goal.optics.depth_of_field_um;
    char steps[96];
    std::snprintf(steps, sizeof steps, "; G sampled at +-%.2f, +-%.2f um", h, 2 * h);
    peak_note = steps;
    auto off = MeasureGPeak(io_, goal.optics.depth_of_field_um, gpo);
    if (!off.ok()) throw RunStopped{off.status()};  // an abort, a lost service, a refused move
    if (off->measured) {
      goal.g_peak_offset_um = off->offset_um;
      peak_note += "; G peaks " + std::to_string(off->offset_um) + " um from the goal";
    } else {
      peak_note += "; G peak not measured (" + off->why + "): z aims at the peak";
    }
  }
  rep->status().message("taught: frame " + std::to_string(a.frame.header().seq()) + ", G* = " +
                        std::to_string(goal.g_desired) + "; optics " + goal.optics.source + peak_note + map_note +
                        "; servo depth: " + rep->height_map_source());
  return goal;
}

// The latest DfdModel with learned optics seen on rt/semvs/dfd/model.
std::optional<msg::DfdModel> Teacher::LearnedModel() {
  msg::DfdModel m;
  while (dds::TakeNextBound(*dfd_model_, dfd_from_, &m))
    if (m.optics_valid() && m.aperture_radius_um() > 0) model_ = m;
  return model_;
}

// The depth of field for `goal`'s working distance and pixel size: the dfd's
// learned aperture (after a training sweep when none was learned yet and
// teach_learn_optics allows), else the configured aperture_radius_um; with
// neither the teach is refused (the G-peak and z step sizes need it).
OpticsPrior Teacher::Optics(const msg::Frame& goal) {
  const bool dfd_up = health_.IsHealthy("dfd");
  // The model is transient local: a supervisor started after dfd's training gets it on match.
  if (!LearnedModel() && dfd_up && dfd_model_->WaitForMatch(1, 2000ms)) {
    msg::DfdModel m;
    if (dds::WaitTakeBound(*dfd_model_, dfd_from_, &m, 500ms) && m.optics_valid() && m.aperture_radius_um() > 0)
      model_ = m;
  }
  if (!LearnedModel() && o_.teach_learn_optics != "off") {
    if (o_.teach_learn_optics == "on" && !dfd_up)
      throw std::runtime_error("teach_learn_optics is on but the dfd service is not running (it learns the optics)");
    if (dfd_up) LearnOptics();
  }
  OpticsPrior p;
  const double s_um = goal.pixel_size_um(), w_um = goal.working_distance_mm() * 1000;
  if (auto m = LearnedModel()) {
    p.learned = true;
    p.aperture_radius_um = m->aperture_radius_um();
    p.aperture_radius_std_um = m->aperture_radius_std_um();
    p.source = "learned: rt/semvs/dfd/model (dfd training sweep), aperture " + std::to_string(p.aperture_radius_um) +
               " +- " + std::to_string(p.aperture_radius_std_um) + " um";
  } else if (o_.aperture_radius_um > 0) {
    p.aperture_radius_um = o_.aperture_radius_um;
    p.source = "configured: aperture_radius_um " + std::to_string(o_.aperture_radius_um) + " um";
  } else {
    throw std::runtime_error(
        "no optics for the G-peak and z step sizes: dfd has published no learned model on rt/semvs/dfd/model "
        "(teach_learn_optics=" + o_.teach_learn_optics + (dfd_up ? "" : ", dfd not healthy: " + DfdHealth()) +
        ") and aperture_radius_um is not configured");
  }
  if (!(s_um > 0 && w_um > 0)) throw std::runtime_error("the goal frame carries no pixel size or working distance");
  p.depth_of_field_um = 2 * s_um * w_um / p.aperture_radius_um;
  p.depth_of_field_std_um = p.depth_of_field_um * p.aperture_radius_std_um / p.aperture_radius_um;
  return p;
}

// dfd's health as the monitor last saw it ("not running" when never seen).
std::string Teacher::DfdHealth() {
  const auto all = health_.Snapshot();
  const auto it = all.find("dfd");
  if (it == all.end() || !it->second.alive) return "not running";
  return std::string(dds::ToString(it->second.last.level())) +
         (it->second.last.message().empty() ? "" : " (" + it->second.last.message() + ")");
}

// DFD_TRAIN_SWEEP about the current pose (dfd moves the stage and brings it
// back), imaging streaming; then waits for the model it publishes.
void Teacher::LearnOptics() {
  const double h = o_.optics_sweep_half_um;
  msg::DfdRequest r;
  r.kind(msg::DFD_TRAIN_SWEEP);
  r.z_from_um(-h);
  r.z_to_um(h);
  r.z_step_um(2 * h / (o_.optics_sweep_frames - 1));
  io_.PublishStatus("teach", 0, {}, "learning the optics: dfd training sweep of " +
                                        std::to_string(o_.optics_sweep_frames) + " frames over +-" +
                                        std::to_string(h) + " um");
  const Result<msg::DfdReply> done = SweepWhileStreaming(r);
  if (!done.ok()) throw std::runtime_error("optics training sweep: " + done.status().ToString());
  // dfd's reply says why the optics were not learned ("optics not learned: ..."):
  // no model with them will come, so say so now.
  const std::string& said = done->status().message();
  const size_t why = said.find("optics not learned: ");
  if (done->status().code() != msg::REPLY_OK || why != std::string::npos)
    throw std::runtime_error("the optics could not be learned: dfd's training sweep of " +
                             std::to_string(o_.optics_sweep_frames) + " frames over +-" + std::to_string(h) +
                             " um: " + (why != std::string::npos ? said.substr(why) : said));
  const auto deadline = dds::Clock::now() + 10s;
  while (!LearnedModel() && dds::Clock::now() < deadline) {
    check_();
    msg::DfdModel m;
    if (dds::WaitTakeBound(*dfd_model_, dfd_from_, &m, 100ms) && m.optics_valid() && m.aperture_radius_um() > 0)
      model_ = m;
  }
  if (!LearnedModel())
    throw std::runtime_error("optics training sweep: dfd learned no optics (" + done->status().message() + ")");
}

std::string Teacher::EnsureServoHasGoal(TaughtGoal* goal) {
  const std::string now = health_.BoundWriter("servo");
  if (now.empty() || now == goal->servo_writer) return "";
  if (goal->map) {
    SetDesiredOnMap(goal->desired, *goal->map);
  } else {
    SetDesired(goal->desired);
  }
  const std::string what = "the servo was restarted since the teach (" + goal->servo_writer + " -> " + now +
                           "): its desired image was sent again" + (goal->map ? " with the measured height map" : "");
  goal->servo_writer = now;
  return what;
}

// SERVO_SET_DESIRED with `f`; returns the servo's reply message (it names
// the depth and the camera-to-stage transform it used).
std::string Teacher::SetDesired(const msg::Frame& f) {
  msg::ServoRequest sr;
  sr.kind(msg::SERVO_SET_DESIRED);
  sr.use_frame(true);
  sr.desired(f);
  auto r = io_.servo().Call(sr, 20s);
  if (!r.ok()) throw std::runtime_error("servo refused the desired image: " + r.status().message());
  return r->status().message();
}

// Whether this teach measures a height map (teach_depth_map); `note` says
// why not when it does not. A servo that takes maps from the topic says so
// in its SET_DESIRED reply.
bool Teacher::WantDepthMap(const std::string& servo_said, std::string* note) {
  if (o_.teach_depth_map == "off") return false;
  const bool takes_topic = servo_said.find(topics::kDfdDepthMap) != std::string::npos;
  if (o_.teach_depth_map == "on") {
    if (!health_.IsHealthy("dfd"))
      throw std::runtime_error("teach_depth_map is on but the dfd service is not running (it measures the map)");
    if (!takes_topic)
      throw std::runtime_error(std::string("teach_depth_map is on but the servo does not take maps from ") +
                               topics::kDfdDepthMap + " (start it with --set height_map_source=topic); it said: " +
                               servo_said);
    return true;
  }
  if (!takes_topic) return false;  // the servo has its own depth (a file, or none)
  if (!health_.IsHealthy("dfd")) {
    *note = "; no height map measured: the dfd service is not running";
    return false;
  }
  return true;
}

// DFD_DEPTH_MAP at the current pose: a focus sweep of 41 frames over ±1.6
// depths of field through the stage (dfd returns it to the start), imaging
// streaming for its duration. Returns the published map of this sweep.
msg::DepthMap Teacher::MeasureDepthMap(const msg::Frame& goal, double depth_of_field_um, msg::SupervisorReply* rep) {
  const auto t0 = dds::Clock::now();
  const double half_um = 1.6 * depth_of_field_um;
  msg::DfdRequest r;
  r.kind(msg::DFD_DEPTH_MAP);
  r.z_from_um(-half_um);
  r.z_to_um(half_um);
  r.z_step_um(2 * half_um / 40);
  io_.PublishStatus("teach", 0, {}, "measuring the height map: focus sweep of 41 frames over +-" +
                                        std::to_string(half_um) + " um");
  const Result<msg::DfdReply> done = SweepWhileStreaming(r);
  if (!done.ok()) throw std::runtime_error("depth map: " + done.status().ToString());
  if (done->status().code() != msg::REPLY_OK) throw std::runtime_error("depth map: dfd: " + done->status().message());
  msg::DepthMap map;
  bool got = false;
  const auto deadline = dds::Clock::now() + 10s;
  while (!got && dds::Clock::now() < deadline) {
    check_();
    if (dds::WaitTakeBound(*depth_map_, dfd_from_, &map, 100ms)) got = map.frame_seq() > goal.header().seq();
  }
  if (!got) throw std::runtime_error("depth map: dfd replied OK but no new map on rt/semvs/dfd/depth_map");
  rep->height_map_measured(true);
  rep->height_map_coverage(map.coverage());
  rep->height_map_frames(map.frames());
  rep->height_map_sweep_s(std::chrono::duration<double>(dds::Clock::now() - t0).count());
  return map;
}

// Sends `r` to dfd and waits its final reply (the check between waits).
Result<msg::DfdReply> Teacher::CallDfd(const msg::DfdRequest& r) {
  uint64_t id = 0;
  Result<msg::DfdReply> done = dfd_->Call(r, 20s, &id);
  const auto deadline = dds::Clock::now() + 600s;
  while (done.ok() && done->status().code() == msg::REPLY_ACCEPTED) {
    do {
      check_();
      if (dds::Clock::now() > deadline) return Timeout("no dfd sweep result within 600 s");
      done = dfd_->WaitReply(id, 1000ms);
    } while (!done.ok() && done.status().code() == StatusCode::kTimeout);
  }
  return done;
}

// Sends the sweep `r` to dfd with imaging streaming (a dfd sweep takes the
// frames scanned at each z); streaming is switched back off on every path
// if it was off.
Result<msg::DfdReply> Teacher::SweepWhileStreaming(const msg::DfdRequest& r) {
  const bool was_streaming = StreamingNow();
  if (!was_streaming) SetStreaming(true);
  struct Restore {
    Teacher* t;
    bool on;
    ~Restore() {
      if (on) return;
      try {
        t->SetStreaming(false);
      } catch (const std::exception& e) {
        spdlog::warn("imaging streaming off: {}", e.what());
      }
    }
  } restore{this, was_streaming};
  return CallDfd(r);
}

// Imaging's stream mode on/off.
void Teacher::SetStreaming(bool on) {
  msg::ColumnCommand c;
  c.kind(msg::COLUMN_SET_STREAMING);
  c.value(on ? 1 : 0);
  auto r = imaging_command_->Call(c, 10s);
  if (!r.ok())
    throw std::runtime_error(std::string("imaging: streaming ") + (on ? "on" : "off") + ": " + r.status().ToString());
  if (r->status().code() != msg::REPLY_OK)
    throw std::runtime_error(std::string("imaging refused streaming ") + (on ? "on" : "off") + ": " +
                             r->status().message());
  column_ = r->state();
}

// Whether imaging streams (its latest column state; false when none was seen).
bool Teacher::StreamingNow() {
  ImagingModel();  // refreshes column_
  return column_ && column_->streaming();
}

// SET_DESIRED again until the servo names `map` (it reaches the servo
// asynchronously); the servo's reply message.
std::string Teacher::SetDesiredOnMap(const msg::Frame& f, const msg::DepthMap& map) {
  const std::string want = std::string(topics::kDfdDepthMap) + " (frame " + std::to_string(map.frame_seq()) + ",";
  const auto deadline = dds::Clock::now() + 20s;
  std::string said;
  do {
    check_();
    said = SetDesired(f);
    if (said.find(want) != std::string::npos) return said;
  } while (dds::Clock::now() < deadline);
  throw std::runtime_error("the servo did not take the measured depth map within 20 s; it said: " + said);
}

std::string Teacher::ImagingModel() {
  msg::ColumnState st;
  if (!column_) {
    if (dds::WaitTakeBound(*column_state_, imaging_from_, &st, 2000ms)) column_ = st;
  }
  while (dds::TakeNextBound(*column_state_, imaging_from_, &st)) column_ = st;
  if (!column_) return "";
  return column_->projection() == msg::PROJECTION_PERSPECTIVE ? "perspective" : "parallel";
}

void FillPriors(const std::string& servo_said, msg::SupervisorReply* rep) {
  const std::string depth_key = "; depth: ", cts_key = ", camera_T_stage ";
  const size_t d = servo_said.find(depth_key), c = servo_said.rfind(cts_key);
  if (d != std::string::npos && c != std::string::npos && c > d) {
    rep->height_map_source(servo_said.substr(d + depth_key.size(), c - d - depth_key.size()));
    rep->camera_t_stage_source(servo_said.substr(c + cts_key.size()));
  } else {
    rep->height_map_source("unknown (servo: " + servo_said + ")");
    rep->camera_t_stage_source("unknown");
  }
}

void FillOptics(const OpticsPrior& optics, msg::SupervisorReply* rep) {
  rep->optics_source(optics.source);
  rep->optics_depth_of_field_um(optics.depth_of_field_um);
  rep->optics_depth_of_field_std_um(optics.depth_of_field_std_um);
  rep->optics_aperture_radius_um(optics.aperture_radius_um);
  rep->optics_aperture_radius_std_um(optics.aperture_radius_std_um);
}

}  // namespace semvs::supervisor
