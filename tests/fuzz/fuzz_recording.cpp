// Fuzz target: the recording reader of `semvs-imaging --backend files`
// (Recording::Load): the sidecar (frames.csv or frames.yaml) is the fuzzed
// text, over a directory of small real images (8- and 16-bit, two sizes)
// that the harness writes once. The first byte picks CSV or YAML and the
// serving order. A recording that loads must hold what the imaging service
// publishes from it: one size and depth of mono8/mono16 images, finite
// positive working distances and magnifications, finite poses and pixel
// size, and Pick() indices inside the recording. File names stay inside the
// recording directory (the harness skips inputs containing '/').
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "semvs/imaging/recording.h"

namespace {
using namespace semvs;
namespace fs = std::filesystem;

void Require(bool ok) {
  if (!ok) std::abort();
}

const std::string& Dir() {
  static const std::string dir = [] {
    const fs::path d = fs::temp_directory_path() / ("semvs-fuzz-recording-" + std::to_string(getpid()));
    fs::create_directories(d);
    cv::Mat a(6, 8, CV_8UC1), c(6, 8, CV_16UC1), d4(4, 4, CV_8UC1);
    cv::randu(a, 0, 255);
    cv::randu(c, 0, 65535);
    cv::randu(d4, 0, 255);
    cv::imwrite((d / "a.pgm").string(), a);
    cv::imwrite((d / "b.png").string(), 255 - a);
    cv::imwrite((d / "c.pgm").string(), c);
    cv::imwrite((d / "d.pgm").string(), d4);
    return d.string();
  }();
  return dir;
}

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0; }

void CheckLoaded(imaging::Recording& r) {
  Require(r.size() >= 1);
  const cv::Mat& first = r.at(0).image;
  for (size_t i = 0; i < r.size(); ++i) {
    const imaging::RecordedFrame& f = r.at(i);
    Require(f.image.type() == CV_8UC1 || f.image.type() == CV_16UC1);
    Require(f.image.size() == first.size() && f.image.type() == first.type());
    if (f.wd_mm) Require(PositiveFinite(*f.wd_mm));
    if (f.magnification) Require(PositiveFinite(*f.magnification));
    if (f.pose) Require(f.pose->AllFinite());
    const Frame fr = r.ToFrame(i);
    Require(PositiveFinite(fr.pixel_size_um) && PositiveFinite(fr.magnification) &&
            PositiveFinite(fr.working_distance_mm));
  }
  for (int k = 0; k < 3; ++k) {
    const Result<size_t> p = r.Pick(Pose6{}, 10.0 + k);
    if (p.ok()) Require(*p < r.size());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 14) return -1;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (text.find('/') != std::string::npos) return -1;
  const bool yaml = data[0] & 1;
  const char* orders[] = {"sequence", "nearest_pose", "nearest_wd", "sequence"};
  const std::string dir = Dir();
  fs::remove(fs::path(dir) / "frames.csv");
  fs::remove(fs::path(dir) / "frames.yaml");
  std::ofstream(fs::path(dir) / (yaml ? "frames.yaml" : "frames.csv"), std::ios::trunc) << text;
  imaging::RecordingOptions o;
  o.dir = dir;
  o.order = orders[(data[0] >> 1) & 3];
  o.loop = data[0] & 8;
  Result<imaging::Recording> r = imaging::Recording::Load(o);
  if (!r.ok()) return 0;
  imaging::Recording loaded = std::move(r).value();
  CheckLoaded(loaded);
  return 0;
}
