#include "depth_map_request.h"

#include <sstream>
#include <vector>

#include "dfd_msg.h"
#include "tools/depth_map_io.h"

namespace semvs::dfd {

DepthMapOutcome RunDepthMapSweep(SweepIo& io, const SweepPlan& plan, const std::atomic<bool>& cancel,
                                 const DepthMapOptions& options, const std::string& file) {
  std::vector<FocusSweepFrame> sweep;
  Frame first;
  const SweepResult run = io.Drive(plan, cancel, [&](double z, Captured&& c) {
    if (sweep.empty()) first = c.frame;
    sweep.push_back({z, c.frame.image});
  });
  Result<DepthMap> map = run.status.ok() ? EstimateDepthMap(sweep, options) : Result<DepthMap>(run.status);
  const Status saved = map.ok() && !file.empty() ? tools::SaveDepthMapTiff(*map, file) : Status::Ok();
  const Status& back = run.back;
  DepthMapOutcome out;
  out.stage_not_back = !back.ok();
  const std::string back_note = back.ok() ? "" : "; returning to the start failed: " + back.message();
  if (!map.ok()) {
    out.reply.status().code(map.status().code() == StatusCode::kRefused ? msg::REPLY_REFUSED : msg::REPLY_ERROR);
    out.reply.status().message("depth map failed: " + map.status().message() + back_note);
    return out;
  }
  out.map = ToMsg(*map, first, io.start_z().value_or(0.0), saved.ok() ? file : std::string(), options);
  out.reply.status().code(saved.ok() && back.ok() ? msg::REPLY_OK : msg::REPLY_ERROR);
  std::ostringstream m;
  m << "depth map of " << map->frames << " frames: coverage " << map->coverage << ", best focus at "
    << map->best_focus_z_um << " um" << (saved.ok() && !file.empty() ? "; saved " + file : "")
    << (saved.ok() ? "" : "; " + saved.message()) << back_note;
  out.reply.status().message(m.str());
  return out;
}

}  // namespace semvs::dfd
