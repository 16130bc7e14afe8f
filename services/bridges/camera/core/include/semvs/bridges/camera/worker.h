#pragma once
// The camera bridge's acquisition worker: one thread that owns the camera.
// It serves grabs (step mode: one single-frame exposure per requested frame;
// streaming: the next frames of the stream carry the grab's id), streams,
// applies exposure changes, counts lost frames and packets, notices a camera
// that stopped answering (control read fails, no frame in frame_timeout_ms,
// Aravis's control-lost) and reopens it every reconnect_period_s.
//
// Requests are thread-safe and queued; results come back through the Events
// callbacks, called on the worker thread (the DDS adapter posts them to its
// dispatcher). DDS-free.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "semvs/bridges/camera/accounting.h"
#include "semvs/bridges/camera/camera.h"
#include "semvs/bridges/camera/options.h"

namespace semvs::bridges::camera {

// A frame ready for the wire.
struct BridgeFrame {
  CameraFrame raw;
  uint64_t request_id = 0;  // 0: streamed
  double stamp_s = 0;       // camera stamp on the epoch (StampMapper)
  uint64_t seq = 0;         // frames delivered by the bridge, from 1
};

struct WorkerStatus {
  bool connected = false;
  std::string message;      // why not connected (the last error), or ""
  CameraInfo info;
  CameraLimits limits;
  CameraSettings settings;  // as read back from the camera
  bool streaming = false;
  StreamCounters counters;  // cumulative over reconnects
  uint64_t lost_frames = 0; // id gaps + failed + underruns
  uint64_t delivered = 0;
  uint64_t reconnects = 0;
};

struct WorkerEvents {
  std::function<void(const BridgeFrame&)> on_frame;
  // A grab finished: all frames delivered (ok) or failed (the reason).
  std::function<void(uint64_t request_id, const Status&)> on_grab_done;
  // Connection or settings changed (status() has the new state).
  std::function<void()> on_state;
};

// Reads the camera's limits, refuses settings outside them (InvalidInput
// naming the range), applies them and reads back what the camera took.
Status PrepareCamera(CameraDevice& device, const CameraSettings& wanted, CameraLimits* limits,
                     CameraSettings* actual);

class CameraWorker {
 public:
  // `device` was opened and prepared (PrepareCamera) by the caller with
  // options.settings; the worker owns it from now on.
  CameraWorker(BridgeOptions options, CameraOpener& opener, std::unique_ptr<CameraDevice> device,
               const CameraLimits& limits, const CameraSettings& actual, WorkerEvents events);
  ~CameraWorker();  // stops streaming, closes the camera, joins
  CameraWorker(const CameraWorker&) = delete;
  CameraWorker& operator=(const CameraWorker&) = delete;

  // Queues a grab of `count` frames; kFailed (with the reason) when the
  // camera is not connected. on_grab_done reports the end.
  Status Grab(uint64_t request_id, uint32_t count);
  void SetStreaming(bool on);
  // Checks against the camera's exposure range (InvalidInput naming it),
  // then applies on the worker; `done` gets the outcome (worker thread).
  Status SetExposure(double exposure_us, std::function<void(const Status&)> done);
  WorkerStatus status() const;

 private:
  struct Grabbing {
    uint64_t request_id;
    uint32_t remaining;
  };
  void Run();
  bool Connect();
  void Serve();
  bool ServeStreaming();
  bool ServeStep();
  void Lose(const std::string& why);
  void Deliver(CameraFrame f);
  void ApplyQueued();
  void FailGrabs(const std::string& why);
  void Publish();  // copies counters into the status, calls on_state

  BridgeOptions options_;
  CameraOpener& opener_;
  WorkerEvents events_;
  std::unique_ptr<CameraDevice> device_;  // worker thread only
  FrameIdTracker ids_;
  StampMapper stamps_;
  bool device_streaming_ = false;         // worker thread only
  StreamCounters base_counters_;          // of previous connections

  mutable std::mutex mu_;
  std::condition_variable cv_;
  WorkerStatus status_;
  std::deque<Grabbing> grabs_;
  bool want_streaming_ = false;
  std::deque<std::pair<double, std::function<void(const Status&)>>> exposures_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace semvs::bridges::camera
