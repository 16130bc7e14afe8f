#include "visp_tracking_peer.h"

#include <chrono>
#include <ctime>
#include <cstring>
#include <memory>
#include <stdexcept>

#include <visp3/core/vpImage.h>
#include <visp3/tt/vpTemplateTrackerSSDInverseCompositional.h>
#include <visp3/tt/vpTemplateTrackerWarpAffine.h>
#include <visp3/tt/vpTemplateTrackerWarpHomography.h>
#include <visp3/tt/vpTemplateTrackerWarpRT.h>
#include <visp3/tt/vpTemplateTrackerWarpSRT.h>
#include <visp3/tt/vpTemplateTrackerWarpTranslation.h>

namespace semvs::bench_real::visp_tt {
namespace {

std::unique_ptr<vpTemplateTrackerWarp> MakeWarp(Model model, std::string* name) {
  switch (model) {
    case Model::kTranslation: *name = "vpTemplateTrackerWarpTranslation"; return std::make_unique<vpTemplateTrackerWarpTranslation>();
    case Model::kRigid: *name = "vpTemplateTrackerWarpRT"; return std::make_unique<vpTemplateTrackerWarpRT>();
    case Model::kSimilarity: *name = "vpTemplateTrackerWarpSRT"; return std::make_unique<vpTemplateTrackerWarpSRT>();
    case Model::kAffine: *name = "vpTemplateTrackerWarpAffine"; return std::make_unique<vpTemplateTrackerWarpAffine>();
    case Model::kHomography: *name = "vpTemplateTrackerWarpHomography"; return std::make_unique<vpTemplateTrackerWarpHomography>();
  }
  throw std::invalid_argument("unknown ViSP warp model");
}

vpImage<unsigned char> ToVisp(const cv::Mat& m) {
  if (m.type() != CV_8UC1) throw std::invalid_argument("ViSP peer needs CV_8UC1 frames");
  vpImage<unsigned char> I(static_cast<unsigned>(m.rows), static_cast<unsigned>(m.cols));
  for (int r = 0; r < m.rows; ++r) std::memcpy(I[r], m.ptr<unsigned char>(r), static_cast<size_t>(m.cols));
  return I;
}

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

}  // namespace

Track TrackSequence(Model model, const std::vector<cv::Mat>& frames, const cv::Rect& roi) {
  if (frames.size() < 2) throw std::invalid_argument("ViSP peer needs a reference and at least one frame");
  std::vector<vpImage<unsigned char>> images;
  images.reserve(frames.size());
  for (const cv::Mat& m : frames) images.push_back(ToVisp(m));
  Track out;
  std::string warp_name;
  std::unique_ptr<vpTemplateTrackerWarp> warp = MakeWarp(model, &warp_name);
  vpTemplateTrackerSSDInverseCompositional tracker(warp.get());
  out.name = "ViSP vpTemplateTrackerSSDInverseCompositional + " + warp_name;
  // ViSP's template-tracking tutorial: sampling 2x2, gain 0.001, at most 200
  // iterations, 2-level pyramid. The tutorial stops at level 1 for 640x480
  // frames; these are 384x288, so it runs down to full resolution (level 0).
  tracker.setSampling(2, 2);
  tracker.setLambda(0.001);
  tracker.setIterationMax(200);
  tracker.setPyramidal(2, 0);
  // The ROI as two triangles (ViSP zones are triangulated), reference pixels.
  const double u0 = roi.x, v0 = roi.y, u1 = roi.x + roi.width - 1, v1 = roi.y + roi.height - 1;
  std::vector<vpImagePoint> tri = {vpImagePoint(v0, u0), vpImagePoint(v0, u1), vpImagePoint(v1, u1),
                                   vpImagePoint(v0, u0), vpImagePoint(v1, u1), vpImagePoint(v1, u0)};
  tracker.initFromPoints(images[0], tri, false);
  const double cu[4] = {u0, u1, u1, u0}, cv[4] = {v0, v0, v1, v1};
  double total_ms = 0, total_cpu_ms = 0;
  for (size_t k = 1; k < images.size(); ++k) {
    bool ok = true;
    const double c0 = ProcessCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    try {
      tracker.track(images[k]);
    } catch (const std::exception&) {
      ok = false;
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    total_ms += ms;
    out.frame_ms.push_back(ms);
    total_cpu_ms += ProcessCpuMs() - c0;
    const vpColVector p = tracker.getp();
    std::array<double, 8> c{};
    for (int i = 0; i < 4; ++i) {
      vpColVector X1(2), X2(2);
      X1[0] = cu[i];
      X1[1] = cv[i];
      warp->warpX(X1, X2, p);
      c[2 * i] = X2[0];
      c[2 * i + 1] = X2[1];
      if (!std::isfinite(X2[0]) || !std::isfinite(X2[1])) ok = false;
    }
    out.corners.push_back(c);
    out.ok.push_back(ok);
  }
  out.ms_per_frame = total_ms / static_cast<double>(images.size() - 1);
  out.cpu_ms_per_frame = total_cpu_ms / static_cast<double>(images.size() - 1);
  return out;
}

}  // namespace semvs::bench_real::visp_tt
