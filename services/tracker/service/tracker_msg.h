#pragma once
// IDL ↔ core for the tracker adapter: the only file of semvs-tracker that
// reads or writes msg:: types.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include <opencv2/core.hpp>

#include "Calibration.h"
#include "Dfd.h"
#include "Tracker.h"
#include "semvs/common/frame.h"
#include "semvs/common/status.h"
#include "semvs/tracker/session.h"

namespace semvs::tracker {

// A TrackerRequest as the session sees it. Method and warp: the enum fields,
// else the legacy strings, else defocus / rigid. Throws InputError on a bad
// method, warp or reference frame.
struct TemplateRequest {
  Method method = Method::kDefocus;
  WarpKind warp = WarpKind::kRigid;
  cv::Rect roi;
  std::optional<Frame> reference;  // use_frame: the given view, else the latest frame
};
TemplateRequest FromMsg(const msg::TrackerRequest& r);

msg::TrackMethod ToMsg(Method m);
msg::TrackWarp ToMsg(WarpKind w);

// The intrinsics of a valid calibration result; nullopt when not valid; an
// error when its values do not validate.
Result<std::optional<CameraIntrinsics>> IntrinsicsFromMsg(const msg::CalibrationResult& m);
// The dfd depth (µm) and its standard deviation (default 5 µm when not given),
// nullopt when the estimate has no depth.
std::optional<std::pair<double, double>> DepthFromMsg(const msg::SharpnessEstimate& m);

// One TrackerState from a session step.
msg::TrackerState ToMsg(const FrameEstimate& e, WarpKind warp, uint64_t seq, uint64_t frame_seq);

}  // namespace semvs::tracker
