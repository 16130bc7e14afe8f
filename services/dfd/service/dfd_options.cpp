#include "dfd_options.h"

#include <filesystem>
#include <vector>

namespace semvs {
namespace dfd {
namespace {

std::vector<std::string> FunctionNames() {
  std::vector<std::string> names;
  for (SharpnessFunction f : AllSharpnessFunctions()) names.emplace_back(ToString(f));
  return names;
}

// The functions EstimateDepthMap takes (sums of local terms).
std::vector<std::string> LocalFunctionNames() {
  return {"tenengrad", "squared_gradient", "brenner", "threshold_absolute_gradient", "normalized_variance"};
}

// "" when `convert` does not throw, else its reason.
template <typename F>
std::string Problem(const F& convert) {
  try {
    convert();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

std::string TiffPathProblem(const std::string& path) {
  const std::filesystem::path p(path);
  if (p.extension() != ".tif" && p.extension() != ".tiff")
    return "depth map file '" + path + "' must end in .tif or .tiff";
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir)) return "depth map folder '" + dir.string() + "' does not exist";
  return "";
}

void CheckTiffPath(const std::string& path) {
  const std::string why = TiffPathProblem(path);
  SEMVS_THROW_UNLESS(why.empty(), why);
}

DepthMapOptions ServiceOptions::ToDepthMap() const {
  DepthMapOptions d;
  auto f = ParseSharpnessFunction(depth_map_function);
  SEMVS_THROW_UNLESS(f.ok(), f.status().message());
  d.function = *f;
  auto p = ParsePreFilter(prefilter);
  SEMVS_THROW_UNLESS(p.ok(), p.status().message());
  d.sharpness.prefilter.filter = *p;
  d.window_px = depth_map_window_px;
  d.fit_half_width_frames = depth_map_fit_half_width;
  d.min_snr = depth_map_min_snr;
  std::string why;
  SEMVS_THROW_UNLESS(d.IsValid(&why), "depth map: " << why);
  if (!depth_map_file.empty()) CheckTiffPath(depth_map_file);
  return d;
}

EstimatorOptions ServiceOptions::ToEstimator() const {
  EstimatorOptions e;
  auto f = ParseSharpnessFunction(function);
  SEMVS_THROW_UNLESS(f.ok(), f.status().message());
  e.function = *f;
  auto p = ParsePreFilter(prefilter);
  SEMVS_THROW_UNLESS(p.ok(), p.status().message());
  e.sharpness.prefilter.filter = e.gradient.prefilter.filter = e.fourier.prefilter.filter = *p;
  SEMVS_THROW_UNLESS(roi_x >= 0 && roi_y >= 0 && roi_width >= 0 && roi_height >= 0, "roi must be >= 0");
  e.roi = cv::Rect(roi_x, roi_y, roi_width, roi_height);
  e.aperture_radius_um = aperture_radius_um;
  SEMVS_THROW_UNLESS(side == "below" || side == "above", "side must be 'below' or 'above'");
  e.side = side == "below" ? DefocusSide::kBelowFocus : DefocusSide::kAboveFocus;
  e.use_particle_filter = particle_filter;
  e.particle_filter.num_particles = particles;
  std::string why;
  SEMVS_THROW_UNLESS(e.IsValid(&why), why);
  return e;
}

const OptionTable<ServiceOptions>& ServiceOptionTable() {
  using O = ServiceOptions;
  static const auto table =
      OptionTable<O>("dfd config")
          .Add("function", &O::function, OneOf{FunctionNames()}, "the sharpness function published per frame (§4.1.2)")
          .Add("prefilter", &O::prefilter, OneOf{{"none", "median3", "gaussian", "nlm"}},
               "denoising before every measure (Table 5.2)")
          .Add("roi_x", &O::roi_x, AtLeast(0), "left edge of the measures' ROI (px)")
          .Add("roi_y", &O::roi_y, AtLeast(0), "top edge of the ROI (px)")
          .Add("roi_width", &O::roi_width, AtLeast(0), "width of the ROI (px); width and height 0: the whole frame")
          .Add("roi_height", &O::roi_height, AtLeast(0), "height of the ROI (px)")
          .Add("aperture_radius_um", &O::aperture_radius_um, Above(0),
               "the analytic Jacobian's aperture prior until a training sweep learns it (um)")
          .Add("side", &O::side, OneOf{{"below", "above"}}, "side of focus of the one-sided depth (§7.4.2)")
          .Add("particle_filter", &O::particle_filter, "filter the depth with the particle filter (§7.4.3)")
          .Add("particles", &O::particles, InRange(2, 1e6), "particles of the filter")
          .Add("stage_timeout_s", &O::stage_timeout_s, Seconds(), "per stage move of a sweep (s)")
          .Add("frame_timeout_s", &O::frame_timeout_s, Seconds(), "per captured frame of a sweep (s)")
          .Add("max_sweep_steps", &O::max_sweep_steps, InRange(6, 100000),
               "steps a training sweep may have (a depth-map sweep: at most 256)")
          .Add("depth_map_file", &O::depth_map_file, "a .tif/.tiff path in an existing folder, or empty",
               [](const std::string& f) { return f.empty() ? std::string() : TiffPathProblem(f); },
               "DFD_DEPTH_MAP: the TIFF written unless the request names one (empty: none)")
          .Add("depth_map_function", &O::depth_map_function, OneOf{LocalFunctionNames()},
               "DFD_DEPTH_MAP: the local focus measure")
          .Add("depth_map_window_px", &O::depth_map_window_px, InRange(3, 255),
               "DFD_DEPTH_MAP: window of the local measure (px, odd)")
          .Add("depth_map_fit_half_width", &O::depth_map_fit_half_width, InRange(1, 20),
               "DFD_DEPTH_MAP: frames each side of the maximum in the peak fit")
          .Add("depth_map_min_snr", &O::depth_map_min_snr, Above(0),
               "DFD_DEPTH_MAP: a pixel is kept when its focus curve's prominence is this many times its noise")
          .Rule([](const O& o) {
            return o.depth_map_window_px % 2 == 1 ? std::string() : "depth_map_window_px must be odd";
          })
          .Rule([](const O& o) { return Problem([&] { o.ToEstimator(); }); })
          .Rule([](const O& o) { return Problem([&] { o.ToDepthMap(); }); });
  return table;
}

}  // namespace dfd

OptionDoc OptionDocOf_dfd() { return {"dfd", "docs/dfd.md", dfd::ServiceOptionTable().Markdown()}; }

}  // namespace semvs
