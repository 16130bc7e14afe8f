// `semvs bench track`: per-frame cost (128 and 256 px templates, sRt) of the
// three methods and of ViSP 3.5's inverse-compositional SSD/ZNCC trackers on
// the same sequence; frames tracked until loss and the pose/depth RMSE on a
// blurred fast-scan (noisy) sequence like the thesis's Fig. 7.5-7.7.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <iostream>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "tools/sim_run.h"

#ifdef SEMVS_HAVE_VISP
#include "tools/visp_peer.h"
#endif

namespace semvs::tracker {
namespace {

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

struct MethodFigures {
  std::string name;
  double ms_128 = NAN, ms_256 = NAN;
  int frames_tracked = 0, frames_total = 0;
};

#ifdef SEMVS_HAVE_VISP
visp_peer::Run RunVisp(visp_peer::Tracker which, const simrun::Sequence& seq, int roi_size, double loss_px) {
  std::vector<cv::Mat> frames;
  for (const auto& f : seq.frames) frames.push_back(f.frame.image);
  const cv::Mat& ref = frames.front();
  const cv::Rect roi((ref.cols - roi_size) / 2, (ref.rows - roi_size) / 2, roi_size, roi_size);
  const Eigen::Vector2d c_ref(roi.x + (roi_size - 1) * 0.5, roi.y + (roi_size - 1) * 0.5);
  const Pose6 q_ref = *seq.frames.front().frame.stage_pose;
  return visp_peer::TrackSequence(
      which, frames, roi,
      [&](int k, double* u, double* v) {
        const Eigen::Vector2d t = simrun::TruthCentre(seq, c_ref, q_ref, *seq.frames[k].frame.stage_pose);
        *u = t.x();
        *v = t.y();
      },
      loss_px);
}
#endif

// The three sequences of the bench: timing (medium scan, the thesis's 4-DoF
// motion), fast (noisy scenario, fast scan, same motion: Fig. 7.5-7.7) and
// blur (z swinging through four depths of field, issue 16).
struct BenchSequences {
  simrun::SequenceOptions timing_opt, fast_opt, blur_opt;
  simrun::Sequence timing, fast, blur;
  int blur_frames = 0;
};

simrun::Sequence Render(const std::string& motion_name, int frames, double frame_time_s,
                        const simrun::SequenceOptions& opt) {
  auto motion = simrun::MotionPreset(motion_name, frames, frame_time_s);
  SEMVS_THROW_UNLESS(motion.ok(), motion.status().message());
  auto seq = simrun::RenderSequence(*motion, opt);
  SEMVS_THROW_UNLESS(seq.ok(), seq.status().message());
  return std::move(seq).value();
}

BenchSequences RenderBenchSequences(int frames, bool smoke, double fast_dwell_us, double blur_dwell_us) {
  BenchSequences b;
  b.timing_opt.scenario = "thesis-sem-1000x";
  b.timing_opt.depth_sweep = false;
  const sim::Scenario sc = sim::LoadScenario(b.timing_opt.scenario);
  b.timing = Render("thesis-4dof", frames, sc.column.FrameTimeS(), b.timing_opt);
  b.fast_opt.scenario = "thesis-sem-noisy";
  b.fast_opt.dwell_us = fast_dwell_us;
  b.fast_opt.seed = 2;
  if (smoke) b.fast_opt.sweep_step_um = 25;
  sim::Scenario sc_fast = sim::LoadScenario(b.fast_opt.scenario);
  sc_fast.column.dwell_time_us = fast_dwell_us;
  b.fast = Render("thesis-4dof", smoke ? frames : 2 * frames, sc_fast.column.FrameTimeS(), b.fast_opt);
  b.blur_frames = smoke ? 12 : 40;
  b.blur_opt = b.fast_opt;
  b.blur_opt.seed = 5;
  b.blur_opt.dwell_us = blur_dwell_us;
  b.blur = Render("blur-swing", b.blur_frames, sc_fast.column.FrameTimeS(), b.blur_opt);
  return b;
}

// One method's cost at 128 and 256 px (timing sequence) and its frames
// tracked on the fast sequence; `rmse` gets the defocus-aware method's figures.
MethodFigures MeasureMethod(Method m, const BenchSequences& b, nlohmann::json* rmse) {
  MethodFigures f;
  f.name = ToString(m);
  for (int size : {128, 256}) {
    simrun::RunOptions ro;
    ro.session = simrun::SessionOptionsFor(b.timing, m, WarpKind::kRigid);
    ro.session.depth_source = DepthSource::kNone;
    ro.roi_size_px = size;
    ro.train_depth = false;
    auto rep = simrun::RunTracking(b.timing, ro);
    SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
    (size == 128 ? f.ms_128 : f.ms_256) = rep->ms_per_frame_tracker;
  }
  simrun::RunOptions ro;
  ro.session = simrun::SessionOptionsFor(b.fast, m, WarpKind::kRigid);
  ro.session.depth_source = DepthSource::kParticleFilter;
  ro.roi_size_px = 128;
  auto rep = simrun::RunTracking(b.fast, ro);
  SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
  f.frames_tracked = rep->frames_tracked;
  f.frames_total = rep->frames_total;
  if (m == Method::kDefocus) {
    *rmse = {{"x_um", Num(rep->rmse_x_um)}, {"y_um", Num(rep->rmse_y_um)}, {"rz_deg", Num(rep->rmse_rz_deg)},
             {"z_um_sigma", Num(rep->rmse_z_sigma_um)}, {"z_um_gradient", Num(rep->rmse_z_gradient_um)},
             {"z_um_particle_filter", Num(rep->rmse_z_pf_um)}, {"frames", rep->n_rmse},
             {"depth_model", rep->depth_message}};
  }
  return f;
}

// The thesis's setting (§7.3): plain KLT-style trackers, no pyramid, no
// motion prediction, no re-acquisition.
Result<simrun::RunReport> RunPlain(const simrun::Sequence& seq, Method m) {
  simrun::RunOptions ro;
  ro.session = simrun::SessionOptionsFor(seq, m, WarpKind::kRigid);
  ro.session.depth_source = DepthSource::kNone;
  ro.session.tracker.pyramid_levels = 1;
  ro.session.tracker.predict_motion = false;
  ro.session.tracker.reacquire = false;
  ro.train_depth = false;
  return simrun::RunTracking(seq, ro);
}

// The plain trackers on the fast sequence: frames tracked and mean quality.
nlohmann::json PlainOnFastScan(const simrun::Sequence& fast) {
  nlohmann::json plain = nlohmann::json::array();
  for (Method m : {Method::kSsd, Method::kZncc, Method::kDefocus}) {
    auto rep = RunPlain(fast, m);
    SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
    double qsum = 0;
    int qn = 0;
    for (const auto& r : rep->frames)
      if (r.est.track.state.status == TrackStatus::kOk) qsum += r.est.track.quality, ++qn;
    plain.push_back({{"name", ToString(m)}, {"frames_tracked", rep->frames_tracked},
                     {"frames_total", rep->frames_total}, {"lost_flagged", rep->lost_frames.size()},
                     {"mean_quality", qn ? qsum / qn : 0.0}});
  }
  return plain;
}

// Issue 16: changing blur (Fig. 7.5-7.7), the plain trackers; the
// defocus-aware one models the blur.
nlohmann::json PlainOnBlurSwing(const simrun::Sequence& blurseq) {
  nlohmann::json blur = nlohmann::json::array();
  for (Method m : {Method::kSsd, Method::kZncc, Method::kDefocus}) {
    auto rep = RunPlain(blurseq, m);
    SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
    double worst_px = 0;
    for (const auto& r : rep->frames) worst_px = std::max(worst_px, r.centre_error_px);
    blur.push_back({{"name", ToString(m)}, {"frames_tracked", rep->frames_tracked},
                    {"frames_total", rep->frames_total}, {"lost_flagged", rep->lost_frames.size()},
                    {"first_lost", rep->lost_frames.empty() ? -1 : rep->lost_frames.front()},
                    {"max_centre_error_px", Num(worst_px)}});
  }
  return blur;
}

// ViSP 3.5's inverse-compositional trackers on the same sequences (none without ViSP).
std::vector<MethodFigures> MeasureVisp(const BenchSequences& b) {
  std::vector<MethodFigures> visp;
#ifdef SEMVS_HAVE_VISP
  for (auto which : {visp_peer::Tracker::kSsdInverseCompositional, visp_peer::Tracker::kZnccInverseCompositional}) {
    MethodFigures f;
    f.name = visp_peer::Name(which);
    f.ms_128 = RunVisp(which, b.timing, 128, 3).ms_per_frame;
    f.ms_256 = RunVisp(which, b.timing, 256, 3).ms_per_frame;
    f.frames_tracked = RunVisp(which, b.fast, 128, 3).frames_tracked;
    f.frames_total = static_cast<int>(b.fast.frames.size());
    visp.push_back(f);
  }
#else
  (void)b;
#endif
  return visp;
}

nlohmann::json FiguresJson(const std::vector<MethodFigures>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& f : v)
    a.push_back({{"name", f.name}, {"warp", "srt"}, {"ms_per_frame_128", Num(f.ms_128)},
                 {"ms_per_frame_256", Num(f.ms_256)}, {"frames_tracked", f.frames_tracked},
                 {"frames_total", f.frames_total}});
  return a;
}

struct BenchFigures {
  std::vector<MethodFigures> methods, visp;
  nlohmann::json rmse, plain, blur;
};

nlohmann::json BenchJson(bool smoke, const BenchSequences& b, const BenchFigures& f) {
  return {
      {"bench", "track"},
      {"smoke", smoke},
      {"timing_sequence", {{"scenario", b.timing_opt.scenario}, {"frames", b.timing.frames.size()},
                           {"dwell_us", b.timing.column.dwell_time_us}, {"width", b.timing.column.width}}},
      {"fast_sequence", {{"scenario", b.fast_opt.scenario}, {"frames", b.fast.frames.size()},
                         {"dwell_us", b.fast.column.dwell_time_us}, {"motion", "thesis-4dof"},
                         {"loss", "flagged lost or template centre > 3 px from the truth"}}},
      {"methods", FiguresJson(f.methods)},
      {"visp", FiguresJson(f.visp)},
#ifdef SEMVS_HAVE_VISP
      {"visp_available", true},
#else
      {"visp_available", false},
#endif
      {"rmse", f.rmse},
      {"plain_no_pyramid_no_reacquire", f.plain},
      {"blur_sequence", {{"scenario", b.blur_opt.scenario}, {"motion", "blur-swing"}, {"frames", b.blur_frames},
                         {"dwell_us", b.blur.column.dwell_time_us},
                         {"z_range_um", {-200, 0}}, {"setting", "plain: one level, no prediction, no re-acquisition"},
                         {"loss", "flagged lost or template centre > 3 px from the truth"},
                         {"methods", f.blur}}}};
}

void PrintBench(const BenchFigures& f) {
  std::printf("%-44s %10s %10s %8s\n", "method (sRt)", "ms@128", "ms@256", "tracked");
  for (const auto* v : {&f.methods, &f.visp})
    for (const auto& m : *v)
      std::printf("%-44s %10.3f %10.3f %4d/%d\n", m.name.c_str(), m.ms_128, m.ms_256, m.frames_tracked,
                  m.frames_total);
  std::cout << "rmse (defocus-aware, fast scan): " << f.rmse.dump() << "\n";
  std::cout << "plain (no pyramid, no re-acquisition): " << f.plain.dump() << "\n";
  std::cout << "blur sequence (z through 4 depths of field, plain): " << f.blur.dump() << "\n";
}

int RunBenchTrack(int argc, char** argv) {
  CLI::App app{"Tracker benchmark: per-frame cost, frames tracked until loss, pose/depth RMSE."};
  bool json = false, smoke = false;
  int frames = 0;
  double fast_dwell_us = 0.5;
  // Issue 16: the blur sequence's dwell. The thesis's regime (Fig. 7.5-7.7:
  // plain SSD / ZNCC lose lock where the defocus-aware tracker holds) needs
  // blur *and* noise: measured over the 40-frame sequence, at 0.5 us all
  // three hold; at 0.15 us SSD loses; at 0.1 us SSD and ZNCC both lose
  // (docs/tracker.md "Changing blur").
  double blur_dwell_us = 0.1;
  app.add_flag("--json", json, "JSON output");
  app.add_flag("--smoke", smoke, "a run of a few seconds");
  app.add_option("--frames", frames, "frames per sequence (default 80, smoke 8)");
  app.add_option("--fast-dwell-us", fast_dwell_us, "dwell of the fast-scan sequence (us)");
  app.add_option("--blur-dwell-us", blur_dwell_us, "dwell of the changing-blur sequence (us)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (frames <= 0) frames = smoke ? 8 : 80;
    SEMVS_THROW_UNLESS(fast_dwell_us > 0, "--fast-dwell-us must be > 0");
    SEMVS_THROW_UNLESS(blur_dwell_us > 0 && std::isfinite(blur_dwell_us), "--blur-dwell-us must be > 0");
    const BenchSequences b = RenderBenchSequences(frames, smoke, fast_dwell_us, blur_dwell_us);
    BenchFigures f;
    for (Method m : {Method::kSsd, Method::kZncc, Method::kDefocus}) f.methods.push_back(MeasureMethod(m, b, &f.rmse));
    f.plain = PlainOnFastScan(b.fast);
    f.blur = PlainOnBlurSwing(b.blur);
    f.visp = MeasureVisp(b);
    if (json) {
      std::cout << BenchJson(smoke, b, f).dump(2) << "\n";
    } else {
      PrintBench(f);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs bench track: " << e.what() << "\n";
    return 2;
  }
}

}  // namespace

SEMVS_CLI_COMMAND("bench track", "tracker benchmark (per-frame cost, loss, RMSE; ViSP side by side)",
                  RunBenchTrack);

}  // namespace semvs::tracker
