#pragma once
// `semvs bench real`: the estimators on real image data that Debian ships
// (visp-images-data, opencv-doc), each case with its figure and the peer
// beside it in the same run (issue 22). One function per kind of case; each
// returns its JSON objects (the keys of docs/bench-real.md).
//
//  - blur:        known-blur stacks (Gaussian σ 0..5 px + white noise σn) of
//                 real textures: the dfd Fourier σ and the noise level against
//                 the known values (the old whole-image Immerkær beside it);
//  - tracking:    a real planar-motion sequence, every tracker method and
//                 warp, against OpenCV's findTransformECC on the same template;
//  - calibration: real chessboard sets, our calibration against
//                 cv::calibrateCamera on the same detections and each on its
//                 own detections;
//  - loops:       closed loops on the real-texture samples (servo 5-DoF,
//                 hybrid positioning, autofocus) judged on the simulator's truth.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace semvs::bench_real {

// Where the Debian packages put their data.
std::string OpencvDataDir();   // opencv-doc: /usr/share/doc/opencv-doc/examples/data
std::string VispImagesDir();   // visp-images-data: /usr/share/visp-images-data/ViSP-images

struct RealOptions {
  bool smoke = false;          // one short case of each kind (CI)
  bool IsValid(std::string* why) const;
};

// A known-blur stack of one texture: frame i = round(clip(G_σi ∗ T + n_i)),
// T the texture's grey levels mapped to [20, 235] (no clipping of the noise),
// n_i white Gaussian of σn (seeded), 8-bit like a detector.
struct BlurStack {
  std::vector<double> sigma_px;
  std::vector<cv::Mat> frames;     // CV_8U
  double noise_sigma = 0;          // σn added
  double noise_truth = 0;          // sqrt(σn² + 1/12): with the 8-bit rounding
};
BlurStack MakeBlurStack(const cv::Mat& texture_grey, const std::vector<double>& sigma_px, double noise_sigma,
                        uint64_t seed);
// Loads an image file as grey; throws InputError naming the file and package when missing.
cv::Mat LoadGrey(const std::string& path);

nlohmann::json RunBlurCases(const RealOptions& options);
nlohmann::json RunTrackingCases(const RealOptions& options);
nlohmann::json RunCalibrationCases(const RealOptions& options);
nlohmann::json RunLoopCases(const RealOptions& options);

}  // namespace semvs::bench_real
