// `semvs calibrate`: offline calibration from an image directory or from a
// simulator scenario (rendered in-process), optionally a magnification sweep.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <sstream>

#include "run_scenario.h"
#include "semvs/calibration/calibrate.h"
#include "semvs/calibration/image_views.h"
#include "semvs/calibration/json.h"
#include "semvs/calibration/sweep.h"
#include "semvs/cli/command.h"
#include "semvs/common/check.h"

namespace semvs::calibration {
namespace {

std::vector<double> ParseList(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    SEMVS_THROW_UNLESS(used == item.size() && v > 0, "--magnifications: '" << item << "' is not a positive number");
    out.push_back(v);
  }
  SEMVS_THROW_UNLESS(!out.empty(), "--magnifications: empty list");
  return out;
}

template <typename T>
T Unwrap(Result<T> r) {
  SEMVS_THROW_UNLESS(r.ok(), r.status().message());
  return std::move(r).value();
}

void PrintHuman(const nlohmann::json& j) {
  std::printf("model %s, distortion %s: px %.6g py %.6g", j["model"].get<std::string>().c_str(),
              j["distortion"].get<std::string>().c_str(), j["px"].get<double>(), j["py"].get<double>());
  if (j.contains("u0")) std::printf(" u0 %.2f v0 %.2f", j["u0"].get<double>(), j["v0"].get<double>());
  for (const char* k : {"k1", "skew", "s1", "s2"})
    if (j.contains(k)) std::printf(" %s %.4g", k, j[k].get<double>());
  std::printf("\nrms %.4f px over %d corners in %zu views, solved in %.1f ms\n", j["rms_px"].get<double>(),
              j["points"].get<int>(), j["views"].size(), j["solve_ms"].get<double>());
  if (j.contains("truth"))
    std::printf("truth px %.6g py %.6g -> error %+.4f %% %+.4f %%\n", j["truth"]["px"].get<double>(),
                j["truth"]["py"].get<double>(), 100 * j["px_err_rel"].get<double>(),
                100 * j["py_err_rel"].get<double>());
  std::printf("%s\n", j["notes"].get<std::string>().c_str());
}

// The command line of `semvs calibrate`.
struct CalibrateArgs {
  std::string images, scenario, glob, pattern_text, model_text = "parallel", distortion_text, loss_text = "none",
                                                    magnifications_text, sim_projection;
  double magnification = 0, loss_scale = 1.0, nominal_px_per_um = 0;
  int views = 8;
  uint64_t seed = 1;
  bool json = false, noise_free = false;
};

void AddCalibrateOptions(CLI::App& app, CalibrateArgs* a) {
  auto* src = app.add_option_group("source", "where the views come from");
  src->add_option("--images", a->images, "directory of chessboard images");
  src->add_option("--scenario", a->scenario, "simulator scenario (deploy/scenarios) with a calibration rig");
  src->require_option(1);
  app.add_option("--glob", a->glob, "file name pattern within --images (e.g. 'left*.jpg')");
  app.add_option("--pattern", a->pattern_text,
                 "chessboard:COLSxROWS:SQUARE_UM (inner corners); required with --images, default with "
                 "--scenario: the rig's fields");
  app.add_option("--nominal-px-per-um", a->nominal_px_per_um,
                 "nominal pixel size, to choose among pattern scales (multi-scale rigs)");
  app.add_option("--model", a->model_text, "parallel | perspective")->check(CLI::IsMember({"parallel", "perspective"}));
  app.add_option("--distortion", a->distortion_text, "comma list of radial, skew, spiral");
  app.add_option("--loss", a->loss_text, "robust loss: none | huber | cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  app.add_option("--loss-scale-px", a->loss_scale, "robust loss scale (px)");
  app.add_option("--views", a->views, "scenario: number of stage poses (1..12)");
  app.add_option("--magnification", a->magnification, "scenario: magnification (default: the scenario's)");
  app.add_option("--magnifications", a->magnifications_text, "scenario: sweep, e.g. 300,500,1000,10000");
  app.add_option("--sim-projection", a->sim_projection, "scenario: render with this projection")
      ->check(CLI::IsMember({"parallel", "perspective"}));
  app.add_option("--seed", a->seed, "scenario: noise seed");
  app.add_flag("--noise-free", a->noise_free, "scenario: render without noise");
  app.add_flag("--json", a->json, "print the result as JSON");
}

// The solver's options from the command line; throws InputError when invalid.
CalibrationOptions SolverOptions(const CalibrateArgs& a) {
  CalibrationOptions opt;
  opt.model = Unwrap(ParseProjectionModel(a.model_text));
  opt.distortion = Unwrap(DistortionTerms::Parse(a.distortion_text));
  opt.loss = a.loss_text == "huber" ? RobustLoss::kHuber : a.loss_text == "cauchy" ? RobustLoss::kCauchy : RobustLoss::kNone;
  opt.loss_scale_px = a.loss_scale;
  std::string why;
  SEMVS_THROW_UNLESS(opt.IsValid(&why), why);
  SEMVS_THROW_UNLESS(a.magnifications_text.empty() || !a.scenario.empty(), "--magnifications needs --scenario");
  return opt;
}

void Print(const CalibrateArgs& a, const nlohmann::json& j) {
  if (a.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    PrintHuman(j);
  }
}

// --images: the chessboard views of a directory.
int CalibrateImages(const CalibrateArgs& a, const CalibrationOptions& opt) {
  SEMVS_THROW_UNLESS(!a.pattern_text.empty(), "--images needs --pattern chessboard:COLSxROWS:SQUARE_UM");
  const PatternSpec pattern = Unwrap(PatternSpec::Parse(a.pattern_text));
  DetectOptions det;
  det.allow_larger = false;  // photographs: the whole board, as given
  ImageViews iv = Unwrap(LoadImageViews(a.images, a.glob, {pattern}, det, a.nominal_px_per_um));
  for (const auto& r : iv.rejected) std::fprintf(stderr, "semvs calibrate: skipped %s\n", r.c_str());
  auto res = Calibrate(iv.views, opt);
  if (!res.ok()) {
    std::fprintf(stderr, "semvs calibrate: %s\n", res.status().ToString().c_str());
    return 1;
  }
  nlohmann::json j = ToJson(res.value());
  j["images"] = a.images;
  j["rejected"] = iv.rejected;
  j["detect_ms"] = iv.detect_ms;
  Print(a, j);
  return 0;
}

// --scenario: the scene, checked to carry a rig (and --pattern to be one of its fields).
sim::Scenario RigScenario(const CalibrateArgs& a) {
  sim::Scenario sc = sim::LoadScenario(a.scenario);
  if (!a.sim_projection.empty())
    sc.column.projection =
        a.sim_projection == "perspective" ? sim::Projection::kPerspective : sim::Projection::kParallel;
  SEMVS_THROW_UNLESS(!RigFields(sc).empty(),
                     "scenario '" << a.scenario << "' has no calibration rig (try calibration-rig)");
  if (!a.pattern_text.empty()) {
    // Honour a user pattern only as a consistency check: the rig defines the fields.
    const PatternSpec p = Unwrap(PatternSpec::Parse(a.pattern_text));
    bool known = false;
    for (const auto& f : RigFields(sc)) known = known || std::abs(f.square_um - p.square_um) < 1e-9;
    SEMVS_THROW_UNLESS(known, "--pattern square " << p.square_um << " um is not a field of this rig");
  }
  return sc;
}

SimCaptureOptions CaptureOptions(const CalibrateArgs& a) {
  SimCaptureOptions cap;
  cap.views = a.views;
  cap.seed = a.seed;
  cap.noise_free = a.noise_free;
  cap.measure_corner_noise = !a.noise_free;
  std::string why;
  SEMVS_THROW_UNLESS(cap.IsValid(&why), why);
  return cap;
}

// One row of the magnification sweep's JSON.
nlohmann::json SweepRow(double m, const ScenarioRun& run) {
  const auto& j = run.json;
  return {{"magnification", m},
          {"px", j["px"]},
          {"py", j["py"]},
          {"truth_px", run.truth_px},
          {"px_err_rel", j["px_err_rel"]},
          {"py_err_rel", j["py_err_rel"]},
          {"px_over_m", j["px_over_m"]},
          {"py_over_m", j["py_over_m"]},
          {"rms_px", j["rms_px"]},
          {"corner_noise_px", j.value("corner_noise_px", 0.0)},
          {"views", j["views"].size()},
          {"field_square_um", j["field_square_um"]},
          {"solve_ms", j["solve_ms"]}};
}

// Magnification sweep (Tables 2.3–2.5): p = k·M.
int CalibrateSweep(const CalibrateArgs& a, const CalibrationOptions& opt, const sim::Scenario& sc,
                   const sim::Microscope& microscope, const SimCaptureOptions& cap) {
  SEMVS_THROW_UNLESS(opt.model == ProjectionModel::kParallel, "the sweep fits p = k·M with the parallel model");
  nlohmann::json out;
  out["model"] = ToString(opt.model);
  out["scenario"] = sc.name;
  nlohmann::json sweep = nlohmann::json::array();
  std::vector<SweepPoint> points;
  double truth_k = 0;
  for (double m : ParseList(a.magnifications_text)) {
    auto run = RunScenarioCalibration(microscope, m, cap, opt);
    if (!run.ok()) {
      std::fprintf(stderr, "semvs calibrate: %gx: %s\n", m, run.status().ToString().c_str());
      return 1;
    }
    const auto& j = run->json;
    sweep.push_back(SweepRow(m, *run));
    points.push_back({m, run->result.intrinsics.px, run->result.intrinsics.py, run->result.rms_px});
    truth_k = run->truth_px / m;
    if (!a.json)
      std::printf("%8gx  px %.5f py %.5f (truth %.5f: %+.4f %% %+.4f %%)  rms %.3f px\n", m,
                  run->result.intrinsics.px, run->result.intrinsics.py, run->truth_px,
                  100 * j["px_err_rel"].get<double>(), 100 * j["py_err_rel"].get<double>(), run->result.rms_px);
  }
  out["sweep"] = sweep;
  auto fit = FitMagnificationSweep(points);
  if (!fit.ok()) {
    std::fprintf(stderr, "semvs calibrate: %s\n", fit.status().ToString().c_str());
    return 1;
  }
  out["k"] = ToJson(fit.value());
  out["truth_k"] = truth_k;
  out["k_err_rel"] = fit->kx / truth_k - 1;
  if (a.json) {
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf("k = %.7f (x), %.7f (y) px/um per x, spread %.4f %% / %.4f %%; truth %.7f\n", fit->kx, fit->ky,
                100 * fit->kx_spread_rel, 100 * fit->ky_spread_rel, truth_k);
  }
  return 0;
}

// --scenario: one calibration at one magnification, or the sweep.
int CalibrateScenario(const CalibrateArgs& a, const CalibrationOptions& opt) {
  const sim::Scenario sc = RigScenario(a);
  const sim::Microscope microscope(sc);
  const SimCaptureOptions cap = CaptureOptions(a);
  if (!a.magnifications_text.empty()) return CalibrateSweep(a, opt, sc, microscope, cap);
  auto run = RunScenarioCalibration(microscope, a.magnification, cap, opt);
  if (!run.ok()) {
    std::fprintf(stderr, "semvs calibrate: %s\n", run.status().ToString().c_str());
    return 1;
  }
  Print(a, run->json);
  return 0;
}

int RunCalibrate(int argc, char** argv) {
  CLI::App app{"Calibrate the SEM projection (thesis ch. 2) from chessboard images or a simulator scenario."};
  CalibrateArgs a;
  AddCalibrateOptions(app, &a);
  CLI11_PARSE(app, argc, argv);
  const CalibrationOptions opt = SolverOptions(a);
  return a.images.empty() ? CalibrateScenario(a, opt) : CalibrateImages(a, opt);
}

SEMVS_CLI_COMMAND("calibrate", "calibrate the SEM projection from images or a scenario (thesis ch. 2)", RunCalibrate);

}  // namespace
}  // namespace semvs::calibration
