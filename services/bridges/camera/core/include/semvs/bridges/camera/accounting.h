#pragma once
// Frame accounting of a camera stream: lost frames from gaps in the camera's
// block ids, and frame stamps on the host's clock from the camera's own.
#include <cstdint>
#include <optional>

namespace semvs::bridges::camera {

// Counts frames missing between consecutive block ids of one stream.
// GigE Vision 1.x block ids are 16 bit and skip 0 when they wrap
// (65535 → 1); ids above 65535 (extended ids) are compared as 64 bit.
class FrameIdTracker {
 public:
  // Returns how many frames were lost before `frame_id` (0 when in order).
  uint64_t Next(uint64_t frame_id);
  void Reset() { last_.reset(); }  // a new acquisition: ids may restart
  uint64_t lost() const { return lost_; }

 private:
  std::optional<uint64_t> last_;
  uint64_t lost_ = 0;
};

// Maps the camera's timestamps (ns on its own clock, any epoch) to seconds
// since the Unix epoch: the offset is taken from the first frame's host
// arrival time and kept, so intervals between frames are the camera's.
// When the mapped stamp drifts more than `resync_s` from the arrival time
// (camera reset, clock jump) the offset is taken again.
class StampMapper {
 public:
  explicit StampMapper(double resync_s = 1.0) : resync_s_(resync_s) {}
  double ToEpochS(uint64_t device_ns, uint64_t host_ns);
  void Reset() { offset_ns_.reset(); }
  uint64_t resyncs() const { return resyncs_; }

 private:
  double resync_s_;
  std::optional<int64_t> offset_ns_;  // host - device
  uint64_t resyncs_ = 0;
};

}  // namespace semvs::bridges::camera
