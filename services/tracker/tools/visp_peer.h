#pragma once
// ViSP 3.5 template trackers as the benchmark's peer, behind a ViSP-free
// interface: ViSP's headers do not compile as C++20, so visp_peer.cpp is
// built alone as C++17 and only the benchmark links it (ViSP is GPL).
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace semvs::tracker::visp_peer {

enum class Tracker { kSsdInverseCompositional, kZnccInverseCompositional };
const char* Name(Tracker t);

struct Run {
  double ms_per_frame = 0;
  int frames_tracked = 0;   // until the centre is more than loss_px from the truth
};

// Tracks `frames` (CV_8UC1) with an sRt warp and a template `roi` of frame 0.
// truth_centre(k, &u, &v): the true image position of the template centre.
Run TrackSequence(Tracker which, const std::vector<cv::Mat>& frames, const cv::Rect& roi,
                  const std::function<void(int, double*, double*)>& truth_centre, double loss_px);

}  // namespace semvs::tracker::visp_peer
