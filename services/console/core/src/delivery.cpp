#include "semvs/console/delivery.h"

namespace semvs::console {

bool DeliveryLimits::IsValid(std::string* why) const {
  std::string w;
  if (frame_queue_bytes < 1024) w = "frame_queue_bytes must be >= 1024";
  else if (max_queue_bytes < frame_queue_bytes) w = "max_queue_bytes must be >= frame_queue_bytes";
  if (why) *why = w;
  return w.empty();
}

Delivery Decide(bool is_frame, size_t queued_bytes, const DeliveryLimits& limits) {
  if (is_frame) return queued_bytes <= limits.frame_queue_bytes ? Delivery::kSend : Delivery::kHoldLatest;
  return queued_bytes <= limits.max_queue_bytes ? Delivery::kSend : Delivery::kDrop;
}

}  // namespace semvs::console
