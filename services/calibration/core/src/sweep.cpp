#include "semvs/calibration/sweep.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace semvs::calibration {

Result<SweepFit> FitMagnificationSweep(const std::vector<SweepPoint>& points) {
  std::set<double> mags;
  for (const auto& p : points) {
    if (!(p.magnification > 0) || !(p.px > 0) || !(p.py > 0) || !std::isfinite(p.px) || !std::isfinite(p.py))
      return InvalidInput("sweep: every point needs a positive magnification and pixel size");
    mags.insert(p.magnification);
  }
  if (mags.size() < 2) return InvalidInput("sweep: need at least two distinct magnifications");
  const double n = static_cast<double>(points.size());
  SweepFit fit;
  double smx = 0, smy = 0, sm2 = 0;
  for (const auto& p : points) {
    fit.kx += p.px / p.magnification / n;
    fit.ky += p.py / p.magnification / n;
    smx += p.px * p.magnification;
    smy += p.py * p.magnification;
    sm2 += p.magnification * p.magnification;
  }
  fit.kx_ls = smx / sm2;
  fit.ky_ls = smy / sm2;
  double vx = 0, vy = 0;
  for (const auto& p : points) {
    const double dx = p.px / p.magnification - fit.kx, dy = p.py / p.magnification - fit.ky;
    vx += dx * dx;
    vy += dy * dy;
    fit.kx_max_dev_rel = std::max(fit.kx_max_dev_rel, std::abs(dx) / fit.kx);
    fit.ky_max_dev_rel = std::max(fit.ky_max_dev_rel, std::abs(dy) / fit.ky);
  }
  fit.kx_spread_rel = std::sqrt(vx / (n - 1)) / fit.kx;
  fit.ky_spread_rel = std::sqrt(vy / (n - 1)) / fit.ky;
  return fit;
}

}  // namespace semvs::calibration
