// Fuzz target: the simulator's scenario loader (LoadScenario, which reads
// the column, the physics, the poses and builds the sample) on arbitrary
// text written to a scenario file. A clear refusal (InputError, a YAML
// error) is the expected answer to bad input; a scenario that loads must
// hold the invariants the simulator relies on: a valid column and physics,
// finite poses, pivot and camera pose, and a sample of finite positive size
// whose surface queries are finite. To keep the exec rate useful the harness
// skips inputs whose sample raster would exceed 512 texels a side (the
// loader allows 6000: its unit tests cover that bound) and `image` samples
// (their files are fuzzed by image_readers).
#include <yaml-cpp/yaml.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "semvs/common/check.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace {
using namespace semvs;

void Require(bool ok) {
  if (!ok) std::abort();
}

double Number(const YAML::Node& n, const char* key, double fallback) {
  try {
    return n[key] ? n[key].as<double>() : fallback;
  } catch (const YAML::Exception&) {
    return fallback;  // the loader refuses it
  }
}

// The harness's cost bound (not the loader's): false skips the input.
bool Affordable(const YAML::Node& root) {
  if (!root.IsMap() || !root["sample"] || !root["sample"].IsMap()) return true;
  const YAML::Node s = root["sample"];
  std::string kind;
  try {
    kind = s["kind"] ? s["kind"].as<std::string>() : "";
  } catch (const YAML::Exception&) {
    return true;
  }
  if (kind == "image") return false;
  const double size = Number(s, "size_um", kind == "membrane" ? 600 : 1000);
  const double texel = Number(s, "texel_um", 0.25);
  return !(std::isfinite(size / texel) && std::fabs(size / texel) > 512);
}

std::string ScratchFile() {
  static const std::string path = [] {
    const auto dir = std::filesystem::temp_directory_path() / ("semvs-fuzz-scenario-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    return (dir / "fuzz.yaml").string();
  }();
  return path;
}

void CheckLoaded(const sim::Scenario& sc) {
  std::string why;
  Require(sc.column.IsValid(&why));
  Require(sc.physics.IsValid(&why));
  Require(sc.goal_pose.AllFinite() && sc.start_offset.AllFinite());
  Require(sc.pivot_um.allFinite() && sc.camera_T_stage.matrix().allFinite());
  Require(sc.sample != nullptr);
  const double sx = sc.sample->size_x_um(), sy = sc.sample->size_y_um();
  Require(std::isfinite(sx) && sx > 0 && std::isfinite(sy) && sy > 0);
  for (double fx : {-0.25, 0.0, 0.4}) {  // (points within a float's range)
    const auto p = sc.sample->SurfaceAt(float(fx * std::min(sx, 1e6)), float(fx * std::min(sy, 1e6)));
    Require(std::isfinite(p.height_um) && std::isfinite(p.dhdx) && std::isfinite(p.dhdy));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 14) return -1;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    if (!Affordable(YAML::Load(text))) return -1;
  } catch (const YAML::Exception&) {
    return 0;  // not YAML: the loader refuses it (LoadYamlFile, below, would say so)
  }
  std::ofstream(ScratchFile(), std::ios::trunc) << text;
  try {
    CheckLoaded(sim::LoadScenario(ScratchFile()));
  } catch (const InputError&) {
  }
  return 0;
}
