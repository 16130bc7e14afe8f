#include "fuzz_samples.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace semvs::fuzz {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
uint32_t g_stage_device_id = 0;

template <typename T>
T Pick(Fuzz& f, std::initializer_list<T> values) {
  return *(values.begin() + f.Int(0, static_cast<int>(values.size()) - 1));
}

void FillTime(Fuzz& f, msg::Time* t) {
  t->sec(static_cast<int32_t>(f.AnyU32()));
  t->nanosec(f.Chance(0.5) ? f.AnyU32() : static_cast<uint32_t>(f.Int(0, 999999999)));
}

}  // namespace

// ---- values ----

double Fuzz::Absurd() { return Pick(*this, {kNaN, -kNaN, kInf, -kInf, 1e300, -1e300, 1e9, -1e9}); }

double Fuzz::Any() {
  if (Chance(0.5)) return Absurd();
  switch (Int(0, 4)) {
    case 0: return std::numeric_limits<double>::denorm_min();
    case 1: return -0.0;
    case 2: return -Uniform(0, 1e6);
    case 3: return Uniform(-10, 10);
    default: return Uniform(-1e4, 1e4);
  }
}

uint32_t Fuzz::AnyU32() {
  return Pick<uint32_t>(*this, {0u, 1u, 0x80000000u, 0xffffffffu, static_cast<uint32_t>(U64()),
                                static_cast<uint32_t>(Int(2, 5000))});
}

uint64_t Fuzz::AnyU64() {
  return Pick<uint64_t>(*this, {0ull, 1ull, 1ull << 63, ~0ull, U64(), static_cast<uint64_t>(Int(2, 5000))});
}

uint32_t Fuzz::Unknown(uint32_t n_known) {
  return Pick<uint32_t>(*this, {n_known, n_known + static_cast<uint32_t>(Int(1, 1000)), 0x7fffffffu, 0x80000000u,
                                0xffffffffu});
}

std::string Fuzz::String(size_t max_len) {
  switch (Int(0, 6)) {
    case 0: return "";
    case 1: return std::string("a\0b\0", 4);
    case 2: return "\xff\xfe\xc3\x28\xa0\xa1";
    case 3: return "../../../../../../etc/passwd";
    case 4: return "%s%s%n%x{}{0}";
    case 5: return std::string(static_cast<size_t>(Int(0, static_cast<int>(max_len))), 'x');
    default: {
      std::string s(static_cast<size_t>(Int(1, 64)), ' ');
      for (char& c : s) c = static_cast<char>(Int(1, 255));
      return s;
    }
  }
}

std::vector<uint8_t> Fuzz::Bytes(size_t max_len) {
  std::vector<uint8_t> b(static_cast<size_t>(Int(0, static_cast<int>(max_len))));
  for (uint8_t& x : b) x = static_cast<uint8_t>(U64());
  return b;
}

uint64_t SeqSource::Next(Fuzz& f) {
  switch (f.Int(0, 5)) {
    case 0: return last_;                                   // duplicate
    case 1: return last_ > 10 ? last_ - f.Int(1, 10) : 0;   // out of order
    case 2: return 0;
    case 3: return ~0ull - f.Int(0, 3);                     // huge
    default: return last_ += f.Int(1, 3);                   // fresh (sometimes skipping)
  }
}

// ---- well-typed samples ----

void Fill(Fuzz& f, SeqSource& s, msg::MsgHeader* h) {
  FillTime(f, &h->stamp());
  h->frame_id(f.String(64));
  h->seq(s.Next(f));
}

void Fill(Fuzz& f, msg::Pose6* p) {
  p->x_um(f.Any()); p->y_um(f.Any()); p->z_um(f.Any());
  p->rx_rad(f.Any()); p->ry_rad(f.Any()); p->rz_rad(f.Any());
}

void Fill(Fuzz& f, msg::Twist6* t) {
  t->vx_um_s(f.Any()); t->vy_um_s(f.Any()); t->vz_um_s(f.Any());
  t->wx_rad_s(f.Any()); t->wy_rad_s(f.Any()); t->wz_rad_s(f.Any());
}

void FillAbsurd(Fuzz& f, msg::Pose6* p) {
  Fill(f, p);
  switch (f.Int(0, 5)) {
    case 0: p->x_um(f.Absurd()); break;
    case 1: p->y_um(f.Absurd()); break;
    case 2: p->z_um(f.Absurd()); break;
    case 3: p->rx_rad(f.Absurd()); break;
    case 4: p->ry_rad(f.Absurd()); break;
    default: p->rz_rad(f.Absurd()); break;
  }
}

void FillAbsurd(Fuzz& f, msg::Twist6* t) {
  Fill(f, t);
  switch (f.Int(0, 5)) {
    case 0: t->vx_um_s(f.Absurd()); break;
    case 1: t->vy_um_s(f.Absurd()); break;
    case 2: t->vz_um_s(f.Absurd()); break;
    case 3: t->wx_rad_s(f.Absurd()); break;
    case 4: t->wy_rad_s(f.Absurd()); break;
    default: t->wz_rad_s(f.Absurd()); break;
  }
}

void SetStageDeviceId(uint32_t id) { g_stage_device_id = id; }

void Fill(Fuzz& f, SeqSource& s, msg::Health* m) {
  // Names of real services (each is bound to its own participant) and junk.
  m->service(Pick<std::string>(f, {"stage", "imaging", "dfd", "servo", "supervisor", "autofocus", "tracker",
                                   "calibration", "", "servo\n", std::string(64, 'z')}));
  Fill(f, s, &m->header());
  m->lifecycle(f.Enum<msg::LifecycleState>(4));
  m->level(f.Enum<msg::HealthLevel>(5));
  m->message(f.String());
  m->pid(f.AnyU32());
  m->host(f.String(64).substr(0, 64));
}

void Fill(Fuzz& f, SeqSource& s, msg::Frame* m) {
  Fill(f, s, &m->header());
  m->request_id(f.AnyU64());
  m->width(f.Chance(0.5) ? static_cast<uint32_t>(f.Int(0, 80)) : f.AnyU32());
  m->height(f.Chance(0.5) ? static_cast<uint32_t>(f.Int(0, 80)) : f.AnyU32());
  m->encoding(Pick<std::string>(f, {"mono8", "mono16", "rgb8", "", "MONO8", f.String(32)}));
  // step: right, short by one, doubled, 0 or anything.
  m->step(Pick<uint32_t>(f, {m->width(), m->width() - 1, 2 * m->width(), 0u, f.AnyU32()}));
  m->pixel_size_um(f.Any());
  m->magnification(f.Any());
  m->working_distance_mm(f.Any());
  m->dwell_time_us(f.Any());
  m->stage_pose_known(f.Chance(0.5));
  Fill(f, &m->stage_pose());
  // data: empty, random length, or exactly step * height (when small).
  const uint64_t want = static_cast<uint64_t>(m->step()) * m->height();
  if (f.Chance(0.3) && want <= 16384) {
    m->pixels().assign(static_cast<size_t>(want), static_cast<uint8_t>(f.Int(0, 255)));
  } else {
    m->pixels() = f.Bytes(f.Chance(0.2) ? 0 : 8192);
  }
}

void Fill(Fuzz& f, SeqSource& s, msg::PlainFrameInfo* m) {
  m->seq(s.Next(f));
  FillTime(f, &m->stamp());
  m->request_id(f.AnyU64());
  m->width(f.AnyU32());
  m->height(f.AnyU32());
  m->encoding(f.Chance(0.5) ? static_cast<uint32_t>(f.Int(0, 2)) : f.AnyU32());
  m->step(f.AnyU32());
  // Larger than any class's capacity half the time.
  m->payload_bytes(f.Chance(0.5) ? f.AnyU32() : m->step() * m->height());
  m->stage_pose_known(f.Chance(0.5));
  m->pixel_size_um(f.Any());
  m->magnification(f.Any());
  m->working_distance_mm(f.Any());
  m->dwell_time_us(f.Any());
  Fill(f, &m->stage_pose());
}

// Plain frames: the pixels stay as they are (zero, large arrays): the header lies.
void Fill(Fuzz& f, SeqSource& s, msg::FrameS* m) { Fill(f, s, &m->info()); }
void Fill(Fuzz& f, SeqSource& s, msg::FrameM* m) { Fill(f, s, &m->info()); }
void Fill(Fuzz& f, SeqSource& s, msg::FrameL* m) { Fill(f, s, &m->info()); }

void Fill(Fuzz& f, SeqSource& s, sensor_msgs::msg::Image* m) {
  // ROS 2 header: no sequence number (s unused).
  (void)s;
  m->header().stamp().sec(static_cast<int32_t>(f.AnyU32()));
  m->header().stamp().nanosec(f.AnyU32());
  m->header().frame_id(f.String(64));
  m->height(f.AnyU32());
  m->width(f.AnyU32());
  m->encoding(Pick<std::string>(f, {"mono8", "mono16", "bgr8", "", f.String(32)}));
  m->is_bigendian(static_cast<uint8_t>(f.Int(0, 255)));
  m->step(f.AnyU32());
  m->data(f.Bytes(4096));
}

void Fill(Fuzz& f, SeqSource& s, msg::ColumnState* m) {
  Fill(f, s, &m->header());
  m->magnification(f.Any());
  m->working_distance_mm(f.Any());
  m->dwell_time_us(f.Any());
  m->probe_current_pa(f.Any());
  m->frame_averaging(f.AnyU32());
  m->width(f.AnyU32());
  m->height(f.AnyU32());
  m->pixel_size_um(f.Any());
  m->projection(f.Enum<msg::ProjectionModel>(2));
  m->streaming(f.Chance(0.5));
  m->frame_time_s(f.Any());
  m->backend(f.String(64));
}

void Fill(Fuzz& f, SeqSource& s, msg::StageState* m) {
  m->device_id(f.Chance(0.5) ? g_stage_device_id : f.AnyU32());
  Fill(f, s, &m->header());
  Fill(f, &m->pose());
  Fill(f, &m->velocity());
  m->motion(f.Enum<msg::MotionState>(4));
  m->last_command_id(f.AnyU64());
  m->fault(f.String());
}

void Fill(Fuzz& f, SeqSource& s, msg::StageStop* m) {
  uint32_t id = f.AnyU32();
  if (id == g_stage_device_id) id = g_stage_device_id + 1;
  m->device_id(id);
  Fill(f, s, &m->header());
  m->reason(f.String());
}

void Fill(Fuzz& f, SeqSource& s, msg::SharpnessEstimate* m) {
  Fill(f, s, &m->header());
  m->frame_seq(s.Next(f));
  m->function(f.String(64));
  m->value(f.Any());
  m->value_per_pixel(f.Any());
  m->roi_x(f.AnyU32()); m->roi_y(f.AnyU32()); m->roi_width(f.AnyU32()); m->roi_height(f.AnyU32());
  m->gradient_g(f.Any());
  m->dg_dz_per_um(f.Any());
  m->sigma_valid(f.Chance(0.5));
  m->sigma_px(f.Any());
  m->depth_valid(f.Chance(0.5));
  m->depth_um(f.Any());
  m->depth_std_um(f.Any());
  m->noise_level(f.Any());
  m->status(f.Enum<msg::ReplyCode>(6));
  m->message(f.String());
  m->compute_ms(f.Any());
}

void Fill(Fuzz& f, SeqSource& s, msg::DfdModel* m) {
  Fill(f, s, &m->header());
  m->trained(f.Chance(0.5));
  m->best_focus_z_um(f.Any());
  m->sigma_coeffs().resize(static_cast<size_t>(f.Int(0, 40)));
  for (double& c : m->sigma_coeffs()) c = f.Any();
  m->g_coeffs().resize(static_cast<size_t>(f.Int(0, 40)));
  for (double& c : m->g_coeffs()) c = f.Any();
  m->optics_valid(f.Chance(0.5));
  m->sigma_per_um_px(f.Any());
  m->depth_of_field_um(f.Any());
  m->aperture_radius_um(f.Any());
  m->focus_z_um(f.Any());
  m->g_peak_offset_um(f.Any());
  m->start_below_focus(f.Chance(0.5));
  m->side_significance(f.Any());
  m->optics_working_distance_mm(f.Any());
  m->optics_pixel_size_um(f.Any());
}

void Fill(Fuzz& f, SeqSource& s, msg::DepthMap* m) {
  Fill(f, s, &m->header());
  m->frame_seq(s.Next(f));
  m->width(f.Chance(0.5) ? static_cast<uint32_t>(f.Int(0, 40)) : f.AnyU32());
  m->height(f.Chance(0.5) ? static_cast<uint32_t>(f.Int(0, 40)) : f.AnyU32());
  m->height_um().resize(static_cast<size_t>(f.Int(0, 1600)));
  for (float& v : m->height_um()) v = static_cast<float>(f.Any());
  m->confidence().resize(static_cast<size_t>(f.Int(0, 1600)));
  for (float& v : m->confidence()) v = static_cast<float>(f.Any());
  m->mask(f.Bytes(1600));
  m->best_focus_z_um(f.Any());
  m->start_z_um(f.Any());
  m->working_distance_mm(f.Any());
  m->pixel_size_um(f.Any());
  m->coverage(f.Any());
  m->frames(f.AnyU32());
  m->function(f.String(64));
  m->file(f.String(256));
}

void Fill(Fuzz& f, SeqSource& s, msg::ServoOutput* m) {
  Fill(f, s, &m->header());
  m->frame_seq(s.Next(f));
  Fill(f, &m->twist());
  m->dof_mask(static_cast<uint8_t>(f.Int(0, 255)));
  m->error_sq_sum(f.Any());
  m->condition_number(f.Any());
  m->singular_values().resize(static_cast<size_t>(f.Int(0, 12)));  // bound 6: up to twice over
  for (double& v : m->singular_values()) v = f.Any();
  m->weak_dof_mask(static_cast<uint8_t>(f.Int(0, 255)));
  m->status(f.Enum<msg::ReplyCode>(6));
  m->message(f.String());
  m->frame_path_ms(f.Any());
  m->phase(f.Enum<msg::ServoPhaseKind>(2));
  m->held_dof_mask(static_cast<uint8_t>(f.Int(0, 255)));
  m->dofs_pending(f.Chance(0.5));
  m->period_s(f.Any());
  m->error_mean_abs(f.Any());
  m->compute_ms(f.Any());
}

void Fill(Fuzz& f, SeqSource& s, msg::ServoDesired* m) {
  Fill(f, s, &m->header());
  m->is_set(f.Chance(0.5));
  m->frame_seq(s.Next(f));
  m->width(f.AnyU32());
  m->height(f.AnyU32());
}

void Fill(Fuzz& f, SeqSource& s, msg::AutofocusProgress* m) {
  Fill(f, s, &m->header());
  m->request_id(f.AnyU64());
  m->images(f.AnyU32());
  m->working_distance_mm(f.Any());
  m->g(f.Any());
  m->epsilon(f.Any());
}

void Fill(Fuzz& f, SeqSource& s, msg::CalibrationResult* m) {
  Fill(f, s, &m->header());
  m->valid(f.Chance(0.5));
  m->model(Pick<std::string>(f, {"parallel", "perspective", f.String(64)}));
  m->magnification(f.Any());
  m->px(f.Any()); m->py(f.Any()); m->u0(f.Any()); m->v0(f.Any());
  m->k1(f.Any()); m->skew(f.Any()); m->s1(f.Any()); m->s2(f.Any());
  m->rms_px(f.Any());
  m->view_rms_px().resize(static_cast<size_t>(f.Int(0, 50)));
  for (double& v : m->view_rms_px()) v = f.Any();
  m->covariance().resize(static_cast<size_t>(f.Int(0, 200)));
  for (double& v : m->covariance()) v = f.Any();
}

void Fill(Fuzz& f, SeqSource& s, msg::HandEyeResult* m) {
  Fill(f, s, &m->header());
  m->valid(f.Chance(0.5));
  m->magnification(f.Any());
  for (double& v : m->camera_R_stage()) v = f.Any();
  m->px_per_um_x(f.Any()); m->px_per_um_y(f.Any());
  m->error_rx_rad(f.Any()); m->error_ry_rad(f.Any()); m->error_rz_rad(f.Any());
  for (double& v : m->rotation_sigma_rad()) v = f.Any();
  for (double& v : m->px_per_um_sigma()) v = f.Any();
  for (double& v : m->covariance()) v = f.Any();
  m->rms_px(f.Any());
  m->moves_used(f.AnyU32());
}

void Fill(Fuzz& f, SeqSource& s, msg::TrackerState* m) {
  Fill(f, s, &m->header());
  m->frame_seq(s.Next(f));
  m->status(f.Enum<msg::TrackStatus>(3));
  m->warp().resize(static_cast<size_t>(f.Int(0, 16)));
  for (double& v : m->warp()) v = f.Any();
  m->track_warp(f.Enum<msg::TrackWarp>(6));
  m->sigma_px(f.Any());
  m->quality(f.Any());
  Fill(f, &m->pose());
  m->pose_std().resize(static_cast<size_t>(f.Int(0, 12)));
  for (double& v : m->pose_std()) v = f.Any();
  m->time_ms(f.Any());
}

void Fill(Fuzz& f, SeqSource& s, msg::SupervisorStatus* m) {
  Fill(f, s, &m->header());
  m->phase(f.String(64));
  m->iteration(f.AnyU32());
  Fill(f, &m->error());
  m->error_mean_abs(f.Any());
  m->acquire_ms(f.Any());
  m->servo_ms(f.Any());
  m->dfd_ms(f.Any());
  m->supervisor_ms(f.Any());
  m->frame_path_ms(f.Any());
  m->message(f.String());
  m->frame_to_command_ms(f.Any());
}

// ---- replies ----

void Fill(Fuzz& f, msg::ReplyStatus* m) {
  m->id().request_id(f.AnyU64());
  m->id().requester(f.String(64));
  m->code(f.Enum<msg::ReplyCode>(6));
  m->message(f.String());
}

void FillReply(Fuzz& f, msg::StageReply* m) {
  Fill(f, &m->status());
  m->phase(f.Enum<msg::StageReplyPhase>(4));
  Fill(f, &m->pose());
}

void FillReply(Fuzz& f, msg::SupervisorReply* m) {
  Fill(f, &m->status());
  m->converged(f.Chance(0.5));
  m->iterations(f.AnyU32());
  Fill(f, &m->final_error());
  m->wall_s(f.Any());
  m->stages().resize(static_cast<size_t>(f.Int(0, 8)));
  for (auto& st : m->stages()) st = f.Enum<msg::SupervisorStage>(6);
  m->stage_first_iteration().resize(static_cast<size_t>(f.Int(0, 8)));
  for (auto& i : m->stage_first_iteration()) i = f.AnyU32();
  m->loop_period_s(f.Any());
}

// ---- hostile requests ----

void Hostile(Fuzz& f, msg::StageCommand* m) {
  m->timeout_s(f.Chance(0.5) ? f.Absurd() : f.Uniform(0.01, 1.0));
  Fill(f, &m->target());
  Fill(f, &m->twist());
  switch (f.Int(0, 3)) {
    case 0: m->kind(static_cast<msg::StageCommandKind>(f.Unknown(4))); break;
    case 1: m->kind(msg::STAGE_MOVE_ABSOLUTE); FillAbsurd(f, &m->target()); break;
    case 2: m->kind(msg::STAGE_MOVE_RELATIVE); FillAbsurd(f, &m->target()); break;
    default:
      m->kind(msg::STAGE_VELOCITY);
      if (f.Chance(0.5)) FillAbsurd(f, &m->twist()); else m->timeout_s(f.Absurd());
      break;
  }
}

void Hostile(Fuzz& f, msg::GrabRequest* m) { m->count(f.Chance(0.5) ? 0u : Pick<uint32_t>(f, {0x80000000u, ~0u})); }

void Hostile(Fuzz& f, msg::ColumnCommand* m) {
  if (f.Chance(0.3)) {
    m->kind(static_cast<msg::ColumnCommandKind>(f.Unknown(5)));
    m->value(f.Any());
  } else {
    m->kind(static_cast<msg::ColumnCommandKind>(f.Int(0, 4)));
    m->value(Pick(f, {kNaN, kInf, -kInf, 1e300, -1e300}));
  }
}

void Hostile(Fuzz& f, msg::DfdRequest* m) {
  m->z_from_um(f.Any()); m->z_to_um(f.Any()); m->z_step_um(f.Any());
  m->output_file(f.String(256));
  m->function(f.Enum<msg::DfdFunction>(11));
  switch (f.Int(0, 3)) {
    case 0: m->kind(static_cast<msg::DfdRequestKind>(f.Unknown(5))); break;
    case 1:
      m->kind(msg::DFD_SET_FUNCTION);
      m->function(Pick<msg::DfdFunction>(f, {msg::DFD_FUNCTION_UNSET, static_cast<msg::DfdFunction>(f.Unknown(11))}));
      break;
    case 2: m->kind(msg::DFD_TRAIN_SWEEP); m->z_step_um(f.Absurd()); break;
    default: m->kind(msg::DFD_DEPTH_MAP); m->z_from_um(f.Absurd()); break;
  }
}

void Hostile(Fuzz& f, SeqSource& s, msg::ServoRequest* m) {
  m->gain(f.Any()); m->mu(f.Any());
  m->dof_mask(static_cast<uint8_t>(f.Int(0, 255)));
  m->law(f.Enum<msg::ServoLaw>(3));
  m->jacobian(f.Enum<msg::ServoJacobian>(4));
  m->coarse(f.Chance(0.5));
  switch (f.Int(0, 3)) {
    case 0: m->kind(static_cast<msg::ServoRequestKind>(f.Unknown(4))); break;
    case 1: m->kind(msg::SERVO_SET_GAINS); m->gain(f.Absurd()); break;
    case 2: m->kind(msg::SERVO_SET_LAW); m->law(static_cast<msg::ServoLaw>(f.Unknown(3))); break;
    default: {
      // A desired image whose sizes disagree (never a consistent one).
      m->kind(msg::SERVO_SET_DESIRED);
      m->use_frame(true);
      Fill(f, s, &m->desired());
      m->desired().width(static_cast<uint32_t>(f.Int(8, 64)));
      m->desired().height(static_cast<uint32_t>(f.Int(8, 64)));
      m->desired().encoding("mono8");
      m->desired().step(m->desired().width());
      m->desired().pixels().assign(static_cast<size_t>(m->desired().width()) * m->desired().height() +
                                       static_cast<size_t>(f.Int(1, 100)), 7);
      break;
    }
  }
}

void Hostile(Fuzz& f, msg::AutofocusRequest* m) {
  m->method(Pick<std::string>(f, {"bogus", "", f.String(64)}));
  m->wd_min_mm(f.Absurd());
  m->wd_max_mm(f.Any());
  m->function(f.String(64));
  m->roi_x(f.AnyU32()); m->roi_y(f.AnyU32()); m->roi_width(f.AnyU32()); m->roi_height(f.AnyU32());
  m->cancel(false);
}

void Hostile(Fuzz& f, msg::CalibrationRequest* m) {
  m->model(Pick<std::string>(f, {"bogus", "", f.String(64)}));
  m->distortion(f.String(64));
  m->pattern(Pick<std::string>(f, {"chessboard:0x0:-1", "chessboard:NaNxInf:1e300", f.String(64)}));
  m->images_dir(f.String(256));
  m->views(f.AnyU32());
  m->hand_eye(f.Chance(0.5));
}

void Hostile(Fuzz& f, SeqSource& s, msg::TrackerRequest* m) {
  // An ROI past any frame (a 2^31 offset) and unknown methods.
  m->roi_x(0x80000000u + static_cast<uint32_t>(f.Int(0, 1000)));
  m->roi_y(f.AnyU32()); m->roi_width(f.AnyU32()); m->roi_height(f.AnyU32());
  m->use_frame(f.Chance(0.5));
  if (m->use_frame()) Fill(f, s, &m->reference());
  m->track_method(static_cast<msg::TrackMethod>(f.Unknown(4)));
  m->track_warp(static_cast<msg::TrackWarp>(f.Unknown(6)));
}

void Hostile(Fuzz& f, msg::SupervisorRequest* m) {
  m->move_to_start(f.Chance(0.5));
  m->coarse(f.Chance(0.5));
  m->max_iterations(f.AnyU32());
  m->mode(f.Enum<msg::SupervisorMode>(3));
  m->law(f.Enum<msg::SupervisorLaw>(3));
  Fill(f, &m->start_offset());
  switch (f.Int(0, 3)) {
    case 0: m->kind(static_cast<msg::SupervisorCommandKind>(f.Unknown(5))); break;
    case 1: m->kind(msg::SUP_POSITION); FillAbsurd(f, &m->start_offset()); m->move_to_start(true); break;
    case 2: m->kind(msg::SUP_POSITION); m->mode(static_cast<msg::SupervisorMode>(f.Unknown(3))); break;
    default: m->kind(msg::SUP_POSITION); m->law(static_cast<msg::SupervisorLaw>(f.Unknown(3))); break;
  }
}

// ---- bytes ----

void Mutate(Fuzz& f, Mutation kind, std::vector<uint8_t>* bytes) {
  std::vector<uint8_t>& b = *bytes;
  const int n = f.Int(1, 4);
  for (int k = 0; k < n; ++k) {
    const int op = f.Int(0, kind == Mutation::kWords ? 2 : 5);
    if (b.size() < 12 && op <= 2) continue;
    switch (op) {
      case 0: {  // an 8-byte word: NaN, Inf, all ones, 2^63, random
        const size_t at = 4 + 8 * static_cast<size_t>(f.Int(0, static_cast<int>((b.size() - 12) / 8)));
        const uint64_t w = Pick<uint64_t>(f, {0x7ff8000000000000ull, 0x7ff0000000000000ull, ~0ull, 1ull << 63, f.U64()});
        std::memcpy(&b[at], &w, 8);
        break;
      }
      case 1: {  // a 4-byte word: a length or an enum gone bad
        const size_t at = 4 + 4 * static_cast<size_t>(f.Int(0, static_cast<int>((b.size() - 8) / 4)));
        const uint32_t w = Pick<uint32_t>(f, {0xffffffffu, 0x7fffffffu, 0x80000000u, 0u, static_cast<uint32_t>(f.U64())});
        std::memcpy(&b[at], &w, 4);
        break;
      }
      case 2: b[4 + static_cast<size_t>(f.Int(0, static_cast<int>(b.size()) - 5))] ^=
                  static_cast<uint8_t>(1u << f.Int(0, 7)); break;
      case 3: b.resize(static_cast<size_t>(f.Int(0, static_cast<int>(b.size())))); break;
      case 4: { auto tail = f.Bytes(256); b.insert(b.end(), tail.begin(), tail.end()); break; }
      default:  // the encapsulation header: unknown representation, options
        if (b.size() >= 4) b[static_cast<size_t>(f.Int(0, 3))] = static_cast<uint8_t>(f.U64());
        break;
    }
  }
}

}  // namespace semvs::fuzz
