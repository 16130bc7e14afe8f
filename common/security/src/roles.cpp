#include "semvs/security/roles.h"

#include <algorithm>
#include <set>

#include "semvs/common/check.h"
#include "semvs/dds/topics.h"

namespace semvs::security {
namespace {

namespace t = semvs::dds::topics;
using Names = std::vector<std::string>;

// Names plus the two operator tools (the CLI and the console gateway).
Names WithOperators(Names names) {
  names.push_back("cli");
  names.push_back("console");
  return names;
}

// Every process that runs the managed-service lifecycle (publishes health).
Names HealthWriters() {
  return {"imaging", "stage",   "dfd",        "servo",        "autofocus",     "calibration",
          "tracker", "supervisor", "console", "bridge-camera", "bridge-hexapod"};
}

std::vector<TopicAccess> MakeTable() {
  using K = TopicKind;
  return {
      {t::kHealth, K::kPubSub, HealthWriters(), WithOperators({"supervisor"}),
       "the supervisor drops to safe when a service goes; the launcher (cli) waits on it"},
      {t::kImagingFrame, K::kPubSub, {"imaging", "bridge-camera"},
       WithOperators({"dfd", "servo", "autofocus", "calibration", "tracker", "supervisor"}),
       "frames only to the compute services and the operator tools"},
      {t::kImagingImageRaw, K::kPubSub, {"imaging", "bridge-camera"}, WithOperators({}),
       "ROS 2 mirror; a ROS 2 viewer needs an operator identity"},
      {t::kImagingState, K::kPubSub, {"imaging", "bridge-camera"}, WithOperators({"autofocus", "supervisor"}), ""},
      {t::kImagingGrab, K::kRequestReply, {"imaging", "bridge-camera"},
       WithOperators({"autofocus", "calibration", "supervisor"}), ""},
      {t::kImagingCommand, K::kRequestReply, {"imaging", "bridge-camera"}, WithOperators({"autofocus"}),
       "column settings (WD, focus): the autofocus drives them"},
      {t::kStageState, K::kPubSub, {"stage", "bridge-hexapod"}, WithOperators({"imaging", "supervisor"}),
       "only the stage (or its bridge) publishes it; the simulator renders at the stage's pose"},
      {t::kStageCommand, K::kRequestReply, {"stage", "bridge-hexapod"},
       WithOperators({"supervisor", "calibration", "dfd"}),
       "only the stage (or its bridge) reads commands; dfd moves z in its training sweep"},
      {t::kStageStop, K::kPubSub, WithOperators({"supervisor", "calibration"}), {"stage", "bridge-hexapod"},
       "the same commanders as stage commands"},
      {t::kDfdEstimate, K::kPubSub, {"dfd"}, WithOperators({"supervisor", "tracker"}), ""},
      {t::kDfdModel, K::kPubSub, {"dfd"}, WithOperators({"autofocus"}), "autofocus scales its DoF by the learned aperture"},
      {t::kDfdRequest, K::kRequestReply, {"dfd"}, WithOperators({}), ""},
      {t::kDfdDepthMap, K::kPubSub, {"dfd"}, WithOperators({"servo", "supervisor"}),
       "the height map of the taught view (DFD_DEPTH_MAP)"},
      {t::kServoOutput, K::kPubSub, {"servo"}, WithOperators({"supervisor"}), ""},
      {t::kServoDesired, K::kPubSub, {"servo"}, WithOperators({}), ""},
      {t::kServoRequest, K::kRequestReply, {"servo"}, WithOperators({"supervisor"}), ""},
      {t::kAutofocusRequest, K::kRequestReply, {"autofocus"}, WithOperators({"supervisor"}), ""},
      {t::kAutofocusProgress, K::kPubSub, {"autofocus"}, WithOperators({}), ""},
      {t::kCalibrationRequest, K::kRequestReply, {"calibration"}, WithOperators({"supervisor"}), ""},
      {t::kCalibrationResult, K::kPubSub, {"calibration"}, WithOperators({"tracker"}), ""},
      {t::kCalibrationHandEye, K::kPubSub, {"calibration"}, WithOperators({"servo", "supervisor", "tracker"}),
       "the calibrated camera-to-stage rotation the servo uses"},
      {t::kTrackerRequest, K::kRequestReply, {"tracker"}, WithOperators({"supervisor"}), ""},
      {t::kTrackerState, K::kPubSub, {"tracker"}, WithOperators({"supervisor"}), ""},
      {t::kSupervisorRequest, K::kRequestReply, {"supervisor"}, WithOperators({}), "runs start and stop here"},
      {t::kSupervisorStatus, K::kPubSub, {"supervisor"}, WithOperators({}), ""},
      {"rt/semvs/bench/frame", K::kPubSub, {"bench"}, {"bench"}, "`semvs bench transport --secure` only"},
  };
}

std::string Join(const Names& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

const std::vector<Role>& Roles() {
  static const std::vector<Role> roles{
      {"imaging", RoleKind::kService, "semvs-imaging: the column (simulated SEM) and its frames"},
      {"stage", RoleKind::kService, "semvs-stage: the hexapod; the only reader of stage commands"},
      {"dfd", RoleKind::kService, "semvs-dfd: depth from defocus"},
      {"servo", RoleKind::kService, "semvs-servo: photometric visual servo"},
      {"autofocus", RoleKind::kService, "semvs-autofocus: drives the column's WD"},
      {"calibration", RoleKind::kService, "semvs-calibration: projection calibration (moves the stage)"},
      {"tracker", RoleKind::kService, "semvs-tracker: template tracking"},
      {"supervisor", RoleKind::kService, "semvs-supervisor: composes the run, commands the stage"},
      {"cli", RoleKind::kOperator, "the `semvs` command (CLI, launcher, demo): an operator"},
      {"console", RoleKind::kOperator, "semvs-console: the operator console gateway"},
      {"bridge-camera", RoleKind::kBridge, "a real camera/SEM bridge in place of semvs-imaging"},
      {"bridge-hexapod", RoleKind::kBridge, "a real hexapod bridge in place of semvs-stage"},
      {"bench", RoleKind::kTool, "`semvs bench transport --secure`: its own topic only"},
  };
  return roles;
}

const std::vector<TopicAccess>& AccessTable() {
  static const std::vector<TopicAccess> table = [] {
    auto rows = MakeTable();
    for (const auto& row : rows)
      for (const auto* side : {&row.writers, &row.readers})
        for (const auto& r : *side) SEMVS_DEMAND(IsRole(r), "access table names unknown role " << r);
    return rows;
  }();
  return table;
}

bool IsRole(const std::string& name) {
  const auto& roles = Roles();
  return std::any_of(roles.begin(), roles.end(), [&](const Role& r) { return r.name == name; });
}

Grants GrantsOf(const std::string& role) {
  SEMVS_THROW_UNLESS(IsRole(role), "unknown role '" << role << "' (roles: see docs/security.md)");
  std::set<std::string> pub, sub;
  auto has = [&](const Names& v) { return std::find(v.begin(), v.end(), role) != v.end(); };
  for (const auto& row : AccessTable()) {
    if (row.kind == TopicKind::kPubSub) {
      if (has(row.writers)) pub.insert(row.topic);
      if (has(row.readers)) sub.insert(row.topic);
      continue;
    }
    if (has(row.writers)) {  // server
      sub.insert(row.topic + "_request");
      pub.insert(row.topic + "_reply");
    }
    if (has(row.readers)) {  // client
      pub.insert(row.topic + "_request");
      sub.insert(row.topic + "_reply");
    }
  }
  return {{pub.begin(), pub.end()}, {sub.begin(), sub.end()}};
}

std::vector<std::string> CoveredTopics() {
  std::set<std::string> out;
  for (const auto& row : AccessTable()) {
    if (row.kind == TopicKind::kPubSub) {
      out.insert(row.topic);
    } else {
      out.insert(row.topic + "_request");
      out.insert(row.topic + "_reply");
    }
  }
  return {out.begin(), out.end()};
}

std::string RolesMarkdown() {
  static const char* kKind[] = {"service", "operator", "bridge", "tool"};
  std::string md = "| role | kind | who |\n|---|---|---|\n";
  for (const auto& r : Roles())
    md += "| `" + r.name + "` | " + kKind[static_cast<int>(r.kind)] + " | " + r.summary + " |\n";
  return md;
}

std::string AccessTableMarkdown() {
  std::string md = "| topic | writers (servers) | readers (clients) | note |\n|---|---|---|---|\n";
  for (const auto& row : AccessTable()) {
    const std::string name = row.kind == TopicKind::kPubSub ? "`" + row.topic + "`"
                                                             : "`" + row.topic + "_request` / `_reply`";
    md += "| " + name + " | " + Join(row.writers) + " | " + Join(row.readers) + " | " + row.note + " |\n";
  }
  return md;
}

}  // namespace semvs::security
