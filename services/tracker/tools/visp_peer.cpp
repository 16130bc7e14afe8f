#include "tools/visp_peer.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>

#include <visp3/core/vpImage.h>
#include <visp3/tt/vpTemplateTrackerSSDInverseCompositional.h>
#include <visp3/tt/vpTemplateTrackerWarpSRT.h>
#include <visp3/tt/vpTemplateTrackerZNCCInverseCompositional.h>

namespace semvs::tracker::visp_peer {

const char* Name(Tracker t) {
  return t == Tracker::kSsdInverseCompositional ? "vpTemplateTrackerSSDInverseCompositional"
                                                : "vpTemplateTrackerZNCCInverseCompositional";
}

Run TrackSequence(Tracker which, const std::vector<cv::Mat>& frames, const cv::Rect& roi,
                  const std::function<void(int, double*, double*)>& truth_centre, double loss_px) {
  std::vector<vpImage<unsigned char>> images;
  for (const cv::Mat& m : frames) {
    vpImage<unsigned char> I(m.rows, m.cols);
    for (int r = 0; r < m.rows; ++r) std::memcpy(I[r], m.ptr<unsigned char>(r), m.cols);
    images.push_back(I);
  }
  vpTemplateTrackerWarpSRT warp;
  std::unique_ptr<vpTemplateTracker> tracker;
  if (which == Tracker::kSsdInverseCompositional)
    tracker = std::make_unique<vpTemplateTrackerSSDInverseCompositional>(&warp);
  else
    tracker = std::make_unique<vpTemplateTrackerZNCCInverseCompositional>(&warp);
  // The same budget as ours: full sampling, 30 iterations, 3 pyramid levels down to full resolution.
  tracker->setSampling(1, 1);
  tracker->setLambda(0.001);
  tracker->setIterationMax(30);
  tracker->setPyramidal(3, 0);
  const double x0 = roi.x, y0 = roi.y, x1 = roi.x + roi.width - 1, y1 = roi.y + roi.height - 1;
  std::vector<vpImagePoint> pts = {vpImagePoint(y0, x0), vpImagePoint(y0, x1), vpImagePoint(y1, x1),
                                   vpImagePoint(y0, x0), vpImagePoint(y1, x1), vpImagePoint(y1, x0)};
  tracker->initFromPoints(images[0], pts, false);
  const double cu = roi.x + (roi.width - 1) * 0.5, cv_ = roi.y + (roi.height - 1) * 0.5;
  Run run;
  bool lost = false;
  double ms = 0;
  for (size_t k = 0; k < images.size(); ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    try {
      tracker->track(images[k]);
    } catch (const std::exception&) {
      lost = true;
    }
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    vpColVector X1(2), X2(2);
    X1[0] = cu;
    X1[1] = cv_;
    warp.warpX(X1, X2, tracker->getp());
    double tu = 0, tv = 0;
    truth_centre(static_cast<int>(k), &tu, &tv);
    const double err = std::hypot(X2[0] - tu, X2[1] - tv);
    if (!lost && std::isfinite(err) && err <= loss_px) ++run.frames_tracked;
    else lost = true;
  }
  run.ms_per_frame = ms / images.size();
  return run;
}

}  // namespace semvs::tracker::visp_peer
