#pragma once
// SUP_TEACH for the supervisor service: the desired image at the current
// pose (the goal), its G*, the optics the step sizes use (the dfd's learned
// model, else the configured aperture), the goal view's height map measured
// by dfd, and where G peaks about the goal. Also the imaging column state
// (the calibration request names its projection model).
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "position_io_dds.h"
#include "semvs/dds/health.h"
#include "semvs/dds/request_reply.h"
#include "supervisor_options.h"

namespace semvs::supervisor {

// The column's optics for the depth of field (eq. 1.2: D = 2 s W / R_a, s the
// pixel size in µm, W the working distance): where they came from.
struct OpticsPrior {
  std::string source;                 // "learned: ..." or "configured: ..."
  bool learned = false;
  double aperture_radius_um = 0;
  double aperture_radius_std_um = 0;  // 0: configured (no uncertainty known)
  double depth_of_field_um = 0;       // at the goal frame's W and pixel size
  double depth_of_field_std_um = 0;
};

// What a teach leaves for POSITION runs.
struct TaughtGoal {
  msg::Frame desired;
  double g_desired = 0;
  double g_peak_offset_um = 0;        // MeasureGPeak (0: not measured)
  std::optional<Pose6> goal_pose;     // the frame's stage readback
  OpticsPrior optics;
  std::optional<msg::DepthMap> map;   // the height map the servo took with `desired`
  std::string servo_writer;           // the servo process that holds `desired` (its bound writer)
};

class Teacher {
 public:
  // `check` throws to end a blocking wait (an abort, a lost service).
  Teacher(dds::Participant& p, const Options& o, DdsPositionIo& io, dds::HealthMonitor& health,
          std::function<void()> check);
  ~Teacher();

  // SUP_TEACH; fills the reply's priors and message. Throws on failure
  // (RunStopped when the G-peak moves failed: the stage is stopped already).
  TaughtGoal Teach(msg::SupervisorReply* rep);

  // A servo that was restarted since `goal` was taught holds no desired
  // image: sends it again (with its height map, if one was measured) when the
  // servo's bound writer is not the one that took it. Returns what was done
  // ("" = nothing: the same servo); throws when the servo refuses.
  std::string EnsureServoHasGoal(TaughtGoal* goal);

  // The projection model of the running imaging scenario ("parallel",
  // "perspective"), "" when imaging has published no column state.
  std::string ImagingModel();

 private:
  std::string SetDesired(const msg::Frame& f);
  bool WantDepthMap(const std::string& servo_said, std::string* note);
  msg::DepthMap MeasureDepthMap(const msg::Frame& goal, double depth_of_field_um, msg::SupervisorReply* rep);
  std::string SetDesiredOnMap(const msg::Frame& f, const msg::DepthMap& map);
  OpticsPrior Optics(const msg::Frame& goal);
  std::optional<msg::DfdModel> LearnedModel();
  void LearnOptics();
  std::string DfdHealth();
  Result<msg::DfdReply> CallDfd(const msg::DfdRequest& r);
  Result<msg::DfdReply> SweepWhileStreaming(const msg::DfdRequest& r);
  void SetStreaming(bool on);
  bool StreamingNow();

  const Options& o_;
  DdsPositionIo& io_;
  dds::HealthMonitor& health_;
  std::function<void()> check_;
  std::unique_ptr<dds::Client<msg::DfdRequest, msg::DfdReply>> dfd_;
  std::unique_ptr<dds::Client<msg::ColumnCommand, msg::ColumnReply>> imaging_command_;
  std::unique_ptr<dds::Reader<msg::DepthMap>> depth_map_;
  std::unique_ptr<dds::Reader<msg::DfdModel>> dfd_model_;
  std::unique_ptr<dds::Reader<msg::ColumnState>> column_state_;
  dds::WriterBinding dfd_from_, imaging_from_;
  dds::WriterBinding dfd_replies_, imaging_replies_;  // the clients' replies (strict)
  std::optional<msg::ColumnState> column_;   // the latest imaging column state seen
  std::optional<msg::DfdModel> model_;       // the latest dfd model seen
};

// The reply's prior sources from the servo's SET_DESIRED message
// ("...; depth: <source>, camera_T_stage <source>").
void FillPriors(const std::string& servo_said, msg::SupervisorReply* rep);
// The optics as reply fields.
void FillOptics(const OpticsPrior& optics, msg::SupervisorReply* rep);

}  // namespace semvs::supervisor
