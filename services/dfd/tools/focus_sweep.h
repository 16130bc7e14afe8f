#pragma once
// Focus sweeps for `semvs focus-curve` and `semvs bench dfd`: every sharpness
// function, G, L_G and the Fourier σ of a frame against an in-focus reference.
// Tool code (links the simulator through its callers), not part of the core API.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs/dfd/fourier_blur.h"
#include "semvs/dfd/gradient.h"
#include "semvs/dfd/sharpness.h"

namespace semvs::dfd::tools {

struct SweepOptions {
  SharpnessOptions sharpness;
  GradientOptions gradient;
  FourierBlurOptions fourier;
};

// One step of a focus curve as JSON: G, G per pixel, ∂G/∂(σ²), σ (when the
// reference is usable) and functions{name: value}. `status` says why G is missing.
nlohmann::json AnalyseFrame(const cv::Mat& image, const FourierReference* reference,
                            const SweepOptions& options);

}  // namespace semvs::dfd::tools
