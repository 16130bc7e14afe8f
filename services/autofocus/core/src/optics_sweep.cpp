#include "semvs/autofocus/optics_sweep.h"

#include <algorithm>
#include <cmath>

#ifdef SEMVS_AUTOFOCUS_WITH_DFD
#include "semvs/dfd/gradient.h"
#include "semvs/dfd/optics.h"
#endif

namespace semvs::autofocus {

bool WdSweepOptions::IsValid(std::string* why) const {
  if (frames_per_pass >= 7 && frames_per_pass <= 101) return true;
  if (why) *why = "frames_per_pass must be in [7, 101]";
  return false;
}

double LearnedDepthOfField::DepthOfFieldUmAt(double wd_mm, double pixel_um) const {
  return 2.0 * pixel_um * wd_mm * 1000.0 / aperture_radius_um;
}

Result<LearnedDepthOfField> LearnDepthOfFieldByWdSweep(const std::function<Result<Frame>(double wd_mm)>& grab_at,
                                                       double wd_min_mm, double wd_max_mm,
                                                       const WdSweepOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("wd sweep: " + why);
  if (!(wd_min_mm > 0 && wd_max_mm > wd_min_mm)) return InvalidInput("wd sweep needs 0 < wd_min_mm < wd_max_mm");
#ifndef SEMVS_AUTOFOCUS_WITH_DFD
  (void)grab_at;
  return Refused("learning the depth of field needs the dfd core (built without it)");
#else
  const int n = options.frames_per_pass;
  LearnedDepthOfField out;
  // Pass 1: coarse, ascending.
  const double coarse_step = (wd_max_mm - wd_min_mm) / (n - 1);
  double best_g = -1, best_wd = wd_min_mm;
  for (int i = 0; i < n; ++i) {
    const double wd = wd_min_mm + i * coarse_step;
    auto f = grab_at(wd);
    if (!f.ok()) return f.status();
    ++out.frames;
    dfd::GradientOptions go;
    go.refuse_textureless = false;
    auto g = dfd::ComputeGradientFeature(f->image, {}, go);
    if (!g.ok()) return g.status();
    if (g->g_per_pixel > best_g) best_g = g->g_per_pixel, best_wd = wd;
  }
  // Pass 2: fine, ascending, over ±2 coarse steps around the sharpest.
  const double lo = std::max(wd_min_mm, best_wd - 2 * coarse_step);
  const double hi = std::min(wd_max_mm, best_wd + 2 * coarse_step);
  std::vector<dfd::SweepImage> sweep;
  Frame last;
  for (int i = 0; i < n; ++i) {
    const double wd = lo + (hi - lo) * i / (n - 1);
    auto f = grab_at(wd);
    if (!f.ok()) return f.status();
    ++out.frames;
    last = *f;
    sweep.push_back({wd * 1000.0, f->image});
  }
  if (!(last.pixel_size_um > 0)) return InvalidInput("wd sweep: frames carry no pixel size");
  const double wd_mid = 0.5 * (lo + hi);
  auto o = dfd::LearnOpticsFromSweep(sweep, wd_mid, last.pixel_size_um);
  if (!o.ok()) return Refused("depth of field not learned from the wd sweep: " + o.status().message());
  out.depth_of_field_um = o->depth_of_field_um;
  out.depth_of_field_std_um = o->depth_of_field_std_um;
  out.aperture_radius_um = o->aperture_radius_um;
  out.aperture_radius_std_um = o->aperture_radius_std_um;
  out.focus_wd_mm = o->focus_z_um * 1e-3;
  if (options.learn_hysteresis) {
    std::vector<dfd::SweepImage> down;
    for (int i = n - 1; i >= 0; --i) {
      const double wd = lo + (hi - lo) * i / (n - 1);
      auto f = grab_at(wd);
      if (!f.ok()) return f.status();
      ++out.frames;
      down.push_back({wd * 1000.0, f->image});
    }
    auto od = dfd::LearnOpticsFromSweep(down, wd_mid, last.pixel_size_um);
    if (!od.ok()) return Refused("hysteresis not learned from the descending pass: " + od.status().message());
    const double h = o->focus_z_um - od->focus_z_um;
    out.hysteresis_std_um = std::hypot(o->focus_z_std_um, od->focus_z_std_um);
    out.hysteresis_um = h > out.hysteresis_std_um ? h : 0.0;
  }
  out.working_distance_mm = wd_mid;
  out.pixel_size_um = last.pixel_size_um;
  return out;
#endif
}

}  // namespace semvs::autofocus
