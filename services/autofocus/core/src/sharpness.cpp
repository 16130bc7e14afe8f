// Sharpness functions for the autofocus: G of eq. 6.3 (own, with the noise
// correction of focus_measures.h) and, when the dfd core is built, its named
// functions of §4.1.2.
#include <memory>

#include "semvs/autofocus/autofocus.h"

#ifdef SEMVS_AUTOFOCUS_WITH_DFD
#include "semvs/dfd/sharpness.h"
#endif

namespace semvs::autofocus {

std::vector<std::string> SharpnessNames() {
  std::vector<std::string> names{"gradient"};
#ifdef SEMVS_AUTOFOCUS_WITH_DFD
  for (dfd::SharpnessFunction f : dfd::AllSharpnessFunctions()) names.emplace_back(dfd::ToString(f));
#endif
  return names;
}

Result<SharpnessFn> MakeSharpness(std::string_view name, const MeasureOptions& measure) {
  if (name.empty() || name == "gradient" || name == "G") {
    auto meter = FocusMeter::Create(measure);
    if (!meter.ok()) return meter.status();
    auto shared = std::make_shared<const FocusMeter>(std::move(meter).value());
    return SharpnessFn([shared](const cv::Mat& image, const cv::Rect& roi) -> Result<double> {
      auto m = shared->Measure(image, roi);
      if (!m.ok()) return m.status();
      return m->g_signal_per_px;
    });
  }
#ifdef SEMVS_AUTOFOCUS_WITH_DFD
  auto f = dfd::ParseSharpnessFunction(name);
  if (f.ok()) {
    dfd::SharpnessOptions opts;
    if (measure.prefilter_sigma_px > 0) {
      opts.prefilter.filter = dfd::PreFilter::kGaussian;
      opts.prefilter.gaussian_sigma_px = measure.prefilter_sigma_px;
    }
    const dfd::SharpnessFunction fn = f.value();
    return SharpnessFn([fn, opts](const cv::Mat& image, const cv::Rect& roi) -> Result<double> {
      auto v = dfd::Sharpness(image, roi, fn, opts);
      if (!v.ok()) return v.status();
      return v->value_per_pixel;
    });
  }
#endif
  std::string list;
  for (const std::string& n : SharpnessNames()) list += (list.empty() ? "" : ", ") + n;
  return InvalidInput("unknown sharpness function '" + std::string(name) + "' (" + list + ")");
}

}  // namespace semvs::autofocus
