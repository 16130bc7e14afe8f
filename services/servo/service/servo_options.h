#pragma once
// semvs-servo's options (docs/servo.md, generated from the table): every
// tuning field of the servo core (FeatureOptions, ServoOptions,
// CoarseOptions) is a key; the core's IsValid checks each one.
#include <string>

#include <opencv2/core.hpp>

#include "semvs/common/option_table.h"
#include "semvs/servo/photometric.h"

namespace semvs::servo {

struct ServiceOptions {
  FeatureOptions feature;
  ServoOptions servo;
  double nominal_wd_mm = 10.0;  // default cM_F (sim.h convention)
  // The sample's height map at the goal: Z_c per pixel of the desired view
  // (µm, 32-bit float TIFF), from a DFD/AFM scan, a CAD model or the
  // simulator. With it, relief makes θx, θy observable under the parallel
  // model; without it every pixel gets the nominal depth.
  std::string height_map_path;
  // Where the desired view's depth comes from: "file" (height_map), "topic"
  // (the latest rt/semvs/dfd/depth_map when one has arrived; planar before),
  // "none" (planar). "auto": file when height_map is given, else none.
  std::string height_map_source = "auto";
  bool calibrated_camera_T_stage = true;  // camera_T_stage: calibrated | nominal
  cv::Mat height_map_um;                  // loaded from height_map_path (not a key)
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

// The table's Parse, then "auto" resolved, cM_F from nominal_wd_mm and the
// height map loaded and checked; throws InputError naming the key.
ServiceOptions LoadServiceOptions(const YAML::Node& config);

}  // namespace semvs::servo
