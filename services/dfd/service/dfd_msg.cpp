#include "dfd_msg.h"

#include <array>
#include <type_traits>

#include "semvs/dds/convert.h"

namespace semvs::dfd {
namespace {

// The IDL's DfdFunction after UNSET, in the core enum's order.
constexpr std::array<std::pair<msg::DfdFunction, SharpnessFunction>, kNumSharpnessFunctions> kFunctions{{
    {msg::DFD_FUNCTION_THRESHOLD_ABSOLUTE_GRADIENT, SharpnessFunction::kThresholdAbsoluteGradient},
    {msg::DFD_FUNCTION_SQUARED_GRADIENT, SharpnessFunction::kSquaredGradient},
    {msg::DFD_FUNCTION_BRENNER, SharpnessFunction::kBrenner},
    {msg::DFD_FUNCTION_TENENGRAD, SharpnessFunction::kTenengrad},
    {msg::DFD_FUNCTION_GAUSSIAN_DERIVATIVE, SharpnessFunction::kGaussianDerivative},
    {msg::DFD_FUNCTION_NORMALIZED_VARIANCE, SharpnessFunction::kNormalizedVariance},
    {msg::DFD_FUNCTION_VOLLATH_F4, SharpnessFunction::kVollathF4},
    {msg::DFD_FUNCTION_VOLLATH_F5, SharpnessFunction::kVollathF5},
    {msg::DFD_FUNCTION_RANGE, SharpnessFunction::kRange},
    {msg::DFD_FUNCTION_ENTROPY, SharpnessFunction::kEntropy},
}};

}  // namespace

Result<SharpnessFunction> FromMsg(msg::DfdFunction f) {
  for (const auto& [m, core] : kFunctions)
    if (m == f) return core;
  std::string valid;
  for (const auto& [m, core] : kFunctions) valid += " " + std::string(ToString(core));
  return InvalidInput("unknown sharpness function (DfdFunction " + std::to_string(static_cast<int>(f)) +
                      "); valid:" + valid);
}

msg::DfdFunction ToMsg(SharpnessFunction f) {
  for (const auto& [m, core] : kFunctions)
    if (core == f) return m;
  return msg::DFD_FUNCTION_UNSET;
}

msg::SharpnessEstimate ToMsg(const EstimatorOutput& out, const Frame& frame) {
  msg::SharpnessEstimate m;
  const FrameEstimate& e = out.estimate;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.header().seq(frame.seq);
  m.frame_seq(frame.seq);
  m.function(e.function);
  m.value(e.sharpness.value);
  m.value_per_pixel(e.sharpness.value_per_pixel);
  m.roi_x(e.sharpness.roi.x);
  m.roi_y(e.sharpness.roi.y);
  m.roi_width(e.sharpness.roi.width);
  m.roi_height(e.sharpness.roi.height);
  m.gradient_g(e.gradient.g);
  m.dg_dz_per_um(e.jacobian_valid ? e.dg_dz_per_um * e.gradient.pixel_count : 0.0);
  m.sigma_valid(e.blur.has_value());
  m.sigma_px(e.blur ? e.blur->sigma_px : 0.0);
  const std::optional<double> z = e.depth_filtered ? std::optional<double>(e.depth_filtered->z_um)
                                  : e.depth_from_gradient ? std::optional<double>(e.depth_from_gradient->z_um)
                                                          : std::nullopt;
  m.depth_valid(z.has_value());
  m.depth_um(z.value_or(0.0));
  m.depth_std_um(e.depth_filtered ? e.depth_filtered->z_std_um : 0.0);
  m.noise_level(e.noise_level);
  if (out.status.ok()) {
    m.status(msg::REPLY_OK);
  } else {
    m.status(out.status.code() == StatusCode::kRefused ? msg::REPLY_REFUSED : msg::REPLY_ERROR);
    m.message(out.status.message());
  }
  return m;
}

// The learned optics into the model message (idl/Dfd.idl, DfdModel).
void OpticsToMsg(const LearnedOptics& o, msg::DfdModel* m) {
  m->optics_valid(true);
  m->sigma_per_um_px(o.slope_px_per_um);
  m->sigma_per_um_std_px(o.slope_std_px_per_um);
  m->depth_of_field_um(o.depth_of_field_um);
  m->depth_of_field_std_um(o.depth_of_field_std_um);
  m->aperture_radius_um(o.aperture_radius_um);
  m->aperture_radius_std_um(o.aperture_radius_std_um);
  m->focus_z_um(o.focus_z_um);
  m->focus_z_std_um(o.focus_z_std_um);
  m->g_peak_offset_um(o.g_peak_offset_um);
  m->g_peak_offset_std_um(o.g_peak_offset_std_um);
  m->start_below_focus(o.SideOf(0) == DefocusSide::kBelowFocus);
  m->side_significance(o.SideSignificance(0));
  m->optics_working_distance_mm(o.working_distance_mm);
  m->optics_pixel_size_um(o.pixel_size_um);
}

// The height map as published on rt/semvs/dfd/depth_map (idl/Dfd.idl).
msg::DepthMap ToMsg(const DepthMap& map, const Frame& first, double start_z_um, const std::string& file,
                    const DepthMapOptions& options) {
  msg::DepthMap m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.header().seq(first.seq);
  m.frame_seq(first.seq);
  m.width(static_cast<uint32_t>(map.height_um.cols));
  m.height(static_cast<uint32_t>(map.height_um.rows));
  auto copy = [](const cv::Mat& a, auto* out) {
    using T = typename std::remove_reference_t<decltype(*out)>::value_type;
    const cv::Mat c = a.isContinuous() ? a : a.clone();
    out->assign(c.ptr<T>(), c.ptr<T>() + c.total());
  };
  copy(map.height_um, &m.height_um());
  copy(map.confidence, &m.confidence());
  copy(map.mask, &m.mask());
  m.best_focus_z_um(map.best_focus_z_um);
  m.start_z_um(start_z_um);
  m.working_distance_mm(first.working_distance_mm);
  m.pixel_size_um(first.pixel_size_um);
  m.coverage(map.coverage);
  m.frames(static_cast<uint32_t>(map.frames));
  m.function(std::string(ToString(options.function)));
  m.file(file);
  return m;
}

}  // namespace semvs::dfd
