// `semvs focus-curve`: sharpness functions, G, σ and the true defocus along a
// depth sweep of the simulated sample, or on a real image stack.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "semvs/common/image_file.h"
#include "semvs/imaging/sim.h"
#include "tools/focus_sweep.h"

namespace semvs::dfd {
namespace {

void PrintTable(const nlohmann::json& out) {
  if (out.contains("depth_of_field_um") && !out["depth_of_field_um"].is_null()) {
    std::printf("depth of field %.1f um\n", out["depth_of_field_um"].get<double>());
  }
  std::printf("%10s %10s %14s %10s %9s  %s\n", "z_um", "defocus", "G/px", "sigma", "noise", "status");
  for (const auto& s : out["steps"]) {
    auto num = [&](const char* k) { return s.contains(k) && s[k].is_number() ? s[k].get<double>() : NAN; };
    std::printf("%10.2f %10.2f %14.4f %10.3f %9.3f  %s\n", num("z_um"), num("defocus_um"),
                num("G_per_pixel"), num("sigma"), num("noise_level"),
                s.value("status", std::string("")).c_str());
  }
}

std::vector<double> ReadZList(const std::string& path) {
  std::ifstream in(path);
  SEMVS_THROW_UNLESS(in.good(), "cannot read z list '" << path << "'");
  std::vector<double> z;
  std::string line;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    try {
      z.push_back(std::stod(line.substr(first)));
    } catch (const std::exception&) {
      SEMVS_THROW_UNLESS(false, "z list '" << path << "': not a number: '" << line << "'");
    }
  }
  return z;
}

// The command line of `semvs focus-curve`.
struct FocusCurveArgs {
  std::string scenario_name, images_dir, z_list, prefilter = "none";
  double z_from = -150, z_to = 150, step = 10, wd_mm = 0;
  uint64_t seed = 1;
  bool json = false, noise_free = false;
};

void AddFocusCurveOptions(CLI::App& app, FocusCurveArgs* a) {
  app.add_option("--scenario", a->scenario_name, "simulated scenario (deploy/scenarios) or .yaml path");
  app.add_option("--z-from-um", a->z_from, "first stage z offset from the goal (um)");
  app.add_option("--z-to-um", a->z_to, "last stage z offset from the goal (um)");
  app.add_option("--step-um", a->step, "z step (um, > 0)");
  app.add_option("--wd-mm", a->wd_mm, "working distance (mm; default: the scenario's)");
  app.add_option("--seed", a->seed, "noise seed of the first frame");
  app.add_flag("--noise-free", a->noise_free, "render without noise");
  app.add_option("--images", a->images_dir, "folder of a real image stack (sorted by file name)");
  app.add_option("--z-list", a->z_list, "text file: one z (um) per image, same order");
  app.add_option("--prefilter", a->prefilter, "none | median3 | gaussian | nlm");
  app.add_flag("--json", a->json, "print JSON");
}

// The simulated sweep: the in-focus reference, then one analysed frame per z step.
void SimulatedCurve(const FocusCurveArgs& a, const tools::SweepOptions& so, nlohmann::json* out) {
  SEMVS_THROW_UNLESS(a.step > 0 && std::isfinite(a.step), "--step-um must be > 0");
  SEMVS_THROW_UNLESS(a.z_to >= a.z_from, "--z-to-um must be >= --z-from-um");
  SEMVS_THROW_UNLESS((a.z_to - a.z_from) / a.step <= 5000, "too many steps (> 5000)");
  const sim::Scenario sc = sim::LoadScenario(a.scenario_name);
  sim::ColumnState col = sc.column;
  if (a.wd_mm != 0) col.working_distance_mm = a.wd_mm;
  std::string why;
  SEMVS_THROW_UNLESS(col.IsValid(&why), "column: " << why);
  const sim::Microscope scope(sc);
  // Stage +z brings the sample towards the column (sim.h): the surface on
  // the axis is in focus at z_ref = goal.z + (depth at goal − W).
  const double depth_goal_um = scope.InFocusWorkingDistanceMm(sc.goal_pose) * 1000.0;
  const double w_um = col.working_distance_mm * 1000.0;
  Pose6 ref_pose = sc.goal_pose;
  ref_pose.z_um += depth_goal_um - w_um;
  const cv::Mat ref_img = a.noise_free ? scope.RenderNoiseFree(ref_pose, col).frame.image
                                       : scope.Render(ref_pose, col, a.seed + 100000).frame.image;
  auto ref = FourierReference::Create(ref_img, {}, so.fourier);
  (*out)["scenario"] = sc.name;
  (*out)["working_distance_mm"] = col.working_distance_mm;
  (*out)["depth_of_field_um"] = scope.DepthOfFieldUm(col);
  (*out)["pixel_size_um"] = col.PixelSizeUm();
  (*out)["reference_z_um"] = ref_pose.z_um;
  if (!ref.ok()) (*out)["reference_status"] = ref.status().ToString();
  const int n = static_cast<int>(std::floor((a.z_to - a.z_from) / a.step + 1e-9)) + 1;
  for (int i = 0; i < n; ++i) {
    Pose6 pose = sc.goal_pose;
    pose.z_um += a.z_from + i * a.step;
    const sim::SimImage img = a.noise_free ? scope.RenderNoiseFree(pose, col) : scope.Render(pose, col, a.seed + i);
    nlohmann::json s = tools::AnalyseFrame(img.frame.image, ref.ok() ? &*ref : nullptr, so);
    s["z_um"] = pose.z_um;
    s["defocus_um"] = scope.InFocusWorkingDistanceMm(pose) * 1000.0 - w_um;
    s["sigma_true_px"] = scope.scenario().physics.aperture_radius_um / w_um * 0.5 *
                         std::abs(s["defocus_um"].get<double>()) * col.PixelsPerUm();
    (*out)["steps"].push_back(std::move(s));
  }
}

// The image files of a stack folder, sorted by name.
std::vector<std::string> StackFiles(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".jpg" || ext == ".bmp" || ext == ".pgm")
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// A real stack: the sharpest image (largest G) is the reference and the
// defocus is relative to its z (no truth).
void StackCurve(const FocusCurveArgs& a, const tools::SweepOptions& so, nlohmann::json* out) {
  SEMVS_THROW_UNLESS(!a.z_list.empty(), "--images needs --z-list");
  const std::vector<std::string> files = StackFiles(a.images_dir);
  const std::vector<double> z = ReadZList(a.z_list);
  SEMVS_THROW_UNLESS(!files.empty(), "no images in '" << a.images_dir << "'");
  SEMVS_THROW_UNLESS(files.size() == z.size(), files.size() << " images but " << z.size() << " z values");
  std::vector<cv::Mat> imgs;
  size_t best = 0;
  double best_g = -1;
  for (size_t i = 0; i < files.size(); ++i) {
    Result<cv::Mat> read = ReadImageFile(files[i], cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH);
    SEMVS_THROW_UNLESS(read.ok(), "cannot read image: " << read.status().message());
    cv::Mat m = std::move(*read);
    GradientOptions go = so.gradient;
    go.refuse_textureless = false;
    auto g = ComputeGradientFeature(m, {}, go);
    SEMVS_THROW_UNLESS(g.ok(), files[i] << ": " << g.status().message());
    if (g->g > best_g) best_g = g->g, best = i;
    imgs.push_back(std::move(m));
  }
  auto ref = FourierReference::Create(imgs[best], {}, so.fourier);
  (*out)["images"] = a.images_dir;
  (*out)["depth_of_field_um"] = nullptr;
  (*out)["reference_z_um"] = z[best];
  if (!ref.ok()) (*out)["reference_status"] = ref.status().ToString();
  for (size_t i = 0; i < imgs.size(); ++i) {
    nlohmann::json s = tools::AnalyseFrame(imgs[i], ref.ok() ? &*ref : nullptr, so);
    s["file"] = files[i];
    s["z_um"] = z[i];
    s["defocus_um"] = z[i] - z[best];
    (*out)["steps"].push_back(std::move(s));
  }
}

int RunFocusCurve(int argc, char** argv) {
  CLI::App app{"Focus curve: every sharpness function, G, sigma and the defocus per depth step."};
  FocusCurveArgs a;
  AddFocusCurveOptions(app, &a);
  CLI11_PARSE(app, argc, argv);
  try {
    SEMVS_THROW_UNLESS(a.scenario_name.empty() != a.images_dir.empty(), "give exactly one of --scenario or --images");
    tools::SweepOptions so;
    auto pf = ParsePreFilter(a.prefilter);
    SEMVS_THROW_UNLESS(pf.ok(), pf.status().message());
    so.sharpness.prefilter.filter = so.gradient.prefilter.filter = so.fourier.prefilter.filter = *pf;
    nlohmann::json out;
    out["steps"] = nlohmann::json::array();
    if (!a.scenario_name.empty()) {
      SimulatedCurve(a, so, &out);
    } else {
      StackCurve(a, so, &out);
    }
    if (a.json) {
      std::cout << out.dump(2) << "\n";
    } else {
      PrintTable(out);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs focus-curve: " << e.what() << "\n";
    return 2;
  }
}

SEMVS_CLI_COMMAND("focus-curve", "sharpness functions, G and sigma along a depth sweep (sim or image stack)",
                  RunFocusCurve);

}  // namespace
}  // namespace semvs::dfd
