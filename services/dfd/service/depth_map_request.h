#pragma once
// DFD_DEPTH_MAP (docs/depth-map.md) on the sweep's worker: the frames at each
// commanded offset → EstimateDepthMap → the TIFF (when a file is configured
// or requested) → the message for rt/semvs/dfd/depth_map and the reply.
#include <atomic>
#include <optional>
#include <string>

#include "Dfd.h"
#include "semvs/dfd/depth_map.h"
#include "sweep_io.h"

namespace semvs::dfd {

struct DepthMapOutcome {
  std::optional<msg::DepthMap> map;  // to publish (the map was estimated)
  msg::DfdReply reply;
  bool stage_not_back = false;       // the stage did not return to the start: report an error
};

// Drives `plan` through `io` and builds the outcome; `file` empty: no TIFF.
DepthMapOutcome RunDepthMapSweep(SweepIo& io, const SweepPlan& plan, const std::atomic<bool>& cancel,
                                 const DepthMapOptions& options, const std::string& file);

}  // namespace semvs::dfd
