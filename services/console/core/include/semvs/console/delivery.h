#pragma once
// Per-client delivery under backpressure: a slow client must never slow the
// rig nor grow the gateway's memory without bound, nor see an ever older
// backlog. The adapter asks Decide() before each send with the bytes already
// queued for that client (the gateway also caps the kernel's send buffer):
//   - a frame is sent when at most frame_queue_bytes are queued;
//   - a small message when at most small_queue_bytes are queued;
//   otherwise the message is held as the newest of its channel (and key: one
//   per service on the health channel), replacing an older held one, and sent
//   when the queue drains. A slow client thus sees the latest of everything,
//   never a backlog, and the gateway holds at most one message per channel and key.
#include <cstddef>
#include <string>

namespace semvs::console {

struct DeliveryLimits {
  size_t frame_queue_bytes = 256 * 1024;     // a frame waits while more than this is queued
  size_t small_queue_bytes = 64 * 1024;      // a small message waits while more than this is queued

  bool IsValid(std::string* why) const;
};

enum class Delivery { kSend, kHoldLatest };

Delivery Decide(bool is_frame, size_t queued_bytes, const DeliveryLimits& limits);

}  // namespace semvs::console
