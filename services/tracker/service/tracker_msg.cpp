#include "tracker_msg.h"

#include <cmath>
#include <limits>
#include <vector>

#include "semvs/common/check.h"
#include "semvs/dds/convert.h"

namespace semvs::tracker {
namespace {

// UNSET: the service's default (defocus, rigid); a value outside the enum is refused.
Method MethodOf(const msg::TrackerRequest& r) {
  switch (r.track_method()) {
    case msg::TRACK_METHOD_SSD: return Method::kSsd;
    case msg::TRACK_METHOD_ZNCC: return Method::kZncc;
    case msg::TRACK_METHOD_DEFOCUS:
    case msg::TRACK_METHOD_UNSET: return Method::kDefocus;
  }
  SEMVS_THROW_UNLESS(false, "unknown track_method " << int(r.track_method()));
  return Method::kDefocus;
}

WarpKind WarpOf(const msg::TrackerRequest& r) {
  switch (r.track_warp()) {
    case msg::TRACK_WARP_TRANSLATION: return WarpKind::kTranslation;
    case msg::TRACK_WARP_RIGID:
    case msg::TRACK_WARP_UNSET: return WarpKind::kRigid;
    case msg::TRACK_WARP_SIMILARITY: return WarpKind::kSimilarity;
    case msg::TRACK_WARP_AFFINE: return WarpKind::kAffine;
    case msg::TRACK_WARP_HOMOGRAPHY: return WarpKind::kHomography;
  }
  SEMVS_THROW_UNLESS(false, "unknown track_warp " << int(r.track_warp()));
  return WarpKind::kRigid;
}

}  // namespace

TemplateRequest FromMsg(const msg::TrackerRequest& r) {
  TemplateRequest t;
  if (r.use_frame()) {
    auto f = dds::FromMsg(r.reference());
    SEMVS_THROW_UNLESS(f.ok(), "reference frame refused: " << f.status().message());
    t.reference = std::move(f).value();
  }
  t.method = MethodOf(r);
  t.warp = WarpOf(r);
  t.roi = cv::Rect(static_cast<int>(r.roi_x()), static_cast<int>(r.roi_y()), static_cast<int>(r.roi_width()),
                   static_cast<int>(r.roi_height()));
  return t;
}

msg::TrackMethod ToMsg(Method m) {
  switch (m) {
    case Method::kSsd: return msg::TRACK_METHOD_SSD;
    case Method::kZncc: return msg::TRACK_METHOD_ZNCC;
    case Method::kDefocus: return msg::TRACK_METHOD_DEFOCUS;
  }
  return msg::TRACK_METHOD_UNSET;
}

msg::TrackWarp ToMsg(WarpKind w) {
  switch (w) {
    case WarpKind::kTranslation: return msg::TRACK_WARP_TRANSLATION;
    case WarpKind::kRigid: return msg::TRACK_WARP_RIGID;
    case WarpKind::kSimilarity: return msg::TRACK_WARP_SIMILARITY;
    case WarpKind::kAffine: return msg::TRACK_WARP_AFFINE;
    case WarpKind::kHomography: return msg::TRACK_WARP_HOMOGRAPHY;
  }
  return msg::TRACK_WARP_UNSET;
}

Result<std::optional<CameraIntrinsics>> IntrinsicsFromMsg(const msg::CalibrationResult& m) {
  if (!m.valid()) return std::optional<CameraIntrinsics>();
  CameraIntrinsics k;
  k.model = m.model() == "perspective" ? ProjectionModel::kPerspective : ProjectionModel::kParallel;
  k.px = m.px();
  k.py = m.py();
  k.u0 = m.u0();
  k.v0 = m.v0();
  std::string why;
  if (!k.IsValid(&why)) return InvalidInput(why);
  return std::optional<CameraIntrinsics>(k);
}

std::optional<std::pair<double, double>> DepthFromMsg(const msg::SharpnessEstimate& m) {
  // A non-finite depth is no depth (found by tests/fuzz msg_converters);
  // a missing or non-finite spread is the default 5 um.
  if (!m.depth_valid() || !std::isfinite(m.depth_um())) return std::nullopt;
  const double sd = m.depth_std_um();
  return std::make_pair(m.depth_um(), std::isfinite(sd) && sd > 0 ? sd : 5.0);
}

msg::TrackerState ToMsg(const FrameEstimate& e, WarpKind warp, uint64_t seq, uint64_t frame_seq) {
  msg::TrackerState s;
  s.header().stamp(dds::NowTime());
  s.header().frame_id("sem_camera");
  s.header().seq(seq);
  s.frame_seq(frame_seq);
  s.status(e.track.state.status == TrackStatus::kOk ? msg::TRACK_OK : msg::TRACK_LOST);
  const WarpParams& u = e.track.state.warp.params();
  s.warp(std::vector<double>(u.data(), u.data() + u.size()));
  s.track_warp(ToMsg(warp));
  s.sigma_px(e.track.sigma_px);
  s.quality(e.track.quality);
  s.pose(dds::ToMsg(e.stage_pose));
  std::vector<double> sd(6);
  for (int i = 0; i < 6; ++i) sd[i] = e.pose_valid ? e.stage_std(i) : std::numeric_limits<double>::infinity();
  s.pose_std(sd);
  s.time_ms(e.time_ms);
  return s;
}

}  // namespace semvs::tracker
