#include "semvs/console/delivery.h"

namespace semvs::console {

bool DeliveryLimits::IsValid(std::string* why) const {
  std::string w;
  if (frame_queue_bytes < 1024) w = "frame_queue_bytes must be >= 1024";
  else if (small_queue_bytes < 1024) w = "small_queue_bytes must be >= 1024";
  if (why) *why = w;
  return w.empty();
}

Delivery Decide(bool is_frame, size_t queued_bytes, const DeliveryLimits& limits) {
  const size_t limit = is_frame ? limits.frame_queue_bytes : limits.small_queue_bytes;
  return queued_bytes <= limit ? Delivery::kSend : Delivery::kHoldLatest;
}

}  // namespace semvs::console
