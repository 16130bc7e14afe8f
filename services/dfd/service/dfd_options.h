#pragma once
// semvs-dfd's options (docs/dfd.md, generated from the table) and their
// conversion into the core's EstimatorOptions and DepthMapOptions.
#include <string>

#include "semvs/common/option_table.h"
#include "semvs/dfd/depth_map.h"
#include "semvs/dfd/estimator.h"

namespace semvs::dfd {

struct ServiceOptions {
  std::string function = "tenengrad";
  std::string prefilter = "median3";   // §4.2.3 uses a 3×3 median
  int roi_x = 0, roi_y = 0, roi_width = 0, roi_height = 0;  // 0×0: whole frame
  double aperture_radius_um = 90;
  std::string side = "below";          // one-sided depth (§7.4.2): below | above
  bool particle_filter = true;
  int particles = 200;
  double stage_timeout_s = 30;         // per move of a training sweep
  double frame_timeout_s = 10;         // per captured training frame
  int max_sweep_steps = 400;
  // DFD_DEPTH_MAP (docs/depth-map.md): the TIFF to write (empty: none unless
  // the request names one) and the shape-from-focus options.
  std::string depth_map_file;
  std::string depth_map_function = "tenengrad";
  int depth_map_window_px = 41;
  int depth_map_fit_half_width = 10;
  double depth_map_min_snr = 16;

  // The core's options; throw InputError when they do not validate.
  DepthMapOptions ToDepthMap() const;
  EstimatorOptions ToEstimator() const;
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

// "" when `path` is a .tif/.tiff in an existing folder, else why not.
std::string TiffPathProblem(const std::string& path);
// Throws InputError with TiffPathProblem's reason.
void CheckTiffPath(const std::string& path);

}  // namespace semvs::dfd
