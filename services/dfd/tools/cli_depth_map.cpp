// `semvs depth-map`: a height map of a simulated scenario's goal view from a
// focus sweep of the stage (shape from focus, semvs/dfd/depth_map.h), then,
// and only then, compared with the simulator's true depth (docs/depth-map.md).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "semvs/dfd/depth_map.h"
#include "semvs/imaging/sim.h"
#include "tools/depth_map_io.h"

namespace semvs::dfd {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The sweep as the stage would take it: the goal pose moved by each z offset.
std::vector<FocusSweepFrame> RenderSweep(const sim::Microscope& scope, double z_from, double z_to, double step,
                                         uint64_t seed) {
  const sim::Scenario& sc = scope.scenario();
  std::vector<FocusSweepFrame> sweep;
  const int n = static_cast<int>(std::floor((z_to - z_from) / step + 1e-9)) + 1;
  for (int i = 0; i < n; ++i) {
    Pose6 pose = sc.goal_pose;
    pose.z_um += z_from + i * step;
    sweep.push_back({z_from + i * step, scope.Render(pose, sc.column, seed + i).frame.image});
  }
  return sweep;
}

// The yardstick: estimated camera depth W + z_peak against the simulator's
// Z_c at the goal, over the valid pixels, with the mean difference removed.
nlohmann::json CompareWithTruth(const DepthMap& map, const sim::Microscope& scope) {
  const sim::Scenario& sc = scope.scenario();
  const cv::Mat truth = scope.RenderNoiseFree(sc.goal_pose, sc.column).depth_um;
  const double w_um = sc.column.working_distance_mm * 1000.0;
  double sum = 0, sum_sq = 0;
  long count = 0;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      if (!map.mask.at<uint8_t>(y, x)) continue;
      const double e = (w_um + map.peak_z_um.at<float>(y, x)) - truth.at<float>(y, x);
      sum += e;
      sum_sq += e * e;
      ++count;
    }
  double lo = 0, hi = 0;
  cv::minMaxLoc(truth, &lo, &hi);
  nlohmann::json j;
  j["relief_true_um"] = hi - lo;
  if (count == 0) {
    j["rmse_um"] = nullptr;
    j["offset_um"] = nullptr;
    return j;
  }
  const double mean = sum / count;
  j["offset_um"] = mean;
  j["rmse_um"] = std::sqrt(std::max(0.0, sum_sq / count - mean * mean));
  j["rmse_absolute_um"] = std::sqrt(sum_sq / count);
  j["rmse_over"] = "valid (mask) pixels; estimated W + peak_z minus the true Z_c at the goal, mean difference removed";
  return j;
}

// The names given on the command line into the options (throws InputError).
void ApplyNames(const std::string& function, const std::string& prefilter, const std::string& fit,
                DepthMapOptions* o) {
  auto f = ParseSharpnessFunction(function);
  SEMVS_THROW_UNLESS(f.ok(), f.status().message());
  o->function = *f;
  auto pf = ParsePreFilter(prefilter);
  SEMVS_THROW_UNLESS(pf.ok(), pf.status().message());
  o->sharpness.prefilter.filter = *pf;
  auto pk = ParsePeakFit(fit);
  SEMVS_THROW_UNLESS(pk.ok(), pk.status().message());
  o->fit = *pk;
  std::string why;
  SEMVS_THROW_UNLESS(o->IsValid(&why), why);
}

// --out (height + confidence) and --out-zc (Z_c for the servo), when given.
void SaveOutputs(const DepthMap& map, double working_distance_um, const std::string& out_path,
                 const std::string& out_zc_path, nlohmann::json* out) {
  if (!out_path.empty()) {
    const Status s = tools::SaveDepthMapTiff(map, out_path);
    SEMVS_THROW_UNLESS(s.ok(), s.message());
    (*out)["out"] = out_path;
    (*out)["confidence_out"] = tools::ConfidencePathFor(out_path);
  }
  if (!out_zc_path.empty()) {
    int filled = 0;
    auto zc = tools::CameraDepthFilled(map, working_distance_um, &filled);
    SEMVS_THROW_UNLESS(zc.ok(), zc.status().message());
    SEMVS_THROW_UNLESS(cv::imwrite(out_zc_path, *zc), "cannot write '" << out_zc_path << "'");
    (*out)["out_zc"] = out_zc_path;
    (*out)["zc_filled_pixels"] = filled;
  }
}

void PrintText(const nlohmann::json& o) {
  std::printf("scenario %s: %d frames, coverage %.3f, rmse %.3f um (relief %.2f um, offset %.3f um), %.0f ms\n",
              o["scenario"].get<std::string>().c_str(), o["sweep_frames"].get<int>(), o["coverage"].get<double>(),
              o["rmse_um"].is_number() ? o["rmse_um"].get<double>() : NAN, o["relief_true_um"].get<double>(),
              o["offset_um"].is_number() ? o["offset_um"].get<double>() : NAN, o["ms"].get<double>());
  if (o.contains("out")) std::printf("saved %s\n", o["out"].get<std::string>().c_str());
}

int RunDepthMap(int argc, char** argv) {
  CLI::App app{"Height map of a simulated goal view from a focus sweep (shape from focus), scored against the "
               "simulator's truth."};
  std::string scenario_name, out_path, out_zc_path, function = "tenengrad", prefilter = "median3", fit = "gaussian";
  DepthMapOptions o;
  double z_from = -80, z_to = 80, step = 4;
  uint64_t seed = 1;
  bool json = false;
  app.add_option("--scenario", scenario_name, "simulated scenario (deploy/scenarios) or .yaml path")->required();
  app.add_option("--out", out_path, "save the height map as a 32-bit float TIFF (and <stem>_confidence.tiff)");
  app.add_option("--out-zc", out_zc_path,
                 "save Z_c = W + z_peak (um) as a 32-bit float TIFF for the servo's height_map; masked pixels get "
                 "the median measured Z_c");
  app.add_option("--z-from-um", z_from, "first stage z offset from the goal (um)");
  app.add_option("--z-to-um", z_to, "last stage z offset from the goal (um)");
  app.add_option("--step-um", step, "z step (um, > 0)");
  app.add_option("--window-px", o.window_px, "focus-measure window (odd px)");
  app.add_option("--function", function, "tenengrad | squared_gradient | brenner | threshold_absolute_gradient | "
                                         "normalized_variance");
  app.add_option("--prefilter", prefilter, "none | median3 | gaussian | nlm");
  app.add_option("--fit", fit, "peak fit: gaussian | parabolic");
  app.add_option("--fit-half-width", o.fit_half_width_frames, "frames each side of the maximum in the fit");
  app.add_option("--min-snr", o.min_snr, "focus-curve prominence over its noise below which a pixel is masked");
  app.add_option("--seed", seed, "noise seed of the first frame");
  app.add_flag("--json", json, "print JSON only");
  CLI11_PARSE(app, argc, argv);
  try {
    SEMVS_THROW_UNLESS(std::isfinite(step) && step > 0, "--step-um must be > 0");
    SEMVS_THROW_UNLESS(std::isfinite(z_from) && std::isfinite(z_to) && z_to > z_from,
                       "--z-to-um must be > --z-from-um");
    SEMVS_THROW_UNLESS((z_to - z_from) / step + 1 <= 256, "too many frames (> 256)");
    ApplyNames(function, prefilter, fit, &o);
    for (const std::string& p : {out_path, out_zc_path}) {
      const std::string ext = std::filesystem::path(p).extension().string();
      SEMVS_THROW_UNLESS(p.empty() || ext == ".tif" || ext == ".tiff", "'" << p << "' must end in .tif or .tiff");
    }
    const sim::Scenario sc = sim::LoadScenario(scenario_name);
    const sim::Microscope scope(sc);
    auto t0 = std::chrono::steady_clock::now();
    const std::vector<FocusSweepFrame> sweep = RenderSweep(scope, z_from, z_to, step, seed);
    const double render_ms = MsSince(t0);
    t0 = std::chrono::steady_clock::now();
    auto map = EstimateDepthMap(sweep, o);
    const double ms = MsSince(t0);
    SEMVS_THROW_UNLESS(map.ok(), map.status().ToString());
    nlohmann::json out = CompareWithTruth(*map, scope);  // the only read of the truth
    out["scenario"] = sc.name;
    out["coverage"] = map->coverage;
    out["sweep_frames"] = map->frames;
    out["ms"] = ms;
    out["render_ms"] = render_ms;
    out["best_focus_z_um"] = map->best_focus_z_um;
    out["masked_no_texture"] = map->masked_no_texture;
    out["masked_unbracketed"] = map->masked_unbracketed;
    out["options"] = {{"z_from_um", z_from}, {"z_to_um", z_to}, {"step_um", step}, {"window_px", o.window_px},
                      {"function", function}, {"prefilter", prefilter}, {"fit", fit},
                      {"fit_half_width_frames", o.fit_half_width_frames}, {"min_snr", o.min_snr}};
    SaveOutputs(*map, sc.column.working_distance_mm * 1000.0, out_path, out_zc_path, &out);
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      PrintText(out);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs depth-map: " << e.what() << "\n";
    return 2;
  }
}

SEMVS_CLI_COMMAND("depth-map", "height map of a simulated goal view from a focus sweep, scored against the truth",
                  RunDepthMap);

}  // namespace
}  // namespace semvs::dfd
