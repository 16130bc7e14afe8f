#pragma once
// Magnification sweep (thesis Tables 2.3–2.5): with the parallel model the
// pixel size grows linearly with magnification, p = k·M; k is a property of
// the microscope (and the frame width), the same at every magnification.
#include <vector>

#include "semvs/common/status.h"

namespace semvs::calibration {

struct SweepPoint {
  double magnification = 0;
  double px = 0, py = 0;  // px/µm
  double rms_px = 0;
};

struct SweepFit {
  // k = mean of p/M over the sweep (each magnification weighs the same, as in
  // the tables' p/M columns), in px/µm per ×.
  double kx = 0, ky = 0;
  // Spread of p/M: sample standard deviation relative to k, and the largest
  // relative deviation of one magnification from k.
  double kx_spread_rel = 0, ky_spread_rel = 0;
  double kx_max_dev_rel = 0, ky_max_dev_rel = 0;
  // Least squares through the origin, p = k·M (dominated by high M).
  double kx_ls = 0, ky_ls = 0;
};

// Needs two or more distinct, positive magnifications and positive p.
Result<SweepFit> FitMagnificationSweep(const std::vector<SweepPoint>& points);

}  // namespace semvs::calibration
