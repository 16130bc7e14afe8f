#pragma once
// Per-client delivery under backpressure: a slow client must never slow the
// rig nor grow the gateway's memory without bound. The adapter asks Decide()
// before each send with the bytes already queued on that client's socket:
//   - frames (large, periodic) are sent only when the queue is below
//     frame_queue_bytes; otherwise the newest frame is held (replacing any
//     older held one) and sent when the queue drains — the client sees the
//     latest frame, never a backlog;
//   - small messages are sent unless the queue exceeds max_queue_bytes, then
//     dropped (and counted).
#include <cstddef>
#include <string>

namespace semvs::console {

struct DeliveryLimits {
  size_t frame_queue_bytes = 256 * 1024;     // a frame waits while more than this is queued
  size_t max_queue_bytes = 8 * 1024 * 1024;  // small messages dropped above this

  bool IsValid(std::string* why) const;
};

enum class Delivery { kSend, kHoldLatest, kDrop };

Delivery Decide(bool is_frame, size_t queued_bytes, const DeliveryLimits& limits);

}  // namespace semvs::console
