#pragma once
// GenICam / GigE Vision (and USB3 Vision) cameras through Aravis 0.8: the
// CameraDevice of the camera bridge. Links Aravis, never Fast DDS.
#include <memory>
#include <string>

#include "semvs/bridges/camera/camera.h"

namespace semvs::bridges::camera {

// Opens cameras with arv_camera_new: `id` is what Aravis accepts (a device id
// "Vendor-Serial", a serial, a MAC, or an IPv4 address, which needs no
// discovery); "" opens the first camera discovery finds.
class AravisOpener : public CameraOpener {
 public:
  // Stream buffers allocated per acquisition (more: more slack under load).
  explicit AravisOpener(int n_buffers = 16) : n_buffers_(n_buffers) {}
  Result<std::unique_ptr<CameraDevice>> Open(const std::string& id) override;

 private:
  int n_buffers_;
};

// Device ids of the cameras discovery finds now (arv_update_device_list).
std::vector<std::string> ListAravisCameras();

}  // namespace semvs::bridges::camera
