#pragma once
// Autofocus learns the column's depth of field from its own working-distance
// sweep (issue 15): no aperture is given. Two passes, each ascending in W (so
// a lens hysteresis offsets every frame of a pass alike and leaves the slope):
//  1. coarse: `frames_per_pass` WDs uniformly over [wd_min, wd_max]; the
//     sharpest frame brackets focus between its neighbours;
//  2. fine: `frames_per_pass` WDs over the two coarse steps either side of it.
//  3. (learn_hysteresis) the fine pass again, descending.
// The fine pass's frames go to dfd::LearnOpticsFromSweep (blur matched against
// the sharpest frame, σ² quadratic in W): slope k px/µm, D = 1/k at this
// column setting, R_a = 2 k W / p for other settings, each with its 1-σ.
// Hysteresis: ascending, the focal plane lags h/2 below the command, so focus
// is commanded at W* + h/2; descending at W* − h/2: h = difference of the two
// passes' σ minima (full width, as Options::hysteresis_um).
#include <functional>

#include "semvs/common/frame.h"
#include "semvs/common/status.h"

namespace semvs::autofocus {

struct WdSweepOptions {
  int frames_per_pass = 13;
  bool learn_hysteresis = true;
  bool IsValid(std::string* why) const;
};

struct LearnedDepthOfField {
  double depth_of_field_um = 0;      // at the sweep's working distance and pixel size
  double depth_of_field_std_um = 0;
  double aperture_radius_um = 0;     // R_a = 2 s W / D (eq. 1.2)
  double aperture_radius_std_um = 0;
  double focus_wd_mm = 0;            // σ minimum on the commanded WD axis, ascending
  double hysteresis_um = 0;          // learned full width (0 when not learned or below its 1-σ)
  double hysteresis_std_um = 0;
  double working_distance_mm = 0;    // of the sweep
  double pixel_size_um = 0;
  int frames = 0;                    // images the sweep took
  // D at another column setting (D ∝ s W).
  double DepthOfFieldUmAt(double working_distance_mm, double pixel_size_um) const;
};

// `grab_at(wd_mm)`: set the column to wd_mm and return the next frame there.
// Refused when the dfd core is not built in or the sweep cannot be fitted.
Result<LearnedDepthOfField> LearnDepthOfFieldByWdSweep(const std::function<Result<Frame>(double wd_mm)>& grab_at,
                                                       double wd_min_mm, double wd_max_mm,
                                                       const WdSweepOptions& options = {});

}  // namespace semvs::autofocus
