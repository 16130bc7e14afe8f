#include "focus_sweep.h"

#include <cmath>

namespace semvs::dfd::tools {

nlohmann::json AnalyseFrame(const cv::Mat& image, const FourierReference* reference,
                            const SweepOptions& options) {
  nlohmann::json j;
  auto all = AllSharpness(image, {}, options.sharpness);
  nlohmann::json functions = nlohmann::json::object();
  if (all.ok()) {
    for (int i = 0; i < kNumSharpnessFunctions; ++i) {
      const double v = (*all)[i].value;
      functions[std::string(ToString(AllSharpnessFunctions()[i]))] =
          std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
    }
  }
  j["functions"] = functions;
  GradientOptions go = options.gradient;
  auto g = ComputeGradientFeature(image, {}, go);
  if (g.ok()) {
    j["G"] = g->g;
    j["G_per_pixel"] = g->g_per_pixel;
    j["dG_dsigma_sq"] = g->dg_dsigma_sq_px2;
    j["noise_level"] = g->noise_level;
    j["status"] = "ok";
  } else {
    // Keep the value for the curve, but say that the frame would be refused.
    go.refuse_textureless = false;
    auto raw = ComputeGradientFeature(image, {}, go);
    j["G"] = raw.ok() ? nlohmann::json(raw->g) : nlohmann::json(nullptr);
    j["G_per_pixel"] = raw.ok() ? nlohmann::json(raw->g_per_pixel) : nlohmann::json(nullptr);
    j["status"] = g.status().ToString();
  }
  j["sigma"] = nullptr;
  if (reference) {
    auto b = EstimateBlur(*reference, image);
    if (b.ok()) {
      j["sigma"] = b->sigma_px;
      j["sigma_sq_px2"] = b->sigma_sq_px2;
    }
  }
  return j;
}

}  // namespace semvs::dfd::tools
