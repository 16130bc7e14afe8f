// `semvs bench real`: every estimator on real image data Debian ships
// (issue 22; keys in docs/bench-real.md).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <exception>

#include "real_bench.h"
#include "semvs/cli/command.h"

namespace semvs::bench_real {
namespace {

int RunBenchReal(int argc, char** argv) {
  CLI::App app{"estimators on real images (visp-images-data, opencv-doc): known-blur stacks, a real tracking "
               "sequence vs OpenCV ECC, real chessboards vs cv::calibrateCamera, closed loops on real-texture samples",
               "semvs bench real"};
  RealOptions o;
  bool json = false;
  std::string only;
  app.add_flag("--json", json, "JSON output (only JSON on stdout)");
  app.add_flag("--smoke", o.smoke, "one short case of each kind (CI)");
  app.add_option("--only", only, "run one kind: blur | tracking | calibration | loops")
      ->check(CLI::IsMember({"blur", "tracking", "calibration", "loops"}));
  CLI11_PARSE(app, argc, argv);
  nlohmann::json out;
  out["bench"] = "real";
  out["smoke"] = o.smoke;
  out["data"] = {{"opencv-doc", OpencvDataDir()}, {"visp-images-data", VispImagesDir()}};
  const auto t0 = std::chrono::steady_clock::now();
  try {
    if (only.empty() || only == "blur") out["blur"] = RunBlurCases(o);
    if (only.empty() || only == "tracking") out["tracking"] = RunTrackingCases(o);
    if (only.empty() || only == "calibration") out["calibration"] = RunCalibrationCases(o);
    if (only.empty() || only == "loops") out["loops"] = RunLoopCases(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semvs bench real: %s\n", e.what());
    return 2;
  }
  out["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  for (const auto& b : out.value("blur", nlohmann::json::array()))
    std::printf("blur  %-9s sigma max err %.3f px  noise max rel err %.3f (whole-image Immerkaer %.3f)\n",
                b["texture"].get<std::string>().c_str(), b["sigma_max_abs_err_px"].get<double>(),
                b["noise_max_rel_err"].get<double>(), b["noise_max_rel_err_whole_image_immerkaer"].get<double>());
  for (const auto& t : out.value("tracking", nlohmann::json::array()))
    std::printf("track %-8s %-11s %3d/%3d frames  agreement %.2f px  %.2f ms/frame (peer %.2f: %s)\n",
                t["method"].get<std::string>().c_str(), t["warp"].get<std::string>().c_str(),
                t["frames_tracked"].get<int>(), t["frames_total"].get<int>(),
                t["agreement_median_px"].is_number() ? t["agreement_median_px"].get<double>() : -1.0,
                t["ms_per_frame"].get<double>(), t["peer_ms_per_frame"].get<double>(),
                t["peer"].get<std::string>().c_str());
  for (const auto& c : out.value("calibration", nlohmann::json::array()))
    std::printf("calib %-22s fx %.2f fy %.2f rms %.3f | same detections: rel %.4f %.4f (OpenCV rms %.3f)\n",
                c["set"].get<std::string>().c_str(), c["fx_px"].get<double>(), c["fy_px"].get<double>(),
                c["rms_px"].get<double>(), c["fx_rel_diff_same_detections"].get<double>(),
                c["fy_rel_diff_same_detections"].get<double>(), c["opencv_same_detections"]["rms_px"].get<double>());
  for (const auto& l : out.value("loops", nlohmann::json::array()))
    std::printf("loop  %-60s %-26s converged %d within limits %d\n", l["loop"].get<std::string>().c_str(),
                l["scenario"].get<std::string>().c_str(), l.value("converged", false), l.value("within_limits", false));
  return 0;
}

SEMVS_CLI_COMMAND("bench real", "estimators on real images Debian ships: blur, tracking, calibration, loops (--json)",
                  RunBenchReal);

}  // namespace
}  // namespace semvs::bench_real
