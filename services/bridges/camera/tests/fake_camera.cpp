#include "fake_camera.h"

#include <fstream>
#include <sstream>
#include <thread>

namespace semvs::testing {

bool GvcpPortBound() {
  std::ifstream udp("/proc/net/udp");
  std::string line;
  std::getline(udp, line);  // header
  while (std::getline(udp, line)) {
    std::istringstream in(line);
    std::string slot, local;
    in >> slot >> local;  // "0100007F:0F74" or "FFFFFFFF:0F74" (3956 = 0x0F74)
    if (local.size() > 5 && local.substr(local.size() - 5) == ":0F74") return true;
  }
  return false;
}

bool WaitGvcpPort(bool bound, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (GvcpPortBound() != bound) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling interval of the condition
  }
  return true;
}

Process& StartFakeCamera(ServiceTest& t, const std::string& serial, std::chrono::milliseconds timeout) {
  Process& p = t.StartExecutable("fake-camera", kFakeCameraBinary, {"-i", kFakeCameraAddress, "-s", serial});
  WaitGvcpPort(true, timeout);
  return p;
}

}  // namespace semvs::testing
