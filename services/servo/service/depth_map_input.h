#pragma once
// The taught view's depth for the servo from rt/semvs/dfd/depth_map (the dfd
// service's DFD_DEPTH_MAP, idl/Dfd.idl DepthMap; docs/depth-map.md): Z_c per
// pixel = working_distance_mm·1000 + best_focus_z_um − height_um, and the
// mask of the measured pixels. Adapter code (knows the message type).
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs_msgs/Dfd.h"

namespace semvs::servo {

struct DesiredDepth {
  cv::Mat depth_um;   // CV_32F, Z_c (µm) per pixel; unmeasured pixels hold the median measured Z_c
  cv::Mat mask;       // CV_8U, 255 where measured: the servo uses those pixels only
  uint64_t frame_seq = 0;
  double coverage = 0;
  std::string Describe() const;  // "rt/semvs/dfd/depth_map (frame N, coverage C)"
};

// InvalidInput when the sizes disagree, nothing is measured, or a measured
// pixel's Z_c is not finite and > 0.
Result<DesiredDepth> DesiredDepthFromMsg(const msg::DepthMap& m);

}  // namespace semvs::servo
