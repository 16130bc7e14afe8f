#pragma once
// GcsHexapod: a StageBackend (services/stage/core/.../backend.h) for a hexapod
// controller speaking PI's GCS 2.0 over TCP. It keeps the bridge contract of
// docs/stage.md; how, step by step (docs/bridge-hexapod.md has the details):
//
//  connect   #7 (ready?), SVO? / SVO <axes> 1 (servo on, option), FRF? /
//            FRF (reference, opt-in: it moves the stage), SPI R S T (pivot),
//            VLS (move velocity), ERR? after each set command.
//  move      Validate() over a MotionState filled from the last readings
//            (refused: nothing sent); `VMO? <target>` (0 -> refused:
//            unreachable for the controller's coupled workspace); VLS; MOV;
//            ERR? (an error -> refused with the controller's code and text).
//            DONE only when #5 reports no axis moving and ONT? reports every
//            axis on target; the pose is the POS? reading.
//  velocity  Validate() (the envelope up to the watchdog); VMO? of the end of
//            the envelope; then on every Poll a short MOV along the commanded
//            straight line, leading the commanded path by velocity_lead_s and
//            never past the watchdog deadline (VLS set to the commanded
//            rates). GCS has no velocity watchdog: at the deadline the bridge
//            sends HLT; and since every MOV target lies on the line no
//            further than the deadline, a dead bridge leaves the stage at most
//            velocity_lead_s of motion from rest.
//  stop      HLT at once (never refused), then ERR? (10 = stopped, expected).
//            Still moving halt_timeout_s later -> STP.
//  poll      POS?, #5, ERR? at poll_hz: a non-zero ERR? that the bridge did
//            not cause -> fault with the code and the text, HLT.
//  link      any I/O error, a closed connection or a reply later than
//            reply_timeout_s -> fault "connection ... lost" at once. The
//            bridge reconnects in the background (non-blocking connect) and
//            its first act on the new connection is HLT; the fault stays
//            until a stop acknowledges it. Nothing resumes.
//  exit      the destructor sends HLT.
//
// Not thread-safe (one caller thread, the service's dispatcher).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "semvs/common/option_table.h"
#include "semvs/bridges/gcs_connection.h"
#include "semvs/stage/backend.h"

namespace semvs::bridges {

struct GcsHexapodOptions {
  std::string host = "127.0.0.1";
  int port = 50000;
  double connect_timeout_s = 2.0;  // blocking connect at start; each reconnect attempt
  double reply_timeout_s = 0.3;    // a reply later than this = link lost
  double poll_hz = 50;             // POS? / #5 / ERR? rate (the state publication may be faster)
  double reconnect_interval_s = 0.5;
  std::vector<std::string> axes = {"X", "Y", "Z", "U", "V", "W"};  // x, y, z, rx, ry, rz
  std::vector<std::string> pivot_axes = {"R", "S", "T"};           // SPI coordinates (mm)
  bool set_pivot = true;             // send SPI with stage.pivot_um at connect
  double move_velocity = 1.0;        // VLS for point-to-point moves (mm/s; deg/s for rotations)
  double velocity_lead_s = 0.05;     // velocity mode: how far the MOV target leads the path
  double halt_timeout_s = 1.0;       // HLT not at rest after this -> STP
  bool enable_servo = true;          // SVO <axes> 1 at connect when a servo is off
  bool reference_on_start = false;   // FRF at connect if unreferenced (moves the stage!)
  double reference_timeout_s = 120;
  // Limits for Validate (travel, speeds, accelerations, watchdog bounds,
  // resolution, pivot). Simulator-only keys are refused.
  stage::StageOptions stage;

  bool IsValid(std::string* why) const;
};

// Reads the `gcs` section; absent keys keep defaults; unknown keys and bad
// values throw InputError. The keys are GcsHexapodOptionTable()'s
// (docs/bridge-hexapod.md carries the table, generated).
GcsHexapodOptions ReadGcsHexapodOptions(const YAML::Node& node);
const OptionTable<GcsHexapodOptions>& GcsHexapodOptionTable();
GcsHexapodOptions DefaultGcsHexapodOptions();  // repeatability 0: the controller decides

class GcsHexapod final : public stage::StageBackend {
 public:
  // Connects (blocking, connect_timeout_s) and prepares the controller; throws
  // InputError for invalid options and std::runtime_error when the controller
  // cannot be reached or refuses the set-up.
  GcsHexapod(const GcsHexapodOptions& options, double now_s);
  ~GcsHexapod() override;  // HLT

  std::string Name() const override { return "gcs"; }
  Status Execute(const stage::Command& cmd, double now_s) override;
  void Stop(const std::string& reason, double now_s) override;
  stage::StageReport Poll(double now_s) override;

 private:
  enum class Mode { kIdle, kMove, kVelocity, kHalting, kFault };
  struct Active {
    uint64_t id = 0;
    std::string requester;
    stage::CommandKind kind = stage::CommandKind::kStop;
  };
  struct VelocityPath {  // q(t) = origin + rates (t - t0), t <= deadline
    stage::Coords origin = stage::Coords::Zero();
    stage::Coords rates = stage::Coords::Zero();
    double t0_s = 0;
    double deadline_s = 0;
    double timeout_s = 0;
    stage::Coords At(double t_s) const { return origin + rates * (t_s - t0_s); }
  };

  // Controller I/O (kRefused: a controller error code; kFailed: the link).
  Status Setup();
  Status Reference();
  Status SetCommand(const std::string& command, bool stop_expected = false);
  Status SetVelocity(double velocity);
  Result<bool> Reachable(const stage::Coords& target);
  Status SendMove(const stage::Coords& target, double velocity);
  Status Refresh(double now_s);
  // Commands and their progress.
  stage::MotionState ModelState(double now_s) const;
  void Supersede(const stage::Command& cmd);
  Status StartMove(const stage::Command& cmd, const stage::MotionState& s, double now_s);
  Status StartVelocity(const stage::Command& cmd, const stage::MotionState& s, double now_s);
  void StepVelocity(double now_s);
  void Progress(double now_s);
  void FinishMove(double now_s);
  void Halt(const std::string& reason, double now_s);
  void End(stage::EventKind kind, const std::string& reason);
  // Faults and the link.
  void LinkOrFault(const Status& s, double now_s);
  void LinkLost(const std::string& why, double now_s);
  void EnterFault(const std::string& why, double now_s);
  void TryReconnect(double now_s);
  stage::StageStatus Report(double now_s) const;

  GcsHexapodOptions options_;
  GcsConnection link_;
  bool link_up_ = false;
  bool reconnecting_ = false;
  double next_reconnect_s_ = 0;
  double reconnect_started_s_ = 0;

  Mode mode_ = Mode::kIdle;
  Active active_;
  uint64_t last_command_id_ = 0;
  std::optional<VelocityPath> velocity_;
  double halt_started_s_ = 0;
  std::optional<double> off_target_since_s_;
  double vls_ = -1;  // the last VLS the controller took (-1: unknown)
  bool stp_sent_ = false;
  std::string fault_;

  // Last readings.
  stage::Coords q_ = stage::Coords::Zero();
  stage::Coords qdot_ = stage::Coords::Zero();
  stage::Coords setpoint_ = stage::Coords::Zero();
  unsigned moving_mask_ = 0;
  double read_s_ = -1;  // when q_ was read (-1: never)
  double next_poll_s_ = 0;
  std::vector<stage::CommandEvent> events_;
};

}  // namespace semvs::bridges
