// Fuzz target: arbitrary command sequences (kinds, poses, twists, timeouts —
// NaN and infinities included, as raw doubles from the input) into the
// simulated stage, polled at arbitrary times. Beyond "no crash, no sanitizer
// report", the stage's safety contract is asserted: the pose stays finite and
// inside the travel limits whatever was commanded.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "semvs/common/check.h"
#include "semvs/stage/backend.h"

namespace {

struct Reader {
  const uint8_t* p;
  size_t left;
  bool Take(void* out, size_t n) {
    if (left < n) return false;
    std::memcpy(out, p, n);
    p += n;
    left -= n;
    return true;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace semvs;
  using namespace semvs::stage;
  StageOptions options;
  options.time_mode = TimeMode::kRealTime;
  SimStage stage(options, 0.0);
  Reader in{data, size};
  double now = 0;
  uint8_t kind = 0;
  for (int step = 0; step < 64 && in.Take(&kind, 1); ++step) {
    double v[7] = {0};
    if (!in.Take(v, sizeof v)) break;
    Pose6 pose;
    pose.x_um = v[0];
    pose.y_um = v[1];
    pose.z_um = v[2];
    pose.rx_rad = v[3];
    pose.ry_rad = v[4];
    pose.rz_rad = v[5];
    Twist6 twist;
    twist << v[0], v[1], v[2], v[3], v[4], v[5];
    Command c;
    switch (kind % 5) {
      case 0: c = Command::MoveAbsolute(step + 1, pose); break;
      case 1: c = Command::MoveRelative(step + 1, pose); break;
      case 2: c = Command::Velocity(step + 1, twist, v[6]); break;
      case 3: c = Command::Stop(step + 1); break;
      default: stage.Stop("fuzz", now); break;
    }
    if (kind % 5 != 4) (void)stage.Execute(c, now);
    // Time moves forward by a bounded, input-chosen amount.
    const double dt = std::isfinite(v[6]) ? std::fmod(std::fabs(v[6]), 2.0) : 0.01;
    now += dt;
    const StageReport r = stage.Poll(now);
    const Vector6d q = r.status.pose.AsVector();
    for (int i = 0; i < 6; ++i)
      if (!std::isfinite(q[i])) std::abort();  // the stage never reports a non-finite pose
    for (int i = 0; i < 6; ++i) {
      const Range& t = options.limits.travel[i];
      const double tol = 10 * options.Resolution(i);
      if (q[i] < t.min - tol || q[i] > t.max + tol) std::abort();  // never outside travel, whatever was asked
    }
  }
  return 0;
}
