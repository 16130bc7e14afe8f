// `semvs bench dfd`: the figures of issue #5 on the embedded simulator.
//  - gradient_jacobian_ms: G + ∂G/∂(σ²) (analytic L_G) per 512×512 frame
//  - fourier_sigma_ms: Fourier σ per frame against a cached reference
//  - depth_rmse_um {sigma, gradient, particle_filter}: noisy one-sided sweep
//  - z_servo[]: z-only servoing from 340 µm (§4.2.3) with the analytic, the
//    rational (§4.2.4) and the Fourier (§4.3) laws
// No optics given (issue 15): the blur slope comes from a two-sided training
// sweep (LearnOpticsFromSweep), and each servo finds its side of focus with a
// probe step; "uses_truth" lists any truth input (none).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

#include <opencv2/core/utility.hpp>
#include <iostream>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "semvs/dfd/depth.h"
#include "semvs/dfd/fourier_blur.h"
#include "semvs/dfd/gradient.h"
#include "semvs/dfd/optics.h"
#include "semvs/dfd/particle_filter.h"
#include "semvs/imaging/sim.h"

namespace semvs::dfd {
namespace {

using Clock = std::chrono::steady_clock;

// CPU time of the calling thread (ms): robust to a loaded machine descheduling
// the process, and meaningful because the timed code runs on one thread.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

struct Bench {
  sim::Scenario sc;
  sim::ColumnState col;
  std::optional<sim::Microscope> scope;
  GradientOptions gopt;
  FourierBlurOptions fopt;
  uint64_t seed = 1000;
  std::optional<LearnedOptics> learned;  // from LearnBlur: the only optics the figures use

  // Stage z offset from the goal (the goal is in focus in the thesis scenarios).
  Frame At(double dz_um) {
    Pose6 p = sc.goal_pose;
    p.z_um += dz_um;
    return scope->Render(p, col, seed++).frame;
  }
  // The learned blur law: slope from the sweep, σ0 unknown (0), focus at the learned z0.
  BlurModel Optics() const {
    BlurModel m;
    m.slope_px_per_um = learned->slope_px_per_um;
    m.focus_z_um = learned->focus_z_um;
    return m;
  }
  // A two-sided sweep of ±200 µm in steps of 12.5 µm around the start pose.
  void LearnBlur() {
    std::vector<SweepImage> sweep;
    for (int i = 0; i <= 32; ++i) sweep.push_back({-200.0 + 12.5 * i, At(-200.0 + 12.5 * i).image});
    auto o = LearnOpticsFromSweep(sweep, col.working_distance_mm, 1.0 / col.PixelsPerUm());
    SEMVS_DEMAND(o.ok(), "learning the optics: " + o.status().ToString());
    learned = *o;
  }
};

nlohmann::json Timing(Bench& b, int reps) {
  const Frame f = b.At(-100);
  const Frame ref = b.At(0);
  // Per-frame cost on one thread (the service analyses frames on its
  // dispatcher thread): OpenCV's own thread pool is switched off here.
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  GradientWorkspace ws;
  GradientOptions gm = b.gopt;
  gm.prefilter.filter = PreFilter::kMedian3;
  auto r = FourierReference::Create(ref.image, {}, b.fopt);
  SEMVS_DEMAND(r.ok(), r.status().ToString());
  std::vector<double> tg, tg_cpu, tgm, tf, tf_cpu;
  double sink = 0;
  // One loop per operation (steady state of each, as a frame pipeline runs it).
  for (int i = 0; i < reps; ++i) {
    const auto t0 = Clock::now();
    const double c0 = ThreadCpuMs();
    auto g = ComputeGradientFeature(f.image, {}, b.gopt, &ws);
    SEMVS_DEMAND(g.ok(), g.status().ToString());
    sink += AnalyticJacobian(*g, BlurModel{0, 0, 0.02}, -100);  // any law: only the cost is timed
    tg_cpu.push_back(ThreadCpuMs() - c0);
    tg.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  for (int i = 0; i < reps; ++i) {
    const auto t0 = Clock::now();
    const double c0 = ThreadCpuMs();
    auto e = EstimateBlur(*r, f.image);
    tf_cpu.push_back(ThreadCpuMs() - c0);
    tf.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    sink += e.ok() ? e->sigma_px : 0;
  }
  for (int i = 0; i < std::max(5, reps / 4); ++i) {
    const auto t0 = Clock::now();
    auto gmed = ComputeGradientFeature(f.image, {}, gm, &ws);
    tgm.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    sink += gmed.ok() ? gmed->g : 0;
  }
  cv::setNumThreads(threads);
  return {{"gradient_jacobian_ms", Median(tg)},
          {"gradient_jacobian_cpu_ms", Median(tg_cpu)},
          {"gradient_jacobian_median3_ms", Median(tgm)},
          {"fourier_sigma_ms", Median(tf)},
          {"fourier_sigma_cpu_ms", Median(tf_cpu)},
          {"reps", reps},
          {"frame", std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows)},
          {"method", "median over reps of wall (steady_clock) and thread CPU time, one thread"},
          {"checksum", sink != 0}};
}

double Rmse(const std::vector<double>& e) {
  double s = 0;
  for (double v : e) s += v * v;
  return e.empty() ? NAN : std::sqrt(s / e.size());
}

nlohmann::json DepthRmse(Bench& b, double train_step_um, int test_frames) {
  // Training sweep, one side of focus (stage z below the goal), noisy frames.
  const Frame ref = b.At(0);
  auto r = FourierReference::Create(ref.image, {}, b.fopt);
  SEMVS_DEMAND(r.ok(), r.status().ToString());
  std::vector<cv::Mat> same = {b.At(0).image, b.At(0).image, b.At(0).image};
  auto bias = CalibrateNoiseBias(*r, same);
  const double e = bias.ok() ? *bias : 0.0;
  std::vector<TrainingSample> train;
  for (double z = -150; z <= 10 + 1e-9; z += train_step_um) {
    const Frame f = b.At(z);
    auto g = ComputeGradientFeature(f.image, {}, b.gopt);
    if (!g.ok()) continue;
    TrainingSample t{z, g->g_per_pixel, 0, false};
    auto s = EstimateBlurWithBias(*r, f.image, e);
    if (s.ok()) t.sigma_px = s->sigma_px, t.sigma_valid = true;
    train.push_back(t);
  }
  DepthTrainingOptions to;
  to.sigma_exclusion_um = 0.5 * b.learned->depth_of_field_um;
  auto m = TrainDepthModel(train, to);
  SEMVS_DEMAND(m.ok(), m.status().ToString());
  DepthTrainingOptions tq = to;
  tq.sigma_form = SigmaForm::kQuadraticSigmaSq;
  auto mq = TrainDepthModel(train, tq);
  // Test trajectory (different noise): a smooth back-and-forth in [−140, −10] µm, Δt = 0.1 s.
  ParticleFilterOptions po;
  po.init_z_min_um = po.z_min_um = m->z_min_um;
  po.init_z_max_um = po.z_max_um = m->z_max_um;
  po.tau = 1.0 / (2.0 * std::pow(std::max(m->g_residual_std, 1e-9), 2));
  // Langevin parameters matched to a smooth stage motion of ≤ ~50 µm/s:
  // velocity noise per frame v̄·sqrt(1 − α²) ≈ 4 µm/s at Δt = 0.1 s.
  po.v_bar_um_s = 30;
  po.beta_theta_per_s = 0.1;
  po.seed = 7;
  auto pf = InitParticleFilter(po);
  SEMVS_DEMAND(pf.ok(), pf.status().ToString());
  ParticleFilterState st = *pf;
  const DepthModel& model = *m;
  std::vector<double> es, eg, ep, eq;
  const double dt = 0.1;
  const int warmup = std::min(5, test_frames / 4);
  for (int k = 0; k < test_frames; ++k) {
    // One back-and-forth over the run: peak speed 65·2π/(N·Δt) µm/s (51 µm/s at N = 80).
    const double z = -75 - 65 * std::cos(2 * M_PI * k / test_frames);
    const Frame f = b.At(z);
    auto g = ComputeGradientFeature(f.image, {}, b.gopt);
    if (!g.ok()) continue;
    auto s = EstimateBlurWithBias(*r, f.image, e);
    auto next = ParticleFilterStep(st, g->g_per_pixel, dt, [&model](double zz) { return model.PredictG(zz); }, po);
    if (next.ok()) st = *next;
    if (k < warmup) continue;
    if (s.ok()) {
      if (auto d = DepthFromSigma(model, s->sigma_px); d.ok()) es.push_back(d->z_um - z);
      if (mq.ok()) {
        if (auto d = DepthFromSigma(*mq, s->sigma_px); d.ok()) eq.push_back(d->z_um - z);
      }
    }
    if (auto d = DepthFromGradient(model, g->g_per_pixel); d.ok()) eg.push_back(d->z_um - z);
    ep.push_back(EstimateState(st).z_um - z);
  }
  return {{"sigma", Rmse(es)},
          {"gradient", Rmse(eg)},
          {"particle_filter", Rmse(ep)},
          {"sigma_beam_cone_model", Rmse(eq)},
          {"best_focus_z_um", m->best_focus_z_um},
          {"training_samples", static_cast<int>(train.size())},
          {"test_frames_scored", static_cast<int>(ep.size())},
          {"noise_bias_sigma_px", e},
          {"g_residual_std_per_px", m->g_residual_std}};
}

// z-only servo (§4.2.3 / §4.3): stage z starts 340 µm below the goal; each
// iteration renders a noisy frame and moves the stage by v·Δt (Δt = 1 iteration).
nlohmann::json ZServo(Bench& b, const std::string& law, int max_iter) {
  const double start = -340, lambda = 1.0, max_step = 80;
  const Frame desired = b.At(0);
  auto gd = ComputeGradientFeature(desired.image, {}, b.gopt);
  SEMVS_DEMAND(gd.ok(), gd.status().ToString());
  const double g_star = gd->g_per_pixel;
  auto ref = FourierReference::Create(desired.image, {}, b.fopt);
  SEMVS_DEMAND(ref.ok(), ref.status().ToString());
  std::vector<cv::Mat> same = {b.At(0).image, b.At(0).image};
  const double bias = CalibrateNoiseBias(*ref, same).ok() ? *CalibrateNoiseBias(*ref, same) : 0.0;
  const double slope = b.Optics().slope_px_per_um;
  // Side of focus from a probe step: if G rises when z increases, focus lies
  // above (the start is below focus: ∂σ/∂z = −slope), else below.
  const double probe_um = 20;
  auto g_at = [&](double zz) {
    auto g = ComputeGradientFeature(b.At(zz).image, {}, b.gopt);
    SEMVS_DEMAND(g.ok(), g.status().ToString());
    return g->g_per_pixel;
  };
  const double g0 = g_at(start), g1 = g_at(start + probe_um);
  const double side = g1 > g0 ? 1.0 : -1.0;  // +1: focus at larger z
  double z = start + probe_um;
  std::vector<ZGSample> history;
  nlohmann::json trace = nlohmann::json::array();
  int it = 0, still = 0;
  for (; it < max_iter; ++it) {
    const Frame f = b.At(z);
    auto g = ComputeGradientFeature(f.image, {}, b.gopt);
    if (!g.ok()) break;
    const double gpp = g->g_per_pixel;
    history.push_back({z, gpp});
    double v = 0;
    if (law == "analytic") {
      // eq. 4.31 with L_G = k ∂G/∂σ (4.25), σ from the Fourier estimate.
      auto s = EstimateBlurWithBias(*ref, f.image, bias);
      const double sigma = s.ok() ? std::max(s->sigma_px, 0.3) : 0.3;
      const double lg = AnalyticJacobianFromSigma(*g, sigma, -side * slope) / g->pixel_count;
      v = lg * side > 0 ? -lambda * (gpp - g_star) / lg : side * max_step;
    } else if (law == "rational") {
      // §4.2.4.3: a few fixed steps, then L_app from eq. 4.40–4.42 on the history.
      if (history.size() < 4) {
        v = side * 30;
      } else {
        RationalFitOptions ro;
        ro.form = RationalForm::kInverseQuadratic;
        ro.tikhonov_lambda = 1e-6;
        auto lg = RationalJacobian(history, z, ro);
        v = lg.ok() && *lg * side > 0 ? -lambda * (gpp - g_star) / *lg : side * 30;
      }
    } else {
      // eq. 4.50: v = −λ L_σ⁻¹ σ, L_σ = ∂σ/∂z = −side · slope.
      auto s = EstimateBlurWithBias(*ref, f.image, bias);
      const double sigma = s.ok() ? s->sigma_px : 0.0;
      v = side * lambda * sigma / slope;
    }
    v = std::clamp(v, -max_step, max_step);
    trace.push_back({{"z_um", z}, {"G_per_pixel", gpp}, {"v_um_per_iter", v}});
    z += v;
    still = std::abs(v) < 0.5 ? still + 1 : 0;
    if (still >= 3) {
      ++it;
      break;
    }
  }
  return {{"law", law}, {"start_um", start}, {"side_found", side > 0 ? "below_focus" : "above_focus"},
          {"probe_frames", 2}, {"final_error_um", std::abs(z)},
          {"final_z_um", z}, {"iterations", it}, {"trace", trace}};
}

int RunBenchDfd(int argc, char** argv) {
  CLI::App app{"dfd benchmark: G + Jacobian cost, Fourier sigma cost, depth RMSE, z-only servo."};
  bool smoke = false, json = false;
  std::string scenario = "thesis-sem-1000x";
  app.add_flag("--smoke", smoke, "a run of a few seconds (fewer frames, smaller renders)");
  app.add_flag("--json", json, "print JSON");
  app.add_option("--scenario", scenario, "scenario for the depth and servo figures");
  CLI11_PARSE(app, argc, argv);
  try {
    Bench b;
    b.sc = sim::LoadScenario(scenario);
    b.col = b.sc.column;
    b.scope.emplace(b.sc);
    b.gopt.prefilter.filter = PreFilter::kNone;
    nlohmann::json out;
    out["scenario"] = scenario;
    out["smoke"] = smoke;
    const auto t0 = Clock::now();
    nlohmann::json timing = Timing(b, smoke ? 20 : 200);
    out["gradient_jacobian_ms"] = timing["gradient_jacobian_ms"];
    out["fourier_sigma_ms"] = timing["fourier_sigma_ms"];
    out["timing"] = timing;
    // Depth and servo figures (3×3 median before G, as in §4.2.3).
    b.gopt.prefilter.filter = PreFilter::kMedian3;
    if (smoke) b.col.width = b.col.height = 256;
    out["depth_of_field_um"] = b.scope->DepthOfFieldUm(b.col);  // yardstick only
    b.LearnBlur();
    out["uses_truth"] = nlohmann::json::array();
    out["learned_optics"] = {{"slope_px_per_um", b.learned->slope_px_per_um},
                             {"slope_std_px_per_um", b.learned->slope_std_px_per_um},
                             {"depth_of_field_um", b.learned->depth_of_field_um},
                             {"aperture_radius_um", b.learned->aperture_radius_um},
                             {"aperture_radius_std_um", b.learned->aperture_radius_std_um},
                             {"true_aperture_radius_um", b.sc.physics.aperture_radius_um},
                             {"focus_z_um", b.learned->focus_z_um},
                             {"g_peak_offset_um", b.learned->g_peak_offset_um},
                             {"sweep_frames", 33}};
    out["depth_rmse_um"] = DepthRmse(b, smoke ? 20 : 5, smoke ? 8 : 80);
    out["z_servo"] = nlohmann::json::array();
    for (const char* law : {"analytic", "rational", "fourier"}) {
      out["z_servo"].push_back(ZServo(b, law, smoke ? 6 : 40));
    }
    out["wall_s"] = std::chrono::duration<double>(Clock::now() - t0).count();
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      std::printf("G + analytic Jacobian: %.3f ms (median3 prefilter %.3f ms); Fourier sigma: %.3f ms\n",
                  timing["gradient_jacobian_ms"].get<double>(),
                  timing["gradient_jacobian_median3_ms"].get<double>(),
                  timing["fourier_sigma_ms"].get<double>());
      const auto& d = out["depth_rmse_um"];
      std::printf("depth RMSE (um): sigma %.2f  gradient %.2f  particle filter %.2f  (sigma, beam-cone model %.2f)\n",
                  d["sigma"].get<double>(), d["gradient"].get<double>(), d["particle_filter"].get<double>(),
                  d["sigma_beam_cone_model"].get<double>());
      for (const auto& s : out["z_servo"]) {
        std::printf("z servo %-9s final error %.2f um after %d iterations\n",
                    s["law"].get<std::string>().c_str(), s["final_error_um"].get<double>(),
                    s["iterations"].get<int>());
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs bench dfd: " << e.what() << "\n";
    return 2;
  }
}

SEMVS_CLI_COMMAND("bench dfd", "dfd figures: G/Jacobian and sigma cost, depth RMSE, z servo", RunBenchDfd);

}  // namespace
}  // namespace semvs::dfd
