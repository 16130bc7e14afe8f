// tracking[]: ViSP's "mire-2" sequence (visp-images-data: a planar target
// moved by hand in front of a camera, 384 x 288, perspective motion), every
// tracker method x warp, against OpenCV's findTransformECC (Evangelidis &
// Psarakis) tracking the same template with the matching motion model, each
// chained on its own previous estimate.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "real_bench.h"
#include "semvs/common/check.h"
#include "semvs/tracker/template_tracker.h"

namespace semvs::bench_real {
namespace {

using Clock = std::chrono::steady_clock;
using Corners = std::array<Eigen::Vector2d, 4>;

struct Sequence {
  std::string name;
  std::vector<cv::Mat> frames;  // frames[0] is the reference
  cv::Rect roi;                 // the template in frames[0]
};

Sequence LoadMire(bool smoke) {
  Sequence s;
  s.name = "visp mire-2";
  const std::string dir = VispImagesDir() + "/mire-2";
  const int last = smoke ? 30 : 500;
  for (int i = 1; i <= last; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/image.%04d.pgm", i);
    s.frames.push_back(LoadGrey(dir + name));
  }
  // The middle of the black board with its big white disc and four dots.
  s.roi = cv::Rect(92, 166, 128, 88);
  return s;
}

int EccMotion(tracker::WarpKind kind) {
  switch (kind) {
    case tracker::WarpKind::kTranslation: return cv::MOTION_TRANSLATION;
    case tracker::WarpKind::kRigid: return cv::MOTION_EUCLIDEAN;
    case tracker::WarpKind::kHomography: return cv::MOTION_HOMOGRAPHY;
    default: return cv::MOTION_AFFINE;  // ECC has no similarity: affine for both
  }
}

// The template's corners in the image under a 3x3 map of template pixels.
Corners MapCorners(const Eigen::Matrix3d& M, const cv::Rect& roi) {
  const std::array<Eigen::Vector2d, 4> c{Eigen::Vector2d(0, 0), Eigen::Vector2d(roi.width - 1, 0),
                                         Eigen::Vector2d(roi.width - 1, roi.height - 1),
                                         Eigen::Vector2d(0, roi.height - 1)};
  Corners out;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = M * c[i].homogeneous();
    out[i] = p.hnormalized();
  }
  return out;
}

struct PeerTrack {
  std::vector<Corners> corners;  // per frame after the reference
  std::vector<bool> ok;
  double ms_per_frame = 0;
};

PeerTrack RunEcc(const Sequence& seq, tracker::WarpKind kind) {
  const int motion = EccMotion(kind);
  cv::Mat tmpl;
  seq.frames[0](seq.roi).convertTo(tmpl, CV_32F);
  cv::Mat W = motion == cv::MOTION_HOMOGRAPHY ? cv::Mat::eye(3, 3, CV_32F) : cv::Mat::eye(2, 3, CV_32F);
  W.at<float>(0, 2) = static_cast<float>(seq.roi.x);
  W.at<float>(1, 2) = static_cast<float>(seq.roi.y);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-5);
  PeerTrack out;
  double total_ms = 0;
  for (size_t i = 1; i < seq.frames.size(); ++i) {
    cv::Mat img;
    seq.frames[i].convertTo(img, CV_32F);
    cv::Mat trial = W.clone();
    const auto t0 = Clock::now();
    bool ok = true;
    try {
      cv::findTransformECC(tmpl, img, trial, motion, crit, cv::noArray(), 5);
    } catch (const cv::Exception&) {
      ok = false;  // did not converge: keep the last warp
    }
    total_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (ok) W = trial;
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    for (int r = 0; r < W.rows; ++r)
      for (int c = 0; c < 3; ++c) M(r, c) = W.at<float>(r, c);
    out.corners.push_back(MapCorners(M, seq.roi));
    out.ok.push_back(ok);
  }
  out.ms_per_frame = total_ms / static_cast<double>(seq.frames.size() - 1);
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

nlohmann::json RunOurs(const Sequence& seq, tracker::Method method, tracker::WarpKind kind, const PeerTrack& peer) {
  tracker::TrackerOptions o;
  o.method = method;
  o.warp = kind;
  auto t = tracker::BuildTemplate(seq.frames[0], seq.roi, o);
  SEMVS_THROW_UNLESS(t.ok(), "tracker template: " << t.status().ToString());
  auto tmpl = std::make_shared<const tracker::Template>(std::move(t).value());
  tracker::Tracker trk(tmpl);
  tracker::TrackState state = tmpl->InitialState();
  // Template pixel -> template point (centred): our warps take centred points.
  Eigen::Matrix3d centre = Eigen::Matrix3d::Identity();
  centre.block<2, 1>(0, 2) = -tmpl->centre_px();
  int tracked = 0, peer_ok = 0;
  double total_ms = 0;
  std::vector<double> agreement, quality;
  for (size_t i = 1; i < seq.frames.size(); ++i) {
    const auto t0 = Clock::now();
    const tracker::TrackResult r = trk.Step(seq.frames[i], state);
    total_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    state = r.state;
    if (r.state.status != tracker::TrackStatus::kOk) continue;
    ++tracked;
    quality.push_back(r.quality);
    if (!peer.ok[i - 1]) continue;
    ++peer_ok;
    const Corners ours = MapCorners(r.state.warp.Matrix() * centre, seq.roi);
    double d = 0;
    for (int k = 0; k < 4; ++k) d += (ours[k] - peer.corners[i - 1][k]).norm() / 4.0;
    agreement.push_back(d);
  }
  const int total = static_cast<int>(seq.frames.size()) - 1;
  const double ms = total_ms / total;
  return {{"sequence", seq.name},
          {"method", tracker::ToString(method)},
          {"warp", tracker::ToString(kind)},
          {"frames_tracked", tracked},
          {"frames_total", total},
          {"frames_compared", peer_ok},
          {"agreement_median_px", Median(agreement)},
          {"agreement_max_px", agreement.empty() ? 0.0 : *std::max_element(agreement.begin(), agreement.end())},
          {"zncc_median", Median(quality)},
          {"ms_per_frame", ms},
          {"peer", "cv::findTransformECC (same template, own chain)"},
          {"peer_ms_per_frame", peer.ms_per_frame},
          {"speedup", ms > 0 ? peer.ms_per_frame / ms : 0.0}};
}

}  // namespace

nlohmann::json RunTrackingCases(const RealOptions& options) {
  const Sequence seq = LoadMire(options.smoke);
  std::vector<tracker::WarpKind> warps{tracker::WarpKind::kTranslation, tracker::WarpKind::kRigid,
                                       tracker::WarpKind::kSimilarity, tracker::WarpKind::kAffine,
                                       tracker::WarpKind::kHomography};
  std::vector<tracker::Method> methods{tracker::Method::kSsd, tracker::Method::kZncc, tracker::Method::kDefocus};
  if (options.smoke) {
    warps = {tracker::WarpKind::kHomography};
    methods = {tracker::Method::kZncc};
  }
  nlohmann::json out = nlohmann::json::array();
  for (tracker::WarpKind w : warps) {
    const PeerTrack peer = RunEcc(seq, w);
    for (tracker::Method m : methods) out.push_back(RunOurs(seq, m, w, peer));
  }
  return out;
}

}  // namespace semvs::bench_real
