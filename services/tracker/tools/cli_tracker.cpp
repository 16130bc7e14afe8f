// `semvs track`: a simulated 4-DoF tracking run (thesis §7.5) or a real image
// sequence, offline (no DDS).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "semvs/cli/command.h"
#include "semvs/common/check.h"
#include "semvs/common/image_file.h"
#include "tools/sim_run.h"

namespace semvs::tracker {
namespace {

nlohmann::json PoseJson(const Pose6& p) {
  return {{"x_um", p.x_um}, {"y_um", p.y_um}, {"z_um", p.z_um},
          {"rx_deg", p.rx_rad * kRadToDeg}, {"ry_deg", p.ry_rad * kRadToDeg}, {"rz_deg", p.rz_rad * kRadToDeg}};
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

Result<DepthSource> ParseDepth(const std::string& s) {
  if (s == "none") return DepthSource::kNone;
  if (s == "sigma") return DepthSource::kSigma;
  if (s == "gradient") return DepthSource::kGradient;
  if (s == "particle_filter" || s == "pf") return DepthSource::kParticleFilter;
  return InvalidInput("unknown depth source '" + s + "' (none | sigma | gradient | particle_filter)");
}

int TrackImages(const std::string& dir, const std::string& roi_text, double pixel_size_um,
                const SessionOptions& base, bool json) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".jpg" || ext == ".bmp" || ext == ".pgm")
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  SEMVS_THROW_UNLESS(files.size() >= 2, "need at least 2 images in '" << dir << "'");
  Frame ref;
  Result<cv::Mat> first = ReadImageFile(files[0].string(), cv::IMREAD_UNCHANGED);
  SEMVS_THROW_UNLESS(first.ok(), first.status().message());
  ref.image = std::move(*first);
  if (ref.image.channels() == 3) cv::cvtColor(ref.image, ref.image, cv::COLOR_BGR2GRAY);
  cv::Rect roi;
  if (roi_text.empty()) {
    const int s = std::min({128, ref.image.cols, ref.image.rows});
    roi = {(ref.image.cols - s) / 2, (ref.image.rows - s) / 2, s, s};
  } else {
    int x, y, w, h;
    SEMVS_THROW_UNLESS(std::sscanf(roi_text.c_str(), "%d,%d,%d,%d", &x, &y, &w, &h) == 4,
                       "--roi must be x,y,w,h");
    roi = {x, y, w, h};
  }
  SessionOptions so = base;
  so.intrinsics = {ProjectionModel::kParallel, 1 / pixel_size_um, 1 / pixel_size_um,
                   (ref.image.cols - 1) * 0.5, (ref.image.rows - 1) * 0.5};
  so.depth_source = DepthSource::kNone;
  auto session = TrackingSession::Create(ref, roi, so);
  SEMVS_THROW_UNLESS(session.ok(), session.status().ToString());
  TrackingSession ts = std::move(session).value();
  nlohmann::json frames = nlohmann::json::array();
  int lost = 0;
  for (size_t k = 0; k < files.size(); ++k) {
    Frame f;
    f.seq = k;
    Result<cv::Mat> read = ReadImageFile(files[k].string(), cv::IMREAD_UNCHANGED);
    if (!read.ok()) {
      std::cerr << "skipping " << read.status().message() << "\n";
      continue;
    }
    f.image = std::move(*read);
    if (f.image.channels() == 3) cv::cvtColor(f.image, f.image, cv::COLOR_BGR2GRAY);
    const FrameEstimate e = ts.Step(f);
    const bool ok = e.track.state.status == TrackStatus::kOk;
    lost += !ok;
    const auto t = e.track.state.warp.translation();
    if (json) {
      frames.push_back({{"index", k}, {"file", files[k].filename().string()}, {"status", ok ? "ok" : "lost"},
                        {"quality", e.track.quality}, {"sigma_px", e.track.sigma_px},
                        {"centre_px", {t.x(), t.y()}}, {"rotation_deg", e.track.state.warp.rotation_rad() * kRadToDeg},
                        {"pose", PoseJson(e.stage_pose)}, {"time_ms", e.time_ms}});
    } else {
      std::printf("%4zu %-5s q=%.3f sigma=%.2f centre=(%.2f, %.2f) rot=%.3f deg  %s\n", k, ok ? "ok" : "LOST",
                  e.track.quality, e.track.sigma_px, t.x(), t.y(), e.track.state.warp.rotation_rad() * kRadToDeg,
                  e.track.why_lost.c_str());
    }
  }
  if (json) std::cout << nlohmann::json{{"frames", frames}, {"lost", lost}}.dump(2) << "\n";
  return 0;
}

// The command line of `semvs track`.
struct TrackArgs {
  std::string scenario = "thesis-sem-1000x", motion_file, preset, method_s = "defocus", warp_s = "srt";
  std::string depth_s = "particle_filter", images, roi_text;
  int frames = 100, roi_size = 128;
  double dwell_us = 0, pixel_size_um = 1;
  uint64_t seed = 1;
  bool json = false;
};

void AddTrackOptions(CLI::App& app, TrackArgs* a) {
  app.add_option("--scenario", a->scenario, "scenario name or .yaml path");
  auto* mf =
      app.add_option("--motion", a->motion_file, "CSV motion file: t_s,x_um,y_um,z_um,rz_deg (offsets from the goal)");
  app.add_option("--motion-preset", a->preset, "thesis-4dof | fast | xy | static (default thesis-4dof)")->excludes(mf);
  app.add_option("--frames", a->frames, "frames of a preset motion");
  app.add_option("--method", a->method_s, "ssd | zncc | defocus");
  app.add_option("--warp", a->warp_s, "translation | srt | srt-scale | affine | homography");
  app.add_option("--depth", a->depth_s, "depth fused into the pose: none | sigma | gradient | particle_filter");
  app.add_option("--dwell-us", a->dwell_us, "scan speed: dwell per pixel (us), default the scenario's");
  app.add_option("--roi-size", a->roi_size, "template size (px), centred in the first frame");
  app.add_option("--seed", a->seed, "noise seed");
  app.add_option("--images", a->images, "track a real image sequence in this folder (sorted by name)");
  app.add_option("--roi", a->roi_text, "with --images: template x,y,w,h (default a centred 128x128)");
  app.add_option("--pixel-size-um", a->pixel_size_um, "with --images: pixel size on the sample");
  app.add_flag("--json", a->json, "JSON output");
}

// The rendered sequence of the scenario along the motion (file or preset).
simrun::Sequence RenderTrackSequence(const TrackArgs& a, DepthSource depth) {
  simrun::SequenceOptions seq_opt;
  seq_opt.scenario = a.scenario;
  seq_opt.dwell_us = a.dwell_us;
  seq_opt.seed = a.seed;
  seq_opt.depth_sweep = depth != DepthSource::kNone;
  // Frame time first (the motion is sampled per frame).
  sim::Scenario sc = sim::LoadScenario(a.scenario);
  if (a.dwell_us > 0) sc.column.dwell_time_us = a.dwell_us;
  std::string why;
  SEMVS_THROW_UNLESS(sc.column.IsValid(&why), why);
  auto motion = a.motion_file.empty()
                    ? simrun::MotionPreset(a.preset.empty() ? "thesis-4dof" : a.preset, a.frames, sc.column.FrameTimeS())
                    : simrun::LoadMotionFile(a.motion_file);
  SEMVS_THROW_UNLESS(motion.ok(), motion.status().message());
  auto seq = simrun::RenderSequence(*motion, seq_opt);
  SEMVS_THROW_UNLESS(seq.ok(), seq.status().message());
  return std::move(seq).value();
}

// One frame of the run: status, quality, truth and, when tracked, the estimate, its std and error.
nlohmann::json FrameJson(const simrun::FrameRecord& r) {
  const bool ok = r.est.track.state.status == TrackStatus::kOk;
  nlohmann::json j{{"index", r.index}, {"t_s", r.t_s}, {"status", ok ? "ok" : "lost"},
                   {"quality", r.est.track.quality}, {"sigma_px", r.est.track.sigma_px},
                   {"centre_error_px", Num(r.centre_error_px)}, {"truth", PoseJson(r.truth)},
                   {"time_ms", r.est.time_ms}};
  if (ok && r.est.pose_valid) {
    j["estimate"] = PoseJson(r.est.stage_pose);
    j["std"] = {{"x_um", Num(r.est.stage_std(0))}, {"y_um", Num(r.est.stage_std(1))},
                {"z_um", Num(r.est.stage_std(2))}, {"rz_deg", Num(r.est.stage_std(5) * kRadToDeg)}};
    j["error"] = {{"x_um", r.est.stage_pose.x_um - r.truth.x_um},
                  {"y_um", r.est.stage_pose.y_um - r.truth.y_um},
                  {"rz_deg", (r.est.stage_pose.rz_rad - r.truth.rz_rad) * kRadToDeg}};
    j["z_sigma_um"] = r.est.z_sigma_um ? Num(*r.est.z_sigma_um) : nullptr;
    j["z_gradient_um"] = r.est.z_gradient_um ? Num(*r.est.z_gradient_um) : nullptr;
    j["z_particle_filter_um"] = r.est.z_particle_filter_um ? Num(*r.est.z_particle_filter_um) : nullptr;
  } else {
    j["why_lost"] = r.est.track.why_lost;
  }
  return j;
}

nlohmann::json RunJson(const TrackArgs& a, WarpKind warp, DepthSource depth, const simrun::Sequence& seq,
                       const simrun::RunReport& rep) {
  nlohmann::json fr = nlohmann::json::array();
  for (const auto& r : rep.frames) fr.push_back(FrameJson(r));
  return {{"scenario", a.scenario}, {"method", a.method_s}, {"warp", ToString(warp)},
          {"dwell_us", seq.column.dwell_time_us}, {"frames_total", rep.frames_total},
          {"frames_tracked", rep.frames_tracked}, {"lost_frames", rep.lost_frames},
          {"depth", {{"source", ToString(depth)}, {"trained", rep.depth_trained}, {"message", rep.depth_message}}},
          {"rmse", {{"x_um", Num(rep.rmse_x_um)}, {"y_um", Num(rep.rmse_y_um)},
                    {"rz_deg", Num(rep.rmse_rz_deg)}, {"z_um_sigma", Num(rep.rmse_z_sigma_um)},
                    {"z_um_gradient", Num(rep.rmse_z_gradient_um)},
                    {"z_um_particle_filter", Num(rep.rmse_z_pf_um)}}},
          {"ms_per_frame", rep.ms_per_frame}, {"ms_per_frame_tracker", rep.ms_per_frame_tracker},
          {"frames", fr}};
}

void PrintRun(const TrackArgs& a, WarpKind warp, const simrun::Sequence& seq, const simrun::RunReport& rep) {
  std::printf("# %s, %s/%s, dwell %.2f us, %d frames; depth: %s\n", a.scenario.c_str(), a.method_s.c_str(),
              ToString(warp), seq.column.dwell_time_us, rep.frames_total, rep.depth_message.c_str());
  std::printf("#  k   t_s  status    q   sigma |  x_est   y_est   z_est  rz_est |  x_true  y_true  z_true rz_true | err_px\n");
  for (const auto& r : rep.frames) {
    const bool ok = r.est.track.state.status == TrackStatus::kOk;
    const Pose6& e = r.est.stage_pose;
    std::printf("%4d %6.2f %-6s %5.3f %5.2f | %7.2f %7.2f %7.1f %7.3f | %7.2f %7.2f %7.1f %7.3f | %6.3f %s\n",
                r.index, r.t_s, ok ? "ok" : "LOST", r.est.track.quality, r.est.track.sigma_px, e.x_um, e.y_um,
                e.z_um, e.rz_rad * kRadToDeg, r.truth.x_um, r.truth.y_um, r.truth.z_um,
                r.truth.rz_rad * kRadToDeg, r.centre_error_px, ok ? "" : r.est.track.why_lost.c_str());
  }
  std::printf("# tracked %d/%d until loss, %zu frames flagged lost\n", rep.frames_tracked, rep.frames_total,
              rep.lost_frames.size());
  std::printf("# RMSE x %.3f um, y %.3f um, rz %.4f deg, z(sigma) %.2f um, z(G) %.2f um, z(PF) %.2f um\n",
              rep.rmse_x_um, rep.rmse_y_um, rep.rmse_rz_deg, rep.rmse_z_sigma_um, rep.rmse_z_gradient_um,
              rep.rmse_z_pf_um);
  std::printf("# %.3f ms/frame (tracker alone %.3f ms)\n", rep.ms_per_frame, rep.ms_per_frame_tracker);
}

int RunTrack(int argc, char** argv) {
  CLI::App app{"Track a template over a simulated 4-DoF motion (thesis §7.5) or an image sequence."};
  TrackArgs a;
  AddTrackOptions(app, &a);
  CLI11_PARSE(app, argc, argv);
  try {
    auto method = ParseMethod(a.method_s);
    SEMVS_THROW_UNLESS(method.ok(), method.status().message());
    auto warp = ParseWarpKind(a.warp_s);
    SEMVS_THROW_UNLESS(warp.ok(), warp.status().message());
    auto depth = ParseDepth(a.depth_s);
    SEMVS_THROW_UNLESS(depth.ok(), depth.status().message());
    if (!a.images.empty()) {
      SEMVS_THROW_UNLESS(a.pixel_size_um > 0, "--pixel-size-um must be > 0");
      SessionOptions so;
      so.tracker.method = *method;
      so.tracker.warp = *warp;
      return TrackImages(a.images, a.roi_text, a.pixel_size_um, so, a.json);
    }
    const simrun::Sequence seq = RenderTrackSequence(a, *depth);
    simrun::RunOptions ro;
    ro.session = simrun::SessionOptionsFor(seq, *method, *warp);
    ro.session.depth_source = *depth;
    ro.roi_size_px = a.roi_size;
    auto rep = simrun::RunTracking(seq, ro);
    SEMVS_THROW_UNLESS(rep.ok(), rep.status().message());
    if (a.json) {
      std::cout << RunJson(a, *warp, *depth, seq, *rep).dump(2) << "\n";
    } else {
      PrintRun(a, *warp, seq, *rep);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "semvs track: " << e.what() << "\n";
    return 2;
  }
}

}  // namespace

SEMVS_CLI_COMMAND("track", "track a template over a simulated 4-DoF motion or an image sequence", RunTrack);

}  // namespace semvs::tracker
