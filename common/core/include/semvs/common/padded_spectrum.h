#pragma once
// The two pieces of a phase correlation that tolerates large shifts, shared
// by the servo's coarse alignment (services/servo/core/src/coarse.cpp) and
// the hand-eye registration (services/calibration/core/src/registration.cpp).
#include <opencv2/core.hpp>

namespace semvs {

// A CV_32F weight of `size`: 1 inside, a raised cosine falling to 0 over the
// outer `edge` px of each side (edge >= 1). A full Hanning window would weight
// down the overlap of a large shift, which lies at the frame edges.
cv::Mat BorderTaper(cv::Size size, int edge);

// The complex spectrum (CV_32FC2) of `img` (CV_32F) minus its mean, times
// `taper` (same size), zero-padded to at least twice its size in each
// direction (cv::getOptimalDFTSize of 2·rows, 2·cols): shifts up to the frame
// size are not wrapped around. Where 2·n is already an optimal DFT size (any
// 2^a·3^b·5^c, e.g. 512) the padding is exactly 2·n.
cv::Mat PaddedSpectrum(const cv::Mat& img, const cv::Mat& taper);

// The phase-correlation surface (CV_32F, the padded size) of two such
// spectra: the cross-power spectrum of `moving` against `ref`, whitened to
// unit magnitude, back-transformed. Its peak at (x, y) is the shift
// (SignedShift(x, cols), SignedShift(y, rows)) of moving against ref.
cv::Mat PhaseCorrelationSurface(const cv::Mat& moving_spectrum, const cv::Mat& ref_spectrum);

// Index i of a circular axis of length n as a signed shift in [-n/2, n/2).
inline int SignedShift(int i, int n) { return i >= n / 2 ? i - n : i; }

}  // namespace semvs
