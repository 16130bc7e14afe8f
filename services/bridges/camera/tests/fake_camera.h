#pragma once
// Aravis's GigE Vision camera simulator (arv-fake-gv-camera-0.8, Debian
// aravis-tools) as a test peer: a real GVCP/GVSP device on 127.0.0.1 of the
// test's private network namespace.
#include <chrono>
#include <string>

#include "semvs/testing/harness.h"

namespace semvs::testing {

inline constexpr char kFakeCameraBinary[] = "/usr/bin/arv-fake-gv-camera-0.8";
inline constexpr char kFakeCameraAddress[] = "127.0.0.1";

// Starts the fake camera (serial `serial`) as process "fake-camera" of `t`
// and waits until its control port (UDP 3956) is bound. Returns the process.
Process& StartFakeCamera(ServiceTest& t, const std::string& serial, std::chrono::milliseconds timeout = 10s);
// Whether some process of this network namespace has UDP port 3956 bound
// (/proc/net/udp), i.e. a GigE Vision device is listening.
bool GvcpPortBound();
// Waits (polling /proc/net/udp) until the port is bound (`bound`) or free.
bool WaitGvcpPort(bool bound, std::chrono::milliseconds timeout);

}  // namespace semvs::testing
