// `semvs bench calibration`: the figures of issue #8 / thesis §2.6.
//  - sweep: simulated rig, parallel model, 300x..10000x: p vs truth, k = p/M;
//  - noise: synthetic corners with known Gaussian noise: residual vs noise;
//  - distortion_none_simulated: Table 2.6 on the simulator (no distortion in it);
//  - distortion_recovered: synthetic corners with known k1, γ, s1, s2;
//  - perspective_ambiguity: perspective renders fitted with the perspective
//    model (Tables 2.1/2.2): p and Z drift, p/(Z·M) stays;
//  - real_images: OpenCV's left01..14, perspective + k1, ours vs
//    cv::calibrateCamera on the same corners, solve time for both;
//  - hand_eye: camera-to-stage rotation and pixel size from stage moves on
//    the scenarios with camera_T_stage error (issue #15): error vs the
//    simulator's truth over seeds, and (full run) the servo with the nominal
//    vs the calibrated transform.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>

#include "run_scenario.h"
#ifdef SEMVS_HAVE_HAND_EYE_RUN
#include "run_hand_eye.h"
#endif
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/image_views.h"
#include "semvs/calibration/json.h"
#include "semvs/calibration/sweep.h"
#include "semvs/calibration/synthetic.h"
#include "semvs/cli/command.h"
#include "semvs/common/check.h"

namespace semvs::calibration {
namespace {

using nlohmann::json;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename T>
T Unwrap(Result<T> r, const std::string& what) {
  SEMVS_THROW_UNLESS(r.ok(), what << ": " << r.status().ToString());
  return std::move(r).value();
}

json Sweep(const sim::Microscope& mic, const std::vector<double>& mags, int views) {
  SimCaptureOptions cap;
  cap.views = views;
  cap.measure_corner_noise = true;
  CalibrationOptions opt;
  json rows = json::array();
  std::vector<SweepPoint> pts;
  double truth_k = 0, worst = 0;
  for (double m : mags) {
    const ScenarioRun run = Unwrap(RunScenarioCalibration(mic, m, cap, opt), "sweep " + std::to_string(m));
    const json& j = run.json;
    rows.push_back({{"magnification", m},
                    {"px", j["px"]},
                    {"py", j["py"]},
                    {"truth_px", run.truth_px},
                    {"px_err_rel", j["px_err_rel"]},
                    {"py_err_rel", j["py_err_rel"]},
                    {"px_over_m", j["px_over_m"]},
                    {"py_over_m", j["py_over_m"]},
                    {"rms_px", j["rms_px"]},
                    {"corner_noise_px", j["corner_noise_px"]},
                    {"views", j["views"].size()},
                    {"field_square_um", j["field_square_um"]},
                    {"solve_ms", j["solve_ms"]}});
    worst = std::max({worst, std::abs(j["px_err_rel"].get<double>()), std::abs(j["py_err_rel"].get<double>())});
    pts.push_back({m, run.result.intrinsics.px, run.result.intrinsics.py, run.result.rms_px});
    truth_k = run.truth_px / m;
  }
  json out;
  out["points"] = rows;
  const SweepFit fit = Unwrap(FitMagnificationSweep(pts), "sweep fit");
  out["k"] = ToJson(fit);
  out["truth_k"] = truth_k;
  out["k_err_rel"] = fit.kx / truth_k - 1;
  out["worst_p_err_rel"] = worst;
  out["p_within_0_1_percent"] = worst < 1e-3;
  return out;
}

json Noise(const std::vector<double>& sigmas) {
  json rows = json::array();
  for (double s : sigmas) {
    SyntheticSpec spec;
    spec.truth.px = 4.485;
    spec.truth.py = 4.485;
    spec.truth.u0 = spec.truth.v0 = 255.5;
    spec.noise_px = s;
    spec.seed = 17;
    const CalibrationResult r = Unwrap(Calibrate(MakeSyntheticViews(spec), CalibrationOptions{}), "noise");
    // Expected RMS of the Euclidean residual: σ√2·sqrt(1 − parameters/residuals).
    const double n_res = 2.0 * r.points;
    const double n_par = 2 + 5.0 * r.views.size();
    const double expected = s * std::sqrt(2.0) * std::sqrt(1 - n_par / n_res);
    rows.push_back({{"noise_px", s},
                    {"rms_px", r.rms_px},
                    {"expected_rms_px", expected},
                    {"rms_over_expected", r.rms_px / expected},
                    {"px_err_rel", r.intrinsics.px / spec.truth.px - 1},
                    {"px_stddev_rel", r.stddev.px / spec.truth.px}});
  }
  return rows;
}

json DistortionNoneSimulated(const sim::Microscope& mic, const std::vector<double>& mags, int views) {
  json rows = json::array();
  SimCaptureOptions cap;
  cap.views = views;
  for (double m : mags) {
    CalibrationOptions with;
    with.distortion = DistortionTerms{true, true, true};
    const ScenarioRun d = Unwrap(RunScenarioCalibration(mic, m, cap, with), "distortion");
    const ScenarioRun p = Unwrap(RunScenarioCalibration(mic, m, cap, CalibrationOptions{}), "distortion");
    const auto& xi = d.result.intrinsics;
    rows.push_back({{"magnification", m},
                    {"k1_per_um2", xi.k1},
                    {"skew_px_per_um", xi.skew},
                    {"s1_per_um2", xi.s1},
                    {"s2_per_um2", xi.s2},
                    {"k1_sigma", d.result.stddev.k1},
                    {"skew_sigma", d.result.stddev.skew},
                    {"distortion_max_px", MaxDistortionPx(d.result.model, xi, d.result.width, d.result.height)},
                    {"px_with", xi.px},
                    {"py_with", xi.py},
                    {"rms_with_px", d.result.rms_px},
                    {"px_without", p.result.intrinsics.px},
                    {"py_without", p.result.intrinsics.py},
                    {"rms_without_px", p.result.rms_px},
                    {"truth_px", p.truth_px}});
  }
  return rows;
}

json DistortionRecovered() {
  json out;
  {
    SyntheticSpec spec;
    spec.truth.px = 4.485;
    spec.truth.py = 4.52;
    spec.truth.u0 = spec.truth.v0 = 255.5;
    spec.truth.k1 = 3e-5;
    spec.truth.skew = 0.05;
    spec.truth.s1 = 1e-5;
    spec.truth.s2 = -1.5e-5;
    spec.noise_px = 0.1;
    spec.seed = 23;
    CalibrationOptions opt;
    opt.distortion = DistortionTerms{true, true, true};
    const CalibrationResult r = Unwrap(Calibrate(MakeSyntheticViews(spec), opt), "distortion recovery");
    const auto t = spec.truth.AsArray(), e = r.intrinsics.AsArray(), sd = r.stddev.AsArray();
    json terms;
    for (int k : {kPx, kPy, kK1, kSkew, kS1, kS2})
      terms[IntrinsicName(k)] = {{"truth", t[k]}, {"estimate", e[k]}, {"sigma", sd[k]}, {"err_rel", e[k] / t[k] - 1}};
    out["parallel"] = {{"noise_px", spec.noise_px},
                       {"terms", terms},
                       {"rms_px", r.rms_px},
                       {"distortion_max_px_truth", MaxDistortionPx(spec.model, spec.truth, 512, 512)}};
  }
  return out;
}

json PerspectiveAmbiguity(const sim::Scenario& base, const std::vector<double>& mags, int views) {
  sim::Scenario sc = base;
  sc.column.projection = sim::Projection::kPerspective;
  const sim::Microscope mic(sc);
  SimCaptureOptions cap;
  cap.views = views;
  CalibrationOptions opt;
  opt.model = ProjectionModel::kPerspective;
  json rows = json::array();
  for (double m : mags) {
    const ScenarioRun run = Unwrap(RunScenarioCalibration(mic, m, cap, opt), "perspective");
    const json& j = run.json;
    CalibrationOptions par;
    const ScenarioRun pr = Unwrap(RunScenarioCalibration(mic, m, cap, par), "perspective/parallel");
    rows.push_back({{"magnification", m},
                    {"px", j["px"]},
                    {"py", j["py"]},
                    {"u0", j["u0"]},
                    {"v0", j["v0"]},
                    {"z1_um", j["z1_um"]},
                    {"px_over_z1_m", j["px_over_z1_m"]},
                    {"py_over_z1_m", j["py_over_z1_m"]},
                    {"rms_px", j["rms_px"]},
                    {"covariance", j["covariance"]["note"]},
                    {"truth_f_px", run.truth_px},
                    {"truth_z_um", j["truth"]["z_um"]},
                    {"truth_k", j["truth"]["k_px_per_um_per_x"]},
                    {"parallel_px_over_m", pr.json["px_over_m"]},
                    {"parallel_rms_px", pr.json["rms_px"]}});
  }
  return rows;
}

std::string FindOpenCvSamples() {
  for (const char* d : {"/usr/share/doc/opencv-doc/examples/data", "/usr/share/opencv4/samples/data"})
    if (std::filesystem::exists(std::string(d) + "/left01.jpg")) return d;
  return "";
}

json RealImages(int repeats) {
  json out;
  const std::string dir = FindOpenCvSamples();
  if (dir.empty()) {
    out["available"] = false;
    out["note"] = "left01.jpg .. left14.jpg not found (Debian package opencv-doc)";
    return out;
  }
  DetectOptions det;
  det.allow_larger = false;
  const ImageViews iv = Unwrap(LoadImageViews(dir, "left[0-9][0-9].jpg", {PatternSpec{9, 6, 1.0}}, det), "images");
  out["available"] = true;
  out["dir"] = dir;
  out["images"] = iv.files.size();
  out["views"] = iv.views.size();
  out["rejected"] = iv.rejected;
  out["detect_ms"] = iv.detect_ms;

  CalibrationOptions opt;
  opt.model = ProjectionModel::kPerspective;
  opt.distortion.radial = true;
  std::vector<double> ours_ms, cv_ms;
  CalibrationResult ours;
  for (int i = 0; i < repeats; ++i) {
    ours = Unwrap(Calibrate(iv.views, opt), "ours");
    ours_ms.push_back(ours.solve_ms);
  }
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  for (const auto& v : iv.views) {
    obj.emplace_back();
    img.emplace_back();
    for (size_t k = 0; k < v.image_px.size(); ++k) {
      obj.back().emplace_back(float(v.object_um[k].x()), float(v.object_um[k].y()), 0.f);
      img.back().emplace_back(float(v.image_px[k].x()), float(v.image_px[k].y()));
    }
  }
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  double cv_rms = 0;
  const int flags = cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;  // k1 only, as ours
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    cv_rms = cv::calibrateCamera(obj, img, cv::Size(iv.views[0].width, iv.views[0].height), K, dist, rvecs, tvecs,
                                 flags);
    cv_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  out["ours"] = {{"rms_px", ours.rms_px},       {"fx", ours.intrinsics.px}, {"fy", ours.intrinsics.py},
                 {"cx", ours.intrinsics.u0},    {"cy", ours.intrinsics.v0}, {"k1", ours.intrinsics.k1},
                 {"solve_ms_median", Median(ours_ms)}, {"iterations", ours.iterations},
                 {"stddev", {{"fx", ours.stddev.px}, {"fy", ours.stddev.py}, {"cx", ours.stddev.u0},
                             {"cy", ours.stddev.v0}, {"k1", ours.stddev.k1}}}};
  out["opencv"] = {{"rms_px", cv_rms},
                   {"fx", K.at<double>(0, 0)},
                   {"fy", K.at<double>(1, 1)},
                   {"cx", K.at<double>(0, 2)},
                   {"cy", K.at<double>(1, 2)},
                   {"k1", dist.at<double>(0)},
                   {"solve_ms_median", Median(cv_ms)},
                   {"flags", "CALIB_FIX_K2|CALIB_FIX_K3|CALIB_ZERO_TANGENT_DIST"}};
  out["repeats"] = repeats;
  return out;
}

#ifdef SEMVS_HAVE_HAND_EYE_RUN
json HandEye(bool smoke) {
  json rows = json::array();
  double worst_rot = 0, worst_scale = 0;
  for (const char* name : {"handeye-sem-1000x", "handeye-sem-1000x-rz5"}) {
    const sim::Microscope mic(sim::LoadScenario(name));
    for (uint64_t seed = 1; seed <= (smoke ? 1u : 5u); ++seed) {
      HandEyeCaptureOptions cap;
      cap.seed = seed;
      const HandEyeRun run = Unwrap(RunScenarioHandEye(mic, cap, HandEyeOptions{}), std::string("hand-eye ") + name);
      const json& j = run.json;
      rows.push_back({{"scenario", name},
                      {"seed", seed},
                      {"handeye_rotation_error_deg", run.rotation_error_deg},
                      {"handeye_scale_error", run.scale_error},
                      {"estimate_vs_nominal", j["hand_eye"]["error_vs_nominal"]},
                      {"truth_vs_nominal", j["truth"]["error_vs_nominal"]},
                      {"rotation_sigma_deg", j["hand_eye"]["rotation_sigma_deg"]},
                      {"px_per_um", j["hand_eye"]["px_per_um"]},
                      {"truth_px_per_um", j["truth"]["px_per_um"]},
                      {"scale_vs_nominal", j["scale_vs_nominal"]},
                      {"rms_px", j["hand_eye"]["rms_px"]},
                      {"moves_used", j["hand_eye"]["moves_used"]},
                      {"ms", j["ms"]}});
      worst_rot = std::max(worst_rot, run.rotation_error_deg);
      worst_scale = std::max(worst_scale, run.scale_error);
    }
  }
  json out = {{"runs", rows}, {"handeye_rotation_error_deg", worst_rot}, {"handeye_scale_error", worst_scale},
              {"target_rotation_deg", 0.1}, {"uses_truth", json::array()}};
  if (!smoke) {
    const sim::Microscope mic(sim::LoadScenario("handeye-sem-1000x-rz5"));
    const HandEyeRun run = Unwrap(RunScenarioHandEye(mic, HandEyeCaptureOptions{}, HandEyeOptions{}), "hand-eye");
    out["servo"] = {{"scenario", "handeye-sem-1000x-rz5"},
                    {"nominal", ServoWithCameraTStage(mic, run.nominal_camera_T_stage, ServoCase{})},
                    {"calibrated", ServoWithCameraTStage(mic, run.calibrated_camera_T_stage, ServoCase{})}};
  }
  return out;
}
#endif

int RunBench(int argc, char** argv) {
  CLI::App app{"Calibration figures (issue #8): simulated truth, synthetic noise and distortion, "
               "perspective ambiguity, OpenCV's samples vs cv::calibrateCamera."};
  bool smoke = false, json_out = false;
  app.add_flag("--smoke", smoke, "a few seconds: fewer magnifications and views");
  app.add_flag("--json", json_out, "print JSON");
  CLI11_PARSE(app, argc, argv);

  const auto t0 = std::chrono::steady_clock::now();
  const sim::Scenario sc = sim::LoadScenario("calibration-rig");
  const sim::Microscope mic(sc);
  const std::vector<double> sweep_mags =
      smoke ? std::vector<double>{1000, 10000} : std::vector<double>{300, 500, 800, 1000, 2000, 5000, 10000};
  const int views = smoke ? 4 : 8;
  json out;
  out["smoke"] = smoke;
  out["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()}};
  out["scenario"] = sc.name;
  out["frame"] = {{"width", sc.column.width}, {"height", sc.column.height}};
  out["sweep"] = Sweep(mic, sweep_mags, views);
  out["noise"] = Noise(smoke ? std::vector<double>{0.3} : std::vector<double>{0.05, 0.1, 0.3, 0.5, 1.0});
  out["distortion_none_simulated"] =
      DistortionNoneSimulated(mic, smoke ? std::vector<double>{2000} : std::vector<double>{500, 2000, 5000}, views);
  out["distortion_recovered"] = DistortionRecovered();
  out["perspective_ambiguity"] = PerspectiveAmbiguity(
      sc, smoke ? std::vector<double>{2000} : std::vector<double>{500, 1000, 2000, 5000}, views);
  out["real_images"] = RealImages(smoke ? 1 : 5);
#ifdef SEMVS_HAVE_HAND_EYE_RUN
  out["hand_eye"] = HandEye(smoke);
#endif
  out["total_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (json_out) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::printf("sweep (parallel, %d views):\n", views);
  for (const auto& r : out["sweep"]["points"])
    std::printf("  %6gx  px %.5f py %.5f truth %.5f  err %+.4f%% %+.4f%%  rms %.3f px  corner noise %.3f px\n",
                r["magnification"].get<double>(), r["px"].get<double>(), r["py"].get<double>(),
                r["truth_px"].get<double>(), 100 * r["px_err_rel"].get<double>(),
                100 * r["py_err_rel"].get<double>(), r["rms_px"].get<double>(), r["corner_noise_px"].get<double>());
  std::printf("  k = %.7f / %.7f (truth %.7f), spread %.4f%% / %.4f%%\n", out["sweep"]["k"]["kx"].get<double>(),
              out["sweep"]["k"]["ky"].get<double>(), out["sweep"]["truth_k"].get<double>(),
              100 * out["sweep"]["k"]["kx_spread_rel"].get<double>(),
              100 * out["sweep"]["k"]["ky_spread_rel"].get<double>());
  std::cout << out.dump(2) << "\n";
  return 0;
}

SEMVS_CLI_COMMAND("bench calibration", "calibration figures: simulated truth, noise, distortion, OpenCV side by side",
                  RunBench);

}  // namespace
}  // namespace semvs::calibration
