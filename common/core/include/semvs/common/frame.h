#pragma once
// The one in-process frame type. Cores take and return this; the DDS adapter
// converts to/from semvs::msg::Frame in one place (common/dds/convert.h).
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>

#include "semvs/common/pose.h"

namespace semvs {

struct Frame {
  cv::Mat image;                 // CV_8UC1 (mono8) or CV_16UC1 (mono16)
  uint64_t seq = 0;
  double stamp_s = 0;            // seconds since epoch (or sim time)
  double pixel_size_um = 0;      // size of one pixel on the sample
  double magnification = 0;
  double working_distance_mm = 0;
  double dwell_time_us = 0;
  std::optional<Pose6> stage_pose;  // when known (sim: the truth)
};

}  // namespace semvs
