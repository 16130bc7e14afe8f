#pragma once
// Shared helpers of the dfd core (not part of the public API).
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"

namespace semvs::dfd::internal {

// Validates a single-channel 2-D image and a ROI inside it (empty ROI at the
// origin: the whole image), at least min_side pixels on each side.
Result<cv::Rect> CheckImageAndRoi(const cv::Mat& image, const cv::Rect& roi, int min_side);

// Σ (Sx*I)² + (Sy*I)² over the pixels whose 3×3 neighbourhood lies in f (eq. 4.6–4.7).
double SobelEnergy(const cv::Mat& f);

// Real roots of a z² + b z + c = 0, ascending (a may be ~0: then the linear root).
std::vector<double> SolveQuadratic(double a, double b, double c);

}  // namespace semvs::dfd::internal
