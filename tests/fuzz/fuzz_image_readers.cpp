// Fuzz target: the readers of image files from disk. The first byte picks
// the reader and the file's extension, the rest is the file's bytes:
//   0 the recording reader's decoder (Recording::Load of a directory holding
//     that one image): mono8 / mono16 of the file's size, or a refusal;
//   1 the servo's height map (LoadServiceOptions with `height_map`): a
//     one-channel float image of finite depths > 0, or an InputError;
//   2 the simulator's image sample (MakeFromImageFiles, albedo and height
//     from the file): a sample of finite positive size and finite surface.
// OpenCV's decoders run uninstrumented (a crash in them still fails).
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "semvs/common/check.h"
#include "semvs/imaging/recording.h"
#include "semvs/imaging/samples.h"
#include "servo_options.h"

namespace {
using namespace semvs;
namespace fs = std::filesystem;

void Require(bool ok) {
  if (!ok) std::abort();
}

const fs::path& Dir() {
  static const fs::path d = [] {
    const fs::path p = fs::temp_directory_path() / ("semvs-fuzz-images-" + std::to_string(getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

void ReadRecording(const fs::path& file) {
  imaging::RecordingOptions o;
  o.dir = Dir().string();
  Result<imaging::Recording> r = imaging::Recording::Load(o);
  if (!r.ok()) return;
  Require(r->size() == 1);
  const cv::Mat& m = r->at(0).image;
  Require((m.type() == CV_8UC1 || m.type() == CV_16UC1) && !m.empty());
  Require(r->at(0).file == file.string());
}

void ReadHeightMap(const fs::path& file) {
  YAML::Node config;
  config["height_map"] = file.string();
  try {
    const servo::ServiceOptions o = servo::LoadServiceOptions(config);
    Require(o.height_map_um.type() == CV_32FC1 && !o.height_map_um.empty());
    for (int r = 0; r < o.height_map_um.rows; ++r)
      for (int c = 0; c < o.height_map_um.cols; ++c) {
        const float z = o.height_map_um.at<float>(r, c);
        Require(std::isfinite(z) && z > 0);
      }
  } catch (const InputError&) {
  }
}

void ReadImageSample(const fs::path& file) {
  sim::ImageSampleOptions o;
  o.albedo_path = file.string();
  o.width_um = 100;
  o.height_range_um = 2;
  try {
    const auto s = sim::MakeFromImageFiles(o);
    Require(s != nullptr && std::isfinite(s->size_y_um()) && s->size_y_um() > 0);
    const auto p = s->SurfaceAt(10.f, -5.f);
    Require(std::isfinite(p.height_um) && std::isfinite(p.dhdx) && std::isfinite(p.dhdy));
  } catch (const InputError&) {
  }
}

const char* const kExts[] = {".pgm", ".png", ".tif", ".bmp"};

// The first input byte for `reader` and extension index `ext`.
uint8_t Selector(int reader, int ext) {
  for (int b = 0; b < 256; ++b)
    if (b % 3 == reader && (b >> 2) % 4 == ext) return uint8_t(b);
  std::abort();
}

}  // namespace

// `SEMVS_FUZZ_WRITE_SEEDS=DIR`: writes small valid images for each reader and exits.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("SEMVS_FUZZ_WRITE_SEEDS");
  if (!dir) return 0;
  cv::Mat grey(6, 8, CV_8UC1), deep(5, 7, CV_16UC1), depth(5, 6, CV_32FC1), colour(4, 4, CV_8UC3);
  cv::randu(grey, 0, 255);
  cv::randu(deep, 0, 65535);
  cv::randu(depth, 9000.f, 10000.f);
  cv::randu(colour, 0, 255);
  const struct {
    const char* name;
    int reader, ext;
    const cv::Mat* image;
  } seeds[] = {{"recording-mono8", 0, 0, &grey},      {"recording-mono16", 0, 1, &deep},
               {"recording-colour", 0, 3, &colour},   {"height-map-float", 1, 2, &depth},
               {"height-map-mono8", 1, 0, &grey},     {"sample-mono16", 2, 1, &deep},
               {"sample-mono8", 2, 0, &grey},         {"sample-tiff", 2, 2, &deep}};
  for (const auto& seed : seeds) {
    std::vector<uint8_t> bytes;
    if (!cv::imencode(kExts[seed.ext], *seed.image, bytes)) std::abort();
    std::ofstream out(std::string(dir) + "/" + seed.name + ".bin", std::ios::binary);
    out.put(char(Selector(seed.reader, seed.ext)));
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  std::exit(0);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 16) return -1;
  for (const auto& e : fs::directory_iterator(Dir())) fs::remove(e.path());
  const fs::path file = Dir() / (std::string("image") + kExts[(data[0] >> 2) % 4]);
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
  switch (data[0] % 3) {
    case 0: ReadRecording(file); break;
    case 1: ReadHeightMap(file); break;
    default: ReadImageSample(file); break;
  }
  return 0;
}
