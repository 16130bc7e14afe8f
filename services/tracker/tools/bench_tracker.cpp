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
    // Timing sequence: medium scan, the thesis's 4-DoF motion.
    simrun::SequenceOptions timing_opt;
    timing_opt.scenario = "thesis-sem-1000x";
    timing_opt.depth_sweep = false;
    sim::Scenario sc = sim::LoadScenario(timing_opt.scenario);
    auto motion = simrun::MotionPreset("thesis-4dof", frames, sc.column.FrameTimeS());
    SEMVS_THROW_UNLESS(motion.ok(), motion.status().message());
    auto timing = simrun::RenderSequence(*motion, timing_opt);
    SEMVS_THROW_UNLESS(timing.ok(), timing.status().message());
    // Robustness sequence: noisy scenario, fast scan, same motion (Fig. 7.5-7.7).
    simrun::SequenceOptions fast_opt;
    fast_opt.scenario = "thesis-sem-noisy";
    fast_opt.dwell_us = fast_dwell_us;
    fast_opt.seed = 2;
    if (smoke) fast_opt.sweep_step_um = 25;
    sim::Scenario sc_fast = sim::LoadScenario(fast_opt.scenario);
    sc_fast.column.dwell_time_us = fast_dwell_us;
    auto motion_fast = simrun::MotionPreset("thesis-4dof", smoke ? frames : 2 * frames, sc_fast.column.FrameTimeS());
    SEMVS_THROW_UNLESS(motion_fast.ok(), motion_fast.status().message());
    auto fast = simrun::RenderSequence(*motion_fast, fast_opt);
    SEMVS_THROW_UNLESS(fast.ok(), fast.status().message());

    std::vector<MethodFigures> methods;
    nlohmann::json rmse;
    for (Method m : {Method::kSsd, Method::kZncc, Method::kDefocus}) {
      MethodFigures f;
      f.name = ToString(m);
      for (int size : {128, 256}) {
        simrun::RunOptions ro;
        ro.session = simrun::SessionOptionsFor(*timing, m, WarpKind::kRigid);
        ro.session.depth_source = DepthSource::kNone;
        ro.roi_size_px = size;
        ro.train_depth = false;
        auto rep = simrun::RunTracking(*timing, ro);
        SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
        (size == 128 ? f.ms_128 : f.ms_256) = rep->ms_per_frame_tracker;
      }
      simrun::RunOptions ro;
      ro.session = simrun::SessionOptionsFor(*fast, m, WarpKind::kRigid);
      ro.session.depth_source = DepthSource::kParticleFilter;
      ro.roi_size_px = 128;
      auto rep = simrun::RunTracking(*fast, ro);
      SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
      f.frames_tracked = rep->frames_tracked;
      f.frames_total = rep->frames_total;
      if (m == Method::kDefocus) {
        rmse = {{"x_um", Num(rep->rmse_x_um)}, {"y_um", Num(rep->rmse_y_um)}, {"rz_deg", Num(rep->rmse_rz_deg)},
                {"z_um_sigma", Num(rep->rmse_z_sigma_um)}, {"z_um_gradient", Num(rep->rmse_z_gradient_um)},
                {"z_um_particle_filter", Num(rep->rmse_z_pf_um)}, {"frames", rep->n_rmse},
                {"depth_model", rep->depth_message}};
      }
      methods.push_back(f);
    }
    // The thesis's setting (§7.3): plain KLT-style trackers, no pyramid, no
    // motion prediction, no re-acquisition, on the same fast-scan sequence.
    nlohmann::json plain = nlohmann::json::array();
    for (Method m : {Method::kSsd, Method::kZncc, Method::kDefocus}) {
      simrun::RunOptions ro;
      ro.session = simrun::SessionOptionsFor(*fast, m, WarpKind::kRigid);
      ro.session.depth_source = DepthSource::kNone;
      ro.session.tracker.pyramid_levels = 1;
      ro.session.tracker.predict_motion = false;
      ro.session.tracker.reacquire = false;
      ro.train_depth = false;
      auto rep = simrun::RunTracking(*fast, ro);
      SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
      double qsum = 0;
      int qn = 0;
      for (const auto& r : rep->frames)
        if (r.est.track.state.status == TrackStatus::kOk) qsum += r.est.track.quality, ++qn;
      plain.push_back({{"name", ToString(m)}, {"frames_tracked", rep->frames_tracked},
                       {"frames_total", rep->frames_total}, {"lost_flagged", rep->lost_frames.size()},
                       {"mean_quality", qn ? qsum / qn : 0.0}});
    }
    // Issue 16: changing blur (Fig. 7.5-7.7). z swings through four depths
    // of field three times while x, y, rz move; fast scan; the plain
    // trackers of the thesis's comparison (one level, no prediction, no
    // re-acquisition); the defocus-aware one models the blur.
    nlohmann::json blur = nlohmann::json::array();
    const int blur_frames = smoke ? 12 : 40;
    simrun::SequenceOptions blur_opt = fast_opt;
    blur_opt.seed = 5;
    blur_opt.dwell_us = blur_dwell_us;
    auto motion_blur = simrun::MotionPreset("blur-swing", blur_frames, sc_fast.column.FrameTimeS());
    SEMVS_THROW_UNLESS(motion_blur.ok(), motion_blur.status().message());
    auto blurseq = simrun::RenderSequence(*motion_blur, blur_opt);
    SEMVS_THROW_UNLESS(blurseq.ok(), blurseq.status().message());
    for (Method m : {Method::kSsd, Method::kZncc, Method::kDefocus}) {
      simrun::RunOptions ro;
      ro.session = simrun::SessionOptionsFor(*blurseq, m, WarpKind::kRigid);
      ro.session.depth_source = DepthSource::kNone;
      ro.session.tracker.pyramid_levels = 1;
      ro.session.tracker.predict_motion = false;
      ro.session.tracker.reacquire = false;
      ro.train_depth = false;
      auto rep = simrun::RunTracking(*blurseq, ro);
      SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
      double worst_px = 0;
      for (const auto& r : rep->frames) worst_px = std::max(worst_px, r.centre_error_px);
      blur.push_back({{"name", ToString(m)}, {"frames_tracked", rep->frames_tracked},
                      {"frames_total", rep->frames_total}, {"lost_flagged", rep->lost_frames.size()},
                      {"first_lost", rep->lost_frames.empty() ? -1 : rep->lost_frames.front()},
                      {"max_centre_error_px", Num(worst_px)}});
    }
    std::vector<MethodFigures> visp;
#ifdef SEMVS_HAVE_VISP
    {
      for (auto which : {visp_peer::Tracker::kSsdInverseCompositional, visp_peer::Tracker::kZnccInverseCompositional}) {
        MethodFigures f;
        f.name = visp_peer::Name(which);
        f.ms_128 = RunVisp(which, *timing, 128, 3).ms_per_frame;
        f.ms_256 = RunVisp(which, *timing, 256, 3).ms_per_frame;
        f.frames_tracked = RunVisp(which, *fast, 128, 3).frames_tracked;
        f.frames_total = static_cast<int>(fast->frames.size());
        visp.push_back(f);
      }
    }
#endif
    auto to_json = [](const std::vector<MethodFigures>& v) {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& f : v)
        a.push_back({{"name", f.name}, {"warp", "srt"}, {"ms_per_frame_128", Num(f.ms_128)},
                     {"ms_per_frame_256", Num(f.ms_256)}, {"frames_tracked", f.frames_tracked},
                     {"frames_total", f.frames_total}});
      return a;
    };
    nlohmann::json out{
        {"bench", "track"},
        {"smoke", smoke},
        {"timing_sequence", {{"scenario", timing_opt.scenario}, {"frames", timing->frames.size()},
                             {"dwell_us", timing->column.dwell_time_us}, {"width", timing->column.width}}},
        {"fast_sequence", {{"scenario", fast_opt.scenario}, {"frames", fast->frames.size()},
                           {"dwell_us", fast->column.dwell_time_us}, {"motion", "thesis-4dof"},
                           {"loss", "flagged lost or template centre > 3 px from the truth"}}},
        {"methods", to_json(methods)},
        {"visp", to_json(visp)},
#ifdef SEMVS_HAVE_VISP
        {"visp_available", true},
#else
        {"visp_available", false},
#endif
        {"rmse", rmse},
        {"plain_no_pyramid_no_reacquire", plain},
        {"blur_sequence", {{"scenario", blur_opt.scenario}, {"motion", "blur-swing"}, {"frames", blur_frames},
                           {"dwell_us", blurseq->column.dwell_time_us},
                           {"z_range_um", {-200, 0}}, {"setting", "plain: one level, no prediction, no re-acquisition"},
                           {"loss", "flagged lost or template centre > 3 px from the truth"},
                           {"methods", blur}}}};
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      std::printf("%-44s %10s %10s %8s\n", "method (sRt)", "ms@128", "ms@256", "tracked");
      for (const auto* v : {&methods, &visp})
        for (const auto& f : *v)
          std::printf("%-44s %10.3f %10.3f %4d/%d\n", f.name.c_str(), f.ms_128, f.ms_256, f.frames_tracked,
                      f.frames_total);
      std::cout << "rmse (defocus-aware, fast scan): " << rmse.dump() << "\n";
      std::cout << "plain (no pyramid, no re-acquisition): " << plain.dump() << "\n";
      std::cout << "blur sequence (z through 4 depths of field, plain): " << blur.dump() << "\n";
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
