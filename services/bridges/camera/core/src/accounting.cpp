#include "semvs/bridges/camera/accounting.h"

#include <cmath>

namespace semvs::bridges::camera {

uint64_t FrameIdTracker::Next(uint64_t frame_id) {
  uint64_t gap = 0;
  if (last_) {
    const uint64_t prev = *last_;
    if (prev <= 0xffff && frame_id <= 0xffff) {
      // 16-bit ids: forward distance modulo 2^16; a wrap skips id 0.
      uint64_t d = (frame_id + 0x10000 - prev) & 0xffff;
      if (frame_id < prev && d > 0) d -= 1;  // 0 is never sent
      // A jump back (more than half the id space ahead): the camera restarted.
      gap = (d > 0 && d <= 0x8000) ? d - 1 : 0;
    } else if (frame_id > prev) {
      gap = frame_id - prev - 1;
    }
  }
  last_ = frame_id;
  lost_ += gap;
  return gap;
}

double StampMapper::ToEpochS(uint64_t device_ns, uint64_t host_ns) {
  const int64_t offset = static_cast<int64_t>(host_ns) - static_cast<int64_t>(device_ns);
  if (!offset_ns_) {
    offset_ns_ = offset;
  } else {
    const double mapped_ns = static_cast<double>(device_ns) + static_cast<double>(*offset_ns_);
    if (std::abs(mapped_ns - static_cast<double>(host_ns)) > resync_s_ * 1e9) {
      offset_ns_ = offset;
      ++resyncs_;
    }
  }
  return (static_cast<double>(device_ns) + static_cast<double>(*offset_ns_)) * 1e-9;
}

}  // namespace semvs::bridges::camera
