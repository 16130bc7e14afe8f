#include "semvs/bridges/camera/worker.h"

#include <chrono>

namespace semvs::bridges::camera {
namespace {

using SteadyClock = std::chrono::steady_clock;

StreamCounters Sum(const StreamCounters& a, const StreamCounters& b) {
  return {a.completed + b.completed, a.failed + b.failed, a.underruns + b.underruns,
          a.missing_packets + b.missing_packets, a.resent_packets + b.resent_packets};
}

}  // namespace

Status PrepareCamera(CameraDevice& device, const CameraSettings& wanted, CameraLimits* limits,
                     CameraSettings* actual) {
  Result<CameraLimits> l = device.ReadLimits();
  if (!l.ok()) return l.status();
  if (Status s = CheckSettings(wanted, *l); !s.ok()) return s;
  if (Status s = device.Apply(wanted); !s.ok()) return s;
  Result<CameraSettings> a = device.ReadSettings();
  if (!a.ok()) return a.status();
  *limits = *l;
  *actual = *a;
  return Status::Ok();
}

CameraWorker::CameraWorker(BridgeOptions options, CameraOpener& opener, std::unique_ptr<CameraDevice> device,
                           const CameraLimits& limits, const CameraSettings& actual, WorkerEvents events)
    : options_(std::move(options)), opener_(opener), events_(std::move(events)), device_(std::move(device)) {
  status_.connected = device_ != nullptr;
  if (device_) status_.info = device_->Info();
  status_.limits = limits;
  status_.settings = actual;
  want_streaming_ = options_.streaming;
  status_.streaming = want_streaming_;
  thread_ = std::thread([this] { Run(); });
}

CameraWorker::~CameraWorker() {
  stop_ = true;
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Status CameraWorker::Grab(uint64_t request_id, uint32_t count) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!status_.connected) return Failed("camera not connected: " + status_.message);
  grabs_.push_back({request_id, count});
  cv_.notify_all();
  return Status::Ok();
}

void CameraWorker::SetStreaming(bool on) {
  std::lock_guard<std::mutex> lock(mu_);
  want_streaming_ = on;
  status_.streaming = on;
  cv_.notify_all();
}

Status CameraWorker::SetExposure(double exposure_us, std::function<void(const Status&)> done) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!status_.connected) return Failed("camera not connected: " + status_.message);
  if (!(exposure_us > 0)) return InvalidInput("exposure must be > 0 us");
  CameraSettings only_exposure;  // checked alone: nothing else changes
  only_exposure.exposure_us = exposure_us;
  only_exposure.pixel_format = status_.settings.pixel_format;
  CameraLimits limits = status_.limits;
  limits.pixel_formats = {only_exposure.pixel_format};
  limits.width = {0, 1e9};
  limits.height = {0, 1e9};
  if (Status s = CheckSettings(only_exposure, limits); !s.ok()) return s;  // names the camera's range
  exposures_.emplace_back(exposure_us, std::move(done));
  cv_.notify_all();
  return Status::Ok();
}

WorkerStatus CameraWorker::status() const {
  std::lock_guard<std::mutex> lock(mu_);
  return status_;
}

void CameraWorker::Run() {
  while (!stop_) {
    if (!device_ && !Connect()) {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::duration<double>(options_.reconnect_period_s), [this] { return stop_.load(); });
      continue;
    }
    Serve();
  }
  if (device_ && device_streaming_) device_->StopStreaming();
  device_.reset();
}

bool CameraWorker::Connect() {
  Result<std::unique_ptr<CameraDevice>> d = opener_.Open(options_.camera_id);
  if (!d.ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    status_.message = d.status().message();
    return false;
  }
  CameraLimits limits;
  CameraSettings actual;
  if (Status s = PrepareCamera(**d, options_.settings, &limits, &actual); !s.ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    status_.message = "camera back but refused the settings: " + s.message();
    return false;
  }
  device_ = std::move(d).value();
  ids_.Reset();
  stamps_.Reset();
  {
    std::lock_guard<std::mutex> lock(mu_);
    status_.connected = true;
    status_.message.clear();
    status_.info = device_->Info();
    status_.limits = limits;
    status_.settings = actual;
    ++status_.reconnects;
  }
  Publish();
  return true;
}

void CameraWorker::Serve() {
  ApplyQueued();
  bool streaming;
  {
    std::lock_guard<std::mutex> lock(mu_);
    streaming = want_streaming_;
  }
  if (streaming) ServeStreaming();
  else ServeStep();
}

void CameraWorker::ApplyQueued() {
  std::deque<std::pair<double, std::function<void(const Status&)>>> queued;
  {
    std::lock_guard<std::mutex> lock(mu_);
    queued.swap(exposures_);
  }
  for (auto& [us, done] : queued) {
    Status s = device_->SetExposure(us);
    Result<CameraSettings> now = device_->ReadSettings();
    if (s.ok() && now.ok()) {
      options_.settings.exposure_us = us;  // re-applied after a reconnect
      std::lock_guard<std::mutex> lock(mu_);
      status_.settings = *now;
    }
    if (done) done(s.ok() ? now.status() : s);
  }
  if (!queued.empty()) Publish();
}

bool CameraWorker::ServeStreaming() {
  if (!device_streaming_) {
    if (Status s = device_->StartStreaming(); !s.ok()) return Lose("could not start streaming: " + s.message()), false;
    device_streaming_ = true;
    ids_.Reset();
  }
  const auto deadline = SteadyClock::now() + std::chrono::milliseconds(options_.frame_timeout_ms);
  while (!stop_) {
    CameraFrame f;
    switch (device_->WaitFrame(&f, 100)) {
      case FrameWait::kFrame:
        ids_.Next(f.frame_id);
        Deliver(std::move(f));
        return true;
      case FrameWait::kBroken:
        Publish();
        return true;
      case FrameWait::kLost:
        return Lose("the camera's control channel was lost"), false;
      case FrameWait::kTimeout:
        break;
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!want_streaming_ || !exposures_.empty()) return true;
    }
    if (SteadyClock::now() >= deadline) {
      if (!device_->Alive())
        return Lose("no frame for " + std::to_string(options_.frame_timeout_ms) + " ms and the camera does not answer"),
               false;
      return true;  // alive but slow (a long exposure, a trigger): keep waiting
    }
  }
  return true;
}

bool CameraWorker::ServeStep() {
  if (device_streaming_) {
    device_->StopStreaming();
    device_streaming_ = false;
  }
  bool have_grab;
  {
    std::unique_lock<std::mutex> lock(mu_);
    have_grab = !grabs_.empty();
    if (!have_grab) {
      const bool woken = cv_.wait_for(lock, std::chrono::milliseconds(500), [this] {
        return stop_ || !grabs_.empty() || want_streaming_ || !exposures_.empty();
      });
      if (woken) return true;
    }
  }
  if (!have_grab) {  // idle: is the camera still there?
    if (!device_->Alive()) return Lose("the camera does not answer its control channel"), false;
    return true;
  }
  CameraFrame f;
  if (Status s = device_->SnapOne(&f, options_.frame_timeout_ms); !s.ok()) {
    if (!device_->Alive()) return Lose("grab failed (" + s.message() + ") and the camera does not answer"), false;
    uint64_t id;
    {
      std::lock_guard<std::mutex> lock(mu_);
      id = grabs_.front().request_id;
      grabs_.pop_front();
    }
    if (events_.on_grab_done) events_.on_grab_done(id, Failed("grab failed: " + s.message()));
    return true;
  }
  Deliver(std::move(f));
  return true;
}

void CameraWorker::Deliver(CameraFrame f) {
  BridgeFrame out;
  out.stamp_s = stamps_.ToEpochS(f.device_stamp_ns, f.host_stamp_ns);
  out.raw = std::move(f);
  std::optional<uint64_t> finished;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!grabs_.empty()) {
      out.request_id = grabs_.front().request_id;
      if (--grabs_.front().remaining == 0) {
        finished = out.request_id;
        grabs_.pop_front();
      }
    }
    out.seq = ++status_.delivered;
  }
  if (events_.on_frame) events_.on_frame(out);
  if (finished && events_.on_grab_done) events_.on_grab_done(*finished, Status::Ok());
  if (out.seq % 30 == 0) Publish();
}

void CameraWorker::FailGrabs(const std::string& why) {
  std::deque<Grabbing> failed;
  {
    std::lock_guard<std::mutex> lock(mu_);
    failed.swap(grabs_);
  }
  for (const auto& g : failed)
    if (events_.on_grab_done) events_.on_grab_done(g.request_id, Failed(why));
}

void CameraWorker::Lose(const std::string& why) {
  if (device_) base_counters_ = Sum(base_counters_, device_->Counters());
  device_.reset();
  device_streaming_ = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    status_.connected = false;
    status_.message = "camera lost: " + why;
    status_.counters = base_counters_;
  }
  FailGrabs("camera lost: " + why + "; reconnecting every " + std::to_string(options_.reconnect_period_s) + " s");
  Publish();
}

void CameraWorker::Publish() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (device_) status_.counters = Sum(base_counters_, device_->Counters());
    status_.lost_frames = ids_.lost() + status_.counters.failed + status_.counters.underruns;
  }
  if (events_.on_state) events_.on_state();
}

}  // namespace semvs::bridges::camera
