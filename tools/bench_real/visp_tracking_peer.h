#pragma once
// The second independent estimate of `bench real` tracking[]: ViSP's
// template tracker (vpTemplateTrackerSSDInverseCompositional, Baker &
// Matthews' SSD inverse compositional) with the warp of the same motion
// model as ours — translation, RT (rigid), SRT (similarity), affine,
// homography — configured as ViSP's template-tracking tutorial recommends.
// ViSP is GPL and its headers are not C++20: this is a C++17 library with a
// ViSP-free interface, built only when ViSP is found.
#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace semvs::bench_real::visp_tt {

enum class Model { kTranslation, kRigid, kSimilarity, kAffine, kHomography };

struct Track {
  std::string name;                               // the ViSP classes used
  // Per frame after the reference: the template's corners (pixels (0,0),
  // (w-1,0), (w-1,h-1), (0,h-1) of the ROI) in the image, u0 v0 u1 v1 ...
  std::vector<std::array<double, 8>> corners;
  std::vector<bool> ok;                           // false where track() threw
  double ms_per_frame = 0;                        // wall time of track() only
  double cpu_ms_per_frame = 0;                    // process CPU time of track()
  std::vector<double> frame_ms;                   // wall time of each track()
};

// frames: CV_8UC1, frames[0] the reference holding the template `roi`;
// tracks frames[1..] chained on its own estimate.
Track TrackSequence(Model model, const std::vector<cv::Mat>& frames, const cv::Rect& roi);

}  // namespace semvs::bench_real::visp_tt
