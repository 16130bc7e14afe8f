#include "aravis_camera.h"

#include <arv.h>

#include <atomic>
#include <chrono>
#include <cstring>

namespace semvs::bridges::camera {
namespace {

// Takes ownership of a GError: its message (or "") and frees it.
std::string Take(GError* e) {
  if (!e) return "";
  std::string m = e->message ? e->message : "unknown error";
  g_error_free(e);
  return m;
}

Status Check(GError* e, const std::string& what) {
  if (!e) return Status::Ok();
  return Failed(what + ": " + Take(e));
}

uint64_t NowEpochNs() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

class AravisCamera : public CameraDevice {
 public:
  AravisCamera(ArvCamera* camera, std::string id, int n_buffers) : camera_(camera), n_buffers_(n_buffers) {
    info_.id = std::move(id);
    GError* e = nullptr;
    const char* v = arv_camera_get_vendor_name(camera_, &e);
    Take(e), e = nullptr;
    const char* m = arv_camera_get_model_name(camera_, &e);
    Take(e), e = nullptr;
    const char* s = arv_camera_get_device_serial_number(camera_, &e);
    Take(e);
    info_.vendor = v ? v : "";
    info_.model = m ? m : "";
    info_.serial = s ? s : "";
    lost_handler_ = g_signal_connect(arv_camera_get_device(camera_), "control-lost", G_CALLBACK(&OnControlLost), &lost_);
  }

  ~AravisCamera() override {
    if (streaming_) StopStreaming();
    DropStream();
    g_signal_handler_disconnect(arv_camera_get_device(camera_), lost_handler_);
    g_object_unref(camera_);
  }

  CameraInfo Info() const override { return info_; }

  Result<CameraLimits> ReadLimits() override {
    CameraLimits l;
    GError* e = nullptr;
    arv_camera_get_exposure_time_bounds(camera_, &l.exposure_us.min, &l.exposure_us.max, &e);
    if (e) return Failed("reading the exposure range: " + Take(e));
    l.has_gain = arv_camera_is_gain_available(camera_, &e);
    Take(e), e = nullptr;
    if (l.has_gain) arv_camera_get_gain_bounds(camera_, &l.gain_db.min, &l.gain_db.max, &e);
    if (e) return Failed("reading the gain range: " + Take(e));
    l.has_frame_rate = arv_camera_is_frame_rate_available(camera_, &e);
    Take(e), e = nullptr;
    if (l.has_frame_rate) arv_camera_get_frame_rate_bounds(camera_, &l.frame_rate_hz.min, &l.frame_rate_hz.max, &e);
    if (e) return Failed("reading the frame rate range: " + Take(e));
    arv_camera_get_sensor_size(camera_, &l.sensor_width, &l.sensor_height, &e);
    if (e) return Failed("reading the sensor size: " + Take(e));
    int wmin = 0, wmax = 0, hmin = 0, hmax = 0;
    arv_camera_get_width_bounds(camera_, &wmin, &wmax, &e);
    if (!e) arv_camera_get_height_bounds(camera_, &hmin, &hmax, &e);
    if (e) return Failed("reading the ROI bounds: " + Take(e));
    // Bounds of the ROI at offset 0 (the camera reports them for the current offset).
    l.width = {static_cast<double>(wmin), static_cast<double>(l.sensor_width)};
    l.height = {static_cast<double>(hmin), static_cast<double>(l.sensor_height)};
    l.width_increment = std::max(1, static_cast<int>(arv_camera_get_width_increment(camera_, &e)));
    Take(e), e = nullptr;
    l.height_increment = std::max(1, static_cast<int>(arv_camera_get_height_increment(camera_, &e)));
    Take(e), e = nullptr;
    guint n = 0;
    const char** formats = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, &e);
    if (e) return Failed("reading the pixel formats: " + Take(e));
    for (guint i = 0; i < n; ++i)
      if (formats[i]) l.pixel_formats.emplace_back(formats[i]);
    g_free(formats);
    return l;
  }

  Status Apply(const CameraSettings& s) override {
    DropStream();  // the payload may change
    GError* e = nullptr;
    arv_camera_set_pixel_format_from_string(camera_, s.pixel_format.c_str(), &e);
    if (Status st = Check(e, "setting PixelFormat " + s.pixel_format); !st.ok()) return st;
    if (!s.roi.Unset()) {
      int sw = 0, sh = 0;
      arv_camera_get_sensor_size(camera_, &sw, &sh, &e);
      if (Status st = Check(e, "reading the sensor size"); !st.ok()) return st;
      const int w = s.roi.width > 0 ? s.roi.width : sw - s.roi.x;
      const int h = s.roi.height > 0 ? s.roi.height : sh - s.roi.y;
      arv_camera_set_region(camera_, s.roi.x, s.roi.y, w, h, &e);
      if (Status st = Check(e, "setting the ROI"); !st.ok()) return st;
    }
    if (s.exposure_us > 0) {
      if (arv_camera_is_exposure_auto_available(camera_, nullptr)) arv_camera_set_exposure_time_auto(camera_, ARV_AUTO_OFF, nullptr);
      arv_camera_set_exposure_time(camera_, s.exposure_us, &e);
      if (Status st = Check(e, "setting ExposureTime"); !st.ok()) return st;
    }
    if (s.gain_db >= 0) {
      if (arv_camera_is_gain_auto_available(camera_, nullptr)) arv_camera_set_gain_auto(camera_, ARV_AUTO_OFF, nullptr);
      arv_camera_set_gain(camera_, s.gain_db, &e);
      if (Status st = Check(e, "setting Gain"); !st.ok()) return st;
    }
    if (s.frame_rate_hz > 0) {
      arv_camera_set_frame_rate(camera_, s.frame_rate_hz, &e);
      if (Status st = Check(e, "setting AcquisitionFrameRate"); !st.ok()) return st;
    }
    return Status::Ok();
  }

  Status SetExposure(double exposure_us) override {
    GError* e = nullptr;
    arv_camera_set_exposure_time(camera_, exposure_us, &e);
    return Check(e, "setting ExposureTime");
  }

  Result<CameraSettings> ReadSettings() override {
    CameraSettings s;
    GError* e = nullptr;
    arv_camera_get_region(camera_, &s.roi.x, &s.roi.y, &s.roi.width, &s.roi.height, &e);
    if (e) return Failed("reading the ROI: " + Take(e));
    s.exposure_us = arv_camera_get_exposure_time(camera_, &e);
    if (e) return Failed("reading ExposureTime: " + Take(e));
    if (arv_camera_is_gain_available(camera_, nullptr)) s.gain_db = arv_camera_get_gain(camera_, &e);
    if (e) return Failed("reading Gain: " + Take(e));
    if (arv_camera_is_frame_rate_available(camera_, nullptr)) s.frame_rate_hz = arv_camera_get_frame_rate(camera_, &e);
    if (e) return Failed("reading AcquisitionFrameRate: " + Take(e));
    const char* pf = arv_camera_get_pixel_format_as_string(camera_, &e);
    if (e) return Failed("reading PixelFormat: " + Take(e));
    s.pixel_format = pf ? pf : "";
    return s;
  }

  Status StartStreaming() override {
    GError* e = nullptr;
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
    if (Status st = Check(e, "setting AcquisitionMode Continuous"); !st.ok()) return st;
    if (Status st = EnsureStream(); !st.ok()) return st;
    Flush();
    arv_camera_start_acquisition(camera_, &e);
    if (Status st = Check(e, "AcquisitionStart"); !st.ok()) return st;
    streaming_ = true;
    return Status::Ok();
  }

  Status StopStreaming() override {
    streaming_ = false;
    GError* e = nullptr;
    arv_camera_stop_acquisition(camera_, &e);
    return Check(e, "AcquisitionStop");
  }

  Status SnapOne(CameraFrame* out, int timeout_ms) override {
    GError* e = nullptr;
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_SINGLE_FRAME, &e);
    if (Status st = Check(e, "setting AcquisitionMode SingleFrame"); !st.ok()) return st;
    if (Status st = EnsureStream(); !st.ok()) return st;
    Flush();  // a frame from before this request is not this grab's
    arv_camera_start_acquisition(camera_, &e);
    if (Status st = Check(e, "AcquisitionStart"); !st.ok()) return st;
    FrameWait w = FrameWait::kTimeout;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      w = WaitFrame(out, 50);
      if (w == FrameWait::kFrame || w == FrameWait::kLost) break;
    }
    arv_camera_stop_acquisition(camera_, &e);
    Take(e);
    if (w == FrameWait::kFrame) return Status::Ok();
    if (w == FrameWait::kLost) return Failed("the camera's control channel was lost");
    return Timeout("no complete frame within " + std::to_string(timeout_ms) + " ms");
  }

  FrameWait WaitFrame(CameraFrame* out, int timeout_ms) override {
    if (lost_.load()) return FrameWait::kLost;
    if (!stream_) return FrameWait::kTimeout;
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream_, static_cast<guint64>(timeout_ms) * 1000);
    if (!b) return lost_.load() ? FrameWait::kLost : FrameWait::kTimeout;
    const FrameWait w = Copy(b, out) ? FrameWait::kFrame : FrameWait::kBroken;
    arv_stream_push_buffer(stream_, b);
    return w;
  }

  StreamCounters Counters() const override {
    StreamCounters c = base_;
    if (stream_) Add(&c);
    return c;
  }

  bool Alive() override {
    if (lost_.load()) return false;
    GError* e = nullptr;
    guint32 v = 0;
    if (arv_camera_is_gv_device(camera_)) {
      arv_device_read_register(arv_camera_get_device(camera_), 0x0 /* GVBS version */, &v, &e);
    } else {
      arv_camera_get_payload(camera_, &e);
    }
    return e == nullptr || (Take(e), false);
  }

 private:
  static void OnControlLost(ArvDevice*, gpointer flag) { static_cast<std::atomic<bool>*>(flag)->store(true); }

  // Copies a complete Mono8/Mono16 buffer; false for an incomplete or foreign one.
  bool Copy(ArvBuffer* b, CameraFrame* out) {
    if (arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS) return false;
    const ArvPixelFormat pf = arv_buffer_get_image_pixel_format(b);
    const int type = pf == ARV_PIXEL_FORMAT_MONO_8 ? CV_8UC1 : pf == ARV_PIXEL_FORMAT_MONO_16 ? CV_16UC1 : -1;
    if (type < 0) return false;
    const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    size_t size = 0;
    const void* data = arv_buffer_get_data(b, &size);
    const size_t need = static_cast<size_t>(w) * h * (type == CV_8UC1 ? 1 : 2);
    if (!data || w <= 0 || h <= 0 || size < need) return false;
    out->image = cv::Mat(h, w, type, const_cast<void*>(data)).clone();
    out->frame_id = arv_buffer_get_frame_id(b);
    out->device_stamp_ns = arv_buffer_get_timestamp(b);
    out->host_stamp_ns = arv_buffer_get_system_timestamp(b);
    if (out->host_stamp_ns == 0) out->host_stamp_ns = NowEpochNs();
    return true;
  }

  Status EnsureStream() {
    if (stream_) return Status::Ok();
    GError* e = nullptr;
    const guint payload = arv_camera_get_payload(camera_, &e);
    if (Status st = Check(e, "reading PayloadSize"); !st.ok()) return st;
    stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &e);
    if (Status st = Check(e, "creating the stream"); !st.ok()) return (stream_ = nullptr, st);
    if (ARV_IS_GV_STREAM(stream_))
      g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, "socket-buffer-size", 0, nullptr);
    for (int i = 0; i < n_buffers_; ++i) arv_stream_push_buffer(stream_, arv_buffer_new_allocate(payload));
    return Status::Ok();
  }

  void Flush() {
    while (ArvBuffer* b = arv_stream_try_pop_buffer(stream_)) arv_stream_push_buffer(stream_, b);
  }

  void Add(StreamCounters* c) const {
    guint64 completed = 0, failures = 0, underruns = 0, resent = 0, missing = 0;
    arv_stream_get_statistics(stream_, &completed, &failures, &underruns);
    if (ARV_IS_GV_STREAM(stream_)) arv_gv_stream_get_statistics(ARV_GV_STREAM(stream_), &resent, &missing);
    c->completed += completed;
    c->failed += failures;
    c->underruns += underruns;
    c->missing_packets += missing;
    c->resent_packets += resent;
  }

  void DropStream() {
    if (!stream_) return;
    Add(&base_);
    g_object_unref(stream_);
    stream_ = nullptr;
  }

  ArvCamera* camera_;
  int n_buffers_;
  CameraInfo info_;
  ArvStream* stream_ = nullptr;
  StreamCounters base_;  // of streams already dropped
  bool streaming_ = false;
  std::atomic<bool> lost_{false};
  gulong lost_handler_ = 0;
};

}  // namespace

Result<std::unique_ptr<CameraDevice>> AravisOpener::Open(const std::string& id) {
  GError* e = nullptr;
  ArvCamera* cam = arv_camera_new(id.empty() ? nullptr : id.c_str(), &e);
  if (!cam || e) {
    const std::string why = Take(e);
    if (cam) g_object_unref(cam);
    return Status(StatusCode::kNotFound, (id.empty() ? std::string("no camera found") : "camera '" + id + "' not found") +
                                             (why.empty() ? "" : ": " + why));
  }
  std::string name = id;
  if (name.empty()) {
    const char* v = arv_camera_get_vendor_name(cam, nullptr);
    const char* s = arv_camera_get_device_serial_number(cam, nullptr);
    name = std::string(v ? v : "") + "-" + (s ? s : "");
  }
  return std::unique_ptr<CameraDevice>(std::make_unique<AravisCamera>(cam, name, n_buffers_));
}

std::vector<std::string> ListAravisCameras() {
  arv_update_device_list();
  std::vector<std::string> ids;
  for (unsigned i = 0; i < arv_get_n_devices(); ++i)
    if (const char* id = arv_get_device_id(i)) ids.emplace_back(id);
  return ids;
}

}  // namespace semvs::bridges::camera
