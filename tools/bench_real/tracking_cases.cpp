// tracking[]: ViSP's "mire-2" sequence (visp-images-data: a planar target
// moved by hand in front of a camera, 384 x 288, perspective motion), every
// tracker method x warp, against two independent estimates on the same
// frames and template, each chained on its own previous estimate:
//  - OpenCV's findTransformECC (Evangelidis & Psarakis) with the matching
//    motion model (translation, Euclidean = rigid, affine, homography; it has
//    no similarity: it fits affine there, flagged model_matches = false);
//  - ViSP's SSD inverse-compositional template tracker with the matching
//    warp for all five (translation, RT, SRT, affine, homography).
// The row's `peer` is ECC where its model matches, ViSP for the similarity;
// `peers[]` lists both.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "real_bench.h"
#ifdef SEMVS_HAVE_VISP
#include "visp_tracking_peer.h"
#endif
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

const char* EccMotionName(int motion) {
  switch (motion) {
    case cv::MOTION_TRANSLATION: return "MOTION_TRANSLATION";
    case cv::MOTION_EUCLIDEAN: return "MOTION_EUCLIDEAN";
    case cv::MOTION_HOMOGRAPHY: return "MOTION_HOMOGRAPHY";
    default: return "MOTION_AFFINE";
  }
}

// CPU time of the whole process (all threads: OpenCV's parallel workers
// included), ms: less sensitive to the machine's load than wall time.
double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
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

// One independent estimate over the sequence.
struct PeerTrack {
  std::string name;
  bool model_matches = true;     // the same motion model as ours
  std::vector<Corners> corners;  // per frame after the reference
  std::vector<bool> ok;
  double ms_per_frame = 0;
  double cpu_ms_per_frame = 0;
  std::vector<double> frame_ms;  // wall time of each frame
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
  out.name = std::string("cv::findTransformECC ") + EccMotionName(motion);
  out.model_matches = kind != tracker::WarpKind::kSimilarity;
  double total_ms = 0, total_cpu_ms = 0;
  for (size_t i = 1; i < seq.frames.size(); ++i) {
    cv::Mat img;
    seq.frames[i].convertTo(img, CV_32F);
    cv::Mat trial = W.clone();
    const double c0 = ProcessCpuMs();
    const auto t0 = Clock::now();
    bool ok = true;
    try {
      cv::findTransformECC(tmpl, img, trial, motion, crit, cv::noArray(), 5);
    } catch (const cv::Exception&) {
      ok = false;  // did not converge: keep the last warp
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    total_ms += ms;
    out.frame_ms.push_back(ms);
    total_cpu_ms += ProcessCpuMs() - c0;
    if (ok) W = trial;
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    for (int r = 0; r < W.rows; ++r)
      for (int c = 0; c < 3; ++c) M(r, c) = W.at<float>(r, c);
    out.corners.push_back(MapCorners(M, seq.roi));
    out.ok.push_back(ok);
  }
  out.ms_per_frame = total_ms / static_cast<double>(seq.frames.size() - 1);
  out.cpu_ms_per_frame = total_cpu_ms / static_cast<double>(seq.frames.size() - 1);
  return out;
}

#ifdef SEMVS_HAVE_VISP
PeerTrack RunVisp(const Sequence& seq, tracker::WarpKind kind) {
  const visp_tt::Model model = static_cast<visp_tt::Model>(static_cast<int>(kind));
  const visp_tt::Track t = visp_tt::TrackSequence(model, seq.frames, seq.roi);
  PeerTrack out;
  out.name = t.name;
  out.ok = t.ok;
  out.ms_per_frame = t.ms_per_frame;
  out.cpu_ms_per_frame = t.cpu_ms_per_frame;
  out.frame_ms = t.frame_ms;
  for (const auto& c : t.corners)
    out.corners.push_back({Eigen::Vector2d(c[0], c[1]), Eigen::Vector2d(c[2], c[3]), Eigen::Vector2d(c[4], c[5]),
                           Eigen::Vector2d(c[6], c[7])});
  return out;
}
#endif

// The peers of one warp; the first is the row's `peer`: ECC where its model
// matches ours, else ViSP (when built with ViSP).
std::vector<PeerTrack> RunPeers(const Sequence& seq, tracker::WarpKind kind) {
  std::vector<PeerTrack> peers;
  peers.push_back(RunEcc(seq, kind));
#ifdef SEMVS_HAVE_VISP
  peers.push_back(RunVisp(seq, kind));
  if (!peers.front().model_matches) std::swap(peers.front(), peers.back());
#endif
  return peers;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Our track over the sequence: corners per frame (only where ok).
struct OurTrack {
  std::vector<Corners> corners;
  std::vector<bool> ok;
  std::vector<double> quality;
  double ms_per_frame = 0;
  double cpu_ms_per_frame = 0;
  std::vector<double> frame_ms;  // wall time of each frame
};

OurTrack TrackOurs(const Sequence& seq, tracker::Method method, tracker::WarpKind kind) {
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
  OurTrack out;
  double total_ms = 0, total_cpu_ms = 0;
  for (size_t i = 1; i < seq.frames.size(); ++i) {
    const double c0 = ProcessCpuMs();
    const auto t0 = Clock::now();
    const tracker::TrackResult r = trk.Step(seq.frames[i], state);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    total_ms += ms;
    out.frame_ms.push_back(ms);
    total_cpu_ms += ProcessCpuMs() - c0;
    state = r.state;
    const bool ok = r.state.status == tracker::TrackStatus::kOk;
    out.ok.push_back(ok);
    out.corners.push_back(MapCorners(r.state.warp.Matrix() * centre, seq.roi));
    if (ok) out.quality.push_back(r.quality);
  }
  out.ms_per_frame = total_ms / static_cast<double>(seq.frames.size() - 1);
  out.cpu_ms_per_frame = total_cpu_ms / static_cast<double>(seq.frames.size() - 1);
  return out;
}

// Agreement of ours with one peer: mean corner distance per frame where both are ok.
nlohmann::json Compare(const OurTrack& ours, const PeerTrack& peer) {
  std::vector<double> d;
  for (size_t i = 0; i < ours.corners.size(); ++i) {
    if (!ours.ok[i] || !peer.ok[i]) continue;
    double s = 0;
    for (int k = 0; k < 4; ++k) s += (ours.corners[i][k] - peer.corners[i][k]).norm() / 4.0;
    d.push_back(s);
  }
  const double ms = ours.ms_per_frame;
  // Medians of the per-frame wall times: robust to the frames where the
  // process was descheduled (a loaded machine), on both sides alike.
  const double median_ms = Median(ours.frame_ms), peer_median_ms = Median(peer.frame_ms);
  return {{"peer", peer.name},
          {"model_matches", peer.model_matches},
          {"frames_compared", static_cast<int>(d.size())},
          {"peer_frames_ok", static_cast<int>(std::count(peer.ok.begin(), peer.ok.end(), true))},
          {"agreement_median_px", Median(d)},
          {"agreement_max_px", d.empty() ? 0.0 : *std::max_element(d.begin(), d.end())},
          {"peer_ms_per_frame", peer.ms_per_frame},
          {"speedup", ms > 0 ? peer.ms_per_frame / ms : 0.0},
          {"peer_cpu_ms_per_frame", peer.cpu_ms_per_frame},
          {"speedup_cpu", ours.cpu_ms_per_frame > 0 ? peer.cpu_ms_per_frame / ours.cpu_ms_per_frame : 0.0},
          {"peer_ms_per_frame_median", peer_median_ms},
          {"speedup_median", median_ms > 0 ? peer_median_ms / median_ms : 0.0}};
}

nlohmann::json RunOurs(const Sequence& seq, tracker::Method method, tracker::WarpKind kind,
                       const std::vector<PeerTrack>& peers) {
  const OurTrack ours = TrackOurs(seq, method, kind);
  nlohmann::json all = nlohmann::json::array();
  for (const PeerTrack& p : peers) all.push_back(Compare(ours, p));
  const nlohmann::json& main = all.front();
  return {{"sequence", seq.name},
          {"method", tracker::ToString(method)},
          {"warp", tracker::ToString(kind)},
          {"frames_tracked", static_cast<int>(std::count(ours.ok.begin(), ours.ok.end(), true))},
          {"frames_total", static_cast<int>(ours.ok.size())},
          {"frames_compared", main["frames_compared"]},
          {"agreement_median_px", main["agreement_median_px"]},
          {"agreement_max_px", main["agreement_max_px"]},
          {"zncc_median", Median(ours.quality)},
          {"ms_per_frame", ours.ms_per_frame},
          {"cpu_ms_per_frame", ours.cpu_ms_per_frame},
          {"peer", main["peer"]},
          {"peer_ms_per_frame", main["peer_ms_per_frame"]},
          {"speedup", main["speedup"]},
          {"peer_cpu_ms_per_frame", main["peer_cpu_ms_per_frame"]},
          {"speedup_cpu", main["speedup_cpu"]},
          {"ms_per_frame_median", Median(ours.frame_ms)},
          {"peer_ms_per_frame_median", main["peer_ms_per_frame_median"]},
          {"speedup_median", main["speedup_median"]},
          {"opencv_threads", cv::getNumThreads()},
          {"peers", all}};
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
    const std::vector<PeerTrack> peers = RunPeers(seq, w);
    for (tracker::Method m : methods) out.push_back(RunOurs(seq, m, w, peers));
  }
  return out;
}

}  // namespace semvs::bench_real
