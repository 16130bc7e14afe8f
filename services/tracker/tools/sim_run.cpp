#include "tools/sim_run.h"

#include <cmath>
#include <fstream>
#include <numeric>
#include <sstream>

#include "semvs/common/check.h"

namespace semvs::tracker::simrun {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

namespace {
// Issue 16 (Fig. 7.5-7.7): z swings three times from focus to 200 um below
// it and back (four depths of field at 1000x, sigma up to ~4 px) while x, y
// and rz keep moving; the blur changes by up to ~1 px of sigma per frame at
// 40 frames.
std::vector<MotionSample> BlurSwing(int frames, double frame_time_s) {
  std::vector<MotionSample> m;
  for (int k = 0; k < frames; ++k) {
    const double s = static_cast<double>(k) / (frames - 1);
    MotionSample q;
    q.t_s = k * frame_time_s;
    q.x_um = 10 * std::sin(2 * kPi * 1.0 * s) + 6 * s;
    q.y_um = -7 * std::sin(2 * kPi * 0.8 * s + 0.3) + 7 * std::sin(0.3) + 3 * s;
    q.z_um = -200 * (0.5 - 0.5 * std::cos(2 * kPi * 3 * s));
    q.rz_rad = 2.0 * kPi / 180 * std::sin(2 * kPi * 0.9 * s);
    m.push_back(q);
  }
  return m;
}
}  // namespace

Result<std::vector<MotionSample>> MotionPreset(const std::string& name, int frames,
                                               double frame_time_s) {
  if (frames < 2 || frames > 100000) return InvalidInput("motion needs 2..100000 frames");
  if (!(frame_time_s > 0)) return InvalidInput("frame time must be > 0");
  double kxy = 1, kz = 1, krz = 1;
  if (name == "blur-swing") return BlurSwing(frames, frame_time_s);
  if (name == "thesis-4dof") {
  } else if (name == "fast") {
    kxy = 3;
    krz = 3;
  } else if (name == "xy") {
    kz = 0;
  } else if (name == "static") {
    kxy = kz = krz = 0;
  } else {
    return InvalidInput("unknown motion preset '" + name + "' (thesis-4dof | fast | xy | static | blur-swing)");
  }
  std::vector<MotionSample> m;
  for (int k = 0; k < frames; ++k) {
    const double s = static_cast<double>(k) / (frames - 1);
    MotionSample q;
    q.t_s = k * frame_time_s;
    // Sinusoids plus drifts: speeds and accelerations vary along the run (§7.5).
    q.x_um = kxy * (12 * std::sin(2 * kPi * 0.8 * s) + 8 * s * s);
    q.y_um = kxy * (-8 * std::sin(2 * kPi * 0.6 * s + 0.3) + 8 * std::sin(0.3) + 4 * s);
    // One side of focus only (§7.4.2): from the in-focus start down to -130 um and part way back.
    q.z_um = -kz * 130 * (0.5 - 0.5 * std::cos(kPi * 1.6 * s));
    q.rz_rad = krz * 2.5 * kPi / 180 * std::sin(2 * kPi * 0.7 * s);
    m.push_back(q);
  }
  return m;
}

Result<std::vector<MotionSample>> LoadMotionFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return InvalidInput("cannot open motion file '" + path + "'");
  std::vector<MotionSample> m;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (line.find_first_of("abcdfghijklmnopqrstuvwxyz_") != std::string::npos && m.empty()) continue;  // header
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    MotionSample q;
    double rz_deg = 0;
    if (!(ss >> q.t_s >> q.x_um >> q.y_um >> q.z_um >> rz_deg))
      return InvalidInput(path + ":" + std::to_string(n) + ": need t_s,x_um,y_um,z_um,rz_deg");
    q.rz_rad = rz_deg * kPi / 180;
    if (!m.empty() && !(q.t_s > m.back().t_s))
      return InvalidInput(path + ":" + std::to_string(n) + ": times must increase");
    m.push_back(q);
  }
  if (m.size() < 2) return InvalidInput(path + ": need at least 2 samples");
  return m;
}

Result<Sequence> RenderSequence(const std::vector<MotionSample>& motion, const SequenceOptions& o) {
  Sequence seq;
  try {
    seq.scenario = sim::LoadScenario(o.scenario);
  } catch (const InputError& e) {
    return InvalidInput(e.what());
  }
  seq.column = seq.scenario.column;
  if (o.dwell_us > 0) seq.column.dwell_time_us = o.dwell_us;
  std::string why;
  if (!seq.column.IsValid(&why)) return InvalidInput("column: " + why);
  if (!(o.sweep_step_um > 0)) return InvalidInput("sweep step must be > 0");
  const sim::Microscope scope(seq.scenario);
  const Pose6& goal = seq.scenario.goal_pose;
  uint64_t seed = o.seed * 1000003ull;
  for (const MotionSample& m : motion) {
    Pose6 q = goal;
    q.x_um += m.x_um;
    q.y_um += m.y_um;
    q.z_um += m.z_um;
    q.rz_rad += m.rz_rad;
    sim::SimImage img = scope.Render(q, seq.column, ++seed, m.t_s);
    img.frame.stamp_s = m.t_s;
    img.frame.seq = seq.frames.size();
    img.frame.stage_pose = q;
    seq.frames.push_back({std::move(img.frame)});
  }
  if (o.depth_sweep) {
    const double dir = o.sweep_to_um < o.sweep_from_um ? -1 : 1;
    for (double dz = o.sweep_from_um; dir * (o.sweep_to_um - dz) >= -1e-9; dz += dir * o.sweep_step_um) {
      Pose6 q = goal;
      q.z_um += dz;
      sim::SimImage img = scope.Render(q, seq.column, ++seed, 0);
      img.frame.stage_pose = q;
      seq.depth_sweep.emplace_back(q.z_um, std::move(img.frame));
    }
  }
  return seq;
}

SessionOptions SessionOptionsFor(const Sequence& seq, Method method, WarpKind warp) {
  SessionOptions s;
  s.tracker.method = method;
  s.tracker.warp = warp;
  const double p = seq.column.PixelsPerUm();
  s.intrinsics = {seq.column.projection == sim::Projection::kParallel ? ProjectionModel::kParallel
                                                                       : ProjectionModel::kPerspective,
                  p, p, (seq.column.width - 1) * 0.5, (seq.column.height - 1) * 0.5};
  s.reference_depth_um = seq.scenario.physics.nominal_wd_mm * 1000;
  if (s.intrinsics.model == ProjectionModel::kPerspective) {
    s.intrinsics.px = s.intrinsics.py = p * s.reference_depth_um;  // f = p Z at the nominal distance
  }
  s.camera_T_stage = seq.scenario.camera_T_stage;
  s.pivot_um = seq.scenario.pivot_um;
  if (!seq.depth_sweep.empty()) {
    double zmin = seq.depth_sweep.front().first, zmax = zmin;
    for (const auto& [z, f] : seq.depth_sweep) {
      zmin = std::min(zmin, z);
      zmax = std::max(zmax, z);
    }
    s.particle_filter.init_z_min_um = zmin;
    s.particle_filter.init_z_max_um = zmax;
    s.particle_filter.z_min_um = zmin;
    s.particle_filter.z_max_um = zmax;
  }
  return s;
}

Eigen::Vector2d TruthCentre(const Sequence& seq, const Eigen::Vector2d& c_ref, const Pose6& q_ref,
                            const Pose6& q) {
  const double p = seq.column.PixelsPerUm();
  const CameraIntrinsics K{ProjectionModel::kParallel, p, p, (seq.column.width - 1) * 0.5,
                           (seq.column.height - 1) * 0.5};
  const double w0 = seq.scenario.physics.nominal_wd_mm * 1000;
  const Eigen::Isometry3d o_ref = ReferenceObjectPose(c_ref, K, w0);
  const Eigen::Isometry3d o =
      ObjectPoseFromStagePose(o_ref, seq.scenario.camera_T_stage, seq.scenario.pivot_um, q_ref, q);
  return K.Project(o.translation());
}

Result<RunReport> RunTracking(const Sequence& seq, const RunOptions& options) {
  if (seq.frames.empty()) return InvalidInput("empty sequence");
  const Frame& ref = seq.frames.front().frame;
  const int s = options.roi_size_px;
  if (s < 16 || s > ref.image.cols || s > ref.image.rows)
    return InvalidInput("ROI size must be 16..frame size");
  const cv::Rect roi((ref.image.cols - s) / 2, (ref.image.rows - s) / 2, s, s);
  SessionOptions so = options.session;
  auto session = TrackingSession::Create(ref, roi, so);
  if (!session.ok()) return session.status();
  TrackingSession ts = std::move(session).value();
  RunReport rep;
  if (options.train_depth && !seq.depth_sweep.empty() && so.depth_source != DepthSource::kNone) {
    std::vector<dfd::TrainingSample> samples;
    for (const auto& [z, f] : seq.depth_sweep) {
      auto m = ts.MeasureForTraining(f, z);
      if (m.ok()) samples.push_back(*m);
    }
    dfd::DepthTrainingOptions dto;
    const double z_goal = seq.scenario.goal_pose.z_um;
    dto.side = seq.depth_sweep.back().first < z_goal ? dfd::DefocusSide::kBelowFocus
                                                     : dfd::DefocusSide::kAboveFocus;
    auto model = dfd::TrainDepthModel(samples, dto);
    if (model.ok()) {
      if (so.depth_source == DepthSource::kParticleFilter) {
        // tau of eq. 7.38 from the training residual of eq. 7.27: 1/(2 sigma_eps^2).
        const double e = std::max(model->g_residual_std, 1e-6 * std::abs(model->PredictG(z_goal)));
        so.particle_filter.tau = 1.0 / (2 * e * e);
        auto again = TrackingSession::Create(ref, roi, so);
        if (!again.ok()) return again.status();
        ts = std::move(again).value();
      }
      const Status st = ts.SetDepthModel(*model);
      rep.depth_trained = st.ok();
      rep.depth_message = st.ok() ? "trained on " + std::to_string(samples.size()) + " sweep frames"
                                  : st.ToString();
    } else {
      rep.depth_message = model.status().ToString();
    }
  }
  const Eigen::Vector2d c_ref = ts.state().warp.translation();
  const Pose6 q_ref = *ref.stage_pose;
  bool lost_once = false;
  double sx = 0, sy = 0, srz = 0, szs = 0, szg = 0, szp = 0;
  int ns = 0, ng = 0, np = 0;
  double ms = 0, ms_track = 0;
  for (size_t k = 0; k < seq.frames.size(); ++k) {
    const Frame& f = seq.frames[k].frame;
    FrameRecord r;
    r.index = static_cast<int>(k);
    r.t_s = f.stamp_s;
    r.truth = *f.stage_pose;
    r.truth_centre_px = TruthCentre(seq, c_ref, q_ref, r.truth);
    r.est = ts.Step(f);
    ms += r.est.time_ms;
    ms_track += r.est.track_ms;
    const bool ok = r.est.track.state.status == TrackStatus::kOk;
    r.centre_error_px = ok ? (r.est.track.state.warp.translation() - r.truth_centre_px).norm()
                           : std::numeric_limits<double>::infinity();
    if (!ok) rep.lost_frames.push_back(r.index);
    if (!lost_once && ok && r.centre_error_px <= options.loss_error_px) ++rep.frames_tracked;
    else lost_once = true;
    if (ok && r.est.pose_valid) {
      const double dx = r.est.stage_pose.x_um - r.truth.x_um, dy = r.est.stage_pose.y_um - r.truth.y_um;
      const double drz = (r.est.stage_pose.rz_rad - r.truth.rz_rad) * 180 / kPi;
      sx += dx * dx;
      sy += dy * dy;
      srz += drz * drz;
      ++rep.n_rmse;
      if (r.est.z_sigma_um) { szs += std::pow(*r.est.z_sigma_um - r.truth.z_um, 2); ++ns; }
      if (r.est.z_gradient_um) { szg += std::pow(*r.est.z_gradient_um - r.truth.z_um, 2); ++ng; }
      if (r.est.z_particle_filter_um) { szp += std::pow(*r.est.z_particle_filter_um - r.truth.z_um, 2); ++np; }
    }
    rep.frames.push_back(r);
  }
  rep.frames_total = static_cast<int>(seq.frames.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto rms = [&](double s2, int n) { return n > 0 ? std::sqrt(s2 / n) : nan; };
  rep.rmse_x_um = rms(sx, rep.n_rmse);
  rep.rmse_y_um = rms(sy, rep.n_rmse);
  rep.rmse_rz_deg = rms(srz, rep.n_rmse);
  rep.rmse_z_sigma_um = rms(szs, ns);
  rep.rmse_z_gradient_um = rms(szg, ng);
  rep.rmse_z_pf_um = rms(szp, np);
  rep.ms_per_frame = ms / rep.frames_total;
  rep.ms_per_frame_tracker = ms_track / rep.frames_total;
  return rep;
}

}  // namespace semvs::tracker::simrun
