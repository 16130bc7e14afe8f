#include "semvs/supervisor/hybrid.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

namespace semvs::supervisor {

namespace {
// Rotations are weighed as the motion of a point this far from the pivot when
// the coupling Jacobian J_g is estimated (µm per rad): keeps the Broyden
// update's norm meaningful across translations and rotations.
constexpr double kRotationScaleUm = 50.0;
constexpr double kBroydenGain = 0.5;

Eigen::Matrix<double, 5, 1> InPlane(const Twist6& t) {
  Eigen::Matrix<double, 5, 1> q;
  q << t[0], t[1], t[3] * kRotationScaleUm, t[4] * kRotationScaleUm, t[5] * kRotationScaleUm;
  return q;
}

double Clamp(double v, double limit) { return std::clamp(v, -limit, limit); }
}  // namespace

const char* ToString(Stage s) {
  switch (s) {
    case Stage::kDepth: return "depth (z by gradient)";
    case Stage::kInPlane: return "in-plane (5 DoF by intensity)";
    case Stage::kAll: return "all (6 DoF hybrid)";
    case Stage::kConverged: return "converged";
    case Stage::kDiverged: return "diverged";
    case Stage::kLimit: return "iteration limit";
  }
  return "?";
}

bool HybridOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(probe_step_um >= 0) || !(max_z_step_um >= 0)) return fail("probe_step_um and max_z_step_um must be >= 0 (0: from the depth of field)");
  if (!(depth_of_field_um > 0)) return fail("depth_of_field_um must be > 0");
  if (!(MaxZStepUm() >= ProbeStepUm())) return fail("need probe_step_um <= max_z_step_um");
  if (!(lambda_z > 0 && lambda_z <= 1) || !(lambda > 0 && lambda <= 1)) return fail("gains must be in (0, 1]");
  if (!(depth_of_field_um > 0)) return fail("depth_of_field_um must be > 0");
  if (!(depth_bracket_fraction > 0 && depth_bracket_fraction < 1)) return fail("depth_bracket_fraction must be in (0, 1)");
  if (peak_window < 3) return fail("peak_window must be >= 3");
  if (!(schedule_factor > 0 && schedule_factor <= 1)) return fail("schedule_factor must be in (0, 1]");
  if (z_refine_frames < 0 || !(z_refine_fraction > 0 && z_refine_fraction < 1))
    return fail("z_refine_frames must be >= 0 and z_refine_fraction in (0, 1)");
  if (!(max_brightness_change > 0 && max_brightness_change < 1) || brightness_restarts < 0)
    return fail("max_brightness_change must be in (0, 1) and brightness_restarts >= 0");
  if (max_iterations < 1 || settle_iterations < 1 || diverge_iterations < 1) return fail("iteration counts must be >= 1");
  if (!(diverge_factor > 1)) return fail("diverge_factor must be > 1");
  if (tilt_mean_window < 0 || tilt_mean_window > 1000) return fail("tilt_mean_window must be in [0, 1000]");
  if (!std::isfinite(g_peak_offset_um)) return fail("g_peak_offset_um must be finite");
  if (!(z_bin_um > 0) || !std::isfinite(z_bin_um)) return fail("z_bin_um must be > 0");
  if (!(inplane_done_error > 0) || !std::isfinite(inplane_done_error)) return fail("inplane_done_error must be > 0");
  if (inplane_min_iterations < 0) return fail("inplane_min_iterations must be >= 0");
  if (!(schedule_threshold >= 0) || !std::isfinite(schedule_threshold)) return fail("schedule_threshold must be >= 0");
  if (!(converge_translation_um > 0) || !(converge_rotation_rad > 0) || !(converge_z_um > 0) ||
      !std::isfinite(converge_translation_um) || !std::isfinite(converge_rotation_rad) || !std::isfinite(converge_z_um))
    return fail("converge_translation_um, converge_rotation_rad and converge_z_um must be > 0 and finite");
  if (!(plateau_tolerance >= 0 && plateau_tolerance < 1)) return fail("plateau_tolerance must be in [0, 1)");
  if (plateau_iterations < 1) return fail("plateau_iterations must be >= 1");
  if (!std::isfinite(probe_step_um) || !std::isfinite(max_z_step_um) || !std::isfinite(depth_of_field_um))
    return fail("probe_step_um, max_z_step_um and depth_of_field_um must be finite");
  return true;
}

Result<double> QuadraticPeak(const std::deque<ZSample>& all, int window) {
  // Fit around the maximum: the `window` samples of largest G, where the
  // parabola is a fair local model of G(z) (far samples would bend it).
  std::vector<ZSample> samples(all.begin(), all.end());
  std::sort(samples.begin(), samples.end(), [](const ZSample& a, const ZSample& b) { return a.g > b.g; });
  const int n = std::min<int>(window, static_cast<int>(samples.size()));
  if (n < 3) return Refused("fewer than 3 samples");
  samples.resize(n);
  double zc = 0;
  for (const auto& s : samples) zc += s.z_um;
  zc /= n;
  double spread = 0;
  for (const auto& s : samples) spread = std::max(spread, std::abs(s.z_um - zc));
  if (spread < 1e-3) return Refused("samples do not span z");
  // G = a + b z + c z², z centred and scaled for conditioning.
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    const double z = (samples[i].z_um - zc) / spread;
    A.row(i) << 1, z, z * z;
    y[i] = samples[i].g;
  }
  const Eigen::Vector3d p = A.colPivHouseholderQr().solve(y);
  if (!(p[2] < 0)) return Refused("G(z) fit is not concave");
  double peak = zc - spread * p[1] / (2 * p[2]);
  if (!std::isfinite(peak)) return Refused("degenerate fit");
  // Never extrapolate far beyond the samples: clamp to their span (+50 %).
  double lo = samples[0].z_um, hi = samples[0].z_um;
  for (const auto& s : samples) lo = std::min(lo, s.z_um), hi = std::max(hi, s.z_um);
  const double margin = 0.25 * (hi - lo);
  return std::clamp(peak, lo - margin, hi + margin);
}

Twist6 PoseLawStep(const Pose6& estimate, const Pose6& goal, double gain) {
  Twist6 t = Twist6::Zero();
  t[0] = -gain * (estimate.x_um - goal.x_um);
  t[1] = -gain * (estimate.y_um - goal.y_um);
  t[5] = -gain * (estimate.rz_rad - goal.rz_rad);
  return t;
}

Result<double> TeachGPeak(const std::deque<ZSample>& samples) {
  if (samples.size() < 3) return Refused("teach G peak: need G at 3 or more z offsets");
  auto p = QuadraticPeak(samples, static_cast<int>(samples.size()));
  if (!p.ok()) return Refused("teach G peak: " + p.status().message());
  return *p;
}

namespace {

// Eq. 5.12: the in-plane step just taken changed G by J_g·Δq; refine J_g
// (Broyden) from what z alone does not explain, then express the older
// samples at the current in-plane pose so the z fit sees only z.
void CorrectCoupling(const Observation& obs, const HybridOptions& o, HybridState& n) {
  if (!n.have_last || !o.coupling) return;
  const double dq2 = n.last_q_step.squaredNorm();
  if (dq2 <= 1e-6) return;
  // J_g is learned from steps where z stood still (stage 2, or stage 3
  // steps with a negligible z move): then ΔG is the in-plane effect alone.
  if (std::abs(n.last_z_step) < 0.05) {
    const double residual = (obs.g - n.last_g) - n.j_g.dot(n.last_q_step);
    n.j_g += kBroydenGain * residual * n.last_q_step / dq2;
  }
  const double shift = n.j_g.dot(n.last_q_step);
  for (auto& s : n.samples) s.g += shift;
}

// G at the current z joins the samples (merged into a bin within z_bin_um,
// averaged over up to 10 frames; the merged sample becomes the latest).
void AddZSample(double g, const HybridOptions& o, HybridState& n) {
  auto same = std::find_if(n.samples.begin(), n.samples.end(),
                           [&](const ZSample& s) { return std::abs(s.z_um - n.z_um) < o.z_bin_um; });
  if (same != n.samples.end()) {
    same->count = std::min(same->count + 1, 10);
    same->g += (g - same->g) / same->count;
    ZSample latest = *same;
    n.samples.erase(same);
    n.samples.push_back(latest);
  } else {
    n.samples.push_back({n.z_um, g, 1});
  }
  while (static_cast<int>(n.samples.size()) > 32) n.samples.pop_front();
}

// Divergence is judged on the intensity error outside the depth stage, and
// against the best error outside it: the depth stage moves z (so the blur,
// so the error) on purpose, and a low error seen there is no best to hold
// the in-plane stage to (the soak's one failure in ~900 runs: a continuous
// run "diverged" over its first 8 in-plane iterations, which converged the
// error below inplane_done_error).
void TrackDivergence(const Observation& obs, const HybridOptions& o, HybridState& n) {
  if (!obs.intensity_valid) return;
  if (n.stage == Stage::kDepth) {
    n.worse = 0;
    return;
  }
  if (obs.error_mean_abs < n.best_error) n.best_error = obs.error_mean_abs;
  n.worse = obs.error_mean_abs > o.diverge_factor * n.best_error ? n.worse + 1 : 0;
}

// The vertex of the parabola through three samples, clamped to [x0, x2].
double BracketVertex(const ZSample& lo, const ZSample& mid, const ZSample& hi) {
  const double x0 = lo.z_um, x1 = mid.z_um, x2 = hi.z_um;
  const double y0 = lo.g, y1 = mid.g, y2 = hi.g;
  const double den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0);
  double vertex = x1;
  if (std::abs(den) > 1e-12)
    vertex = x1 - 0.5 * ((x1 - x0) * (x1 - x0) * (y1 - y2) - (x1 - x2) * (x1 - x2) * (y1 - y0)) / den;
  return std::clamp(vertex, x0, x2);
}

// Stage 1 after the probe: bracket the peak with the best sample and its
// nearest neighbours below and above in z; or still climbing (eq. 5.11).
double DepthSearchStep(double e_g, double z_gain, const HybridOptions& o, HybridState& n, bool* bracketed) {
  const size_t k = n.samples.size();
  size_t m = 0;
  for (size_t i = 1; i < k; ++i)
    if (n.samples[i].g > n.samples[m].g) m = i;
  const double zm = n.samples[m].z_um;
  const ZSample* lo = nullptr;
  const ZSample* hi = nullptr;
  for (const auto& smp : n.samples) {
    if (smp.z_um < zm && (!lo || smp.z_um > lo->z_um)) lo = &smp;
    if (smp.z_um > zm && (!hi || smp.z_um < hi->z_um)) hi = &smp;
  }
  if (lo && hi) {
    const double width = hi->z_um - lo->z_um;
    double vertex = BracketVertex(*lo, n.samples[m], *hi);
    if (width < o.depth_bracket_fraction * o.depth_of_field_um) {
      *bracketed = true;
      return vertex - o.g_peak_offset_um - n.z_um;
    }
    // Make progress: never re-sample the best point itself.
    if (std::abs(vertex - zm) < 0.1 * width) {
      const double far_end = (hi->z_um - zm > zm - lo->z_um) ? hi->z_um : lo->z_um;  // end of the larger side
      vertex = zm + 0.25 * (far_end - zm);
    }
    return Clamp(vertex - n.z_um, o.MaxZStepUm());
  }
  // Still climbing (the best sample is at an end): eq. 5.11 magnitude
  // |Ż| = λ_z |e_G| / |J_G|, J_G by the secant of the last two samples.
  n.z_side = (hi == nullptr) ? +1 : -1;
  const auto& sa = n.samples[k - 2];
  const auto& sb = n.samples[k - 1];
  const double dz_ab = sb.z_um - sa.z_um;
  const double jg = std::abs(dz_ab) > 1e-6 ? std::abs((sb.g - sa.g) / dz_ab) : 0;
  double mag = jg > 1e-12 ? z_gain * std::abs(e_g) / jg : o.ProbeStepUm();
  mag = std::clamp(mag, 0.5 * o.ProbeStepUm(), o.MaxZStepUm());
  return (zm + n.z_side * mag) - n.z_um;
}

// Stage 1: climb G (the current view is not the desired one yet, so G* is
// only a scale here: e_G sets the step size, the sign of ΔG the direction).
double DepthStep(const HybridCommand& c, const HybridOptions& o, HybridState& n, std::string* event) {
  const size_t k = n.samples.size();
  auto end_depth = [&](const char* why) {
    n.stage = Stage::kInPlane;
    n.stage_iteration = 0;
    *event = why;
  };
  if (n.z_side == 0 && k == 1) {
    *event = "probe z";  // which way does G grow?
    return o.ProbeStepUm();
  }
  if (n.z_side == 0) {
    const bool grew = n.samples[k - 1].g > n.samples[k - 2].g;
    n.z_side = grew ? +1 : -1;
    *event = grew ? "focus is towards +z" : "focus is towards -z";
    return grew ? o.ProbeStepUm() : -2 * o.ProbeStepUm();  // keep going, or back past the start
  }
  bool bracketed = false;
  const double dz = DepthSearchStep(c.e_g, c.z_gain, o, n, &bracketed);
  if (bracketed) end_depth("depth coarse done: G peak bracketed");
  else if (n.stage_iteration > 30) end_depth("depth coarse stopped after 30 steps");
  return dz;
}

// Stage 2: the five DoFs by intensity until the error per pixel is small.
Twist6 InPlaneStep(const Observation& obs, const HybridOptions& o, HybridState& n, std::string* event) {
  Twist6 inplane = Twist6::Zero();
  if (obs.intensity_valid) inplane = o.lambda * obs.intensity_twist * obs.period_s;
  if ((obs.intensity_valid && obs.error_mean_abs < o.inplane_done_error &&
       n.stage_iteration >= o.inplane_min_iterations) ||
      n.stage_iteration > 80) {
    n.stage = Stage::kAll;
    n.stage_iteration = 0;
    n.settled = 0;
    *event = "in-plane coarse done";
  }
  return inplane;
}

// Stage 3 plateau: the error has not improved by plateau_tolerance for
// plateau_iterations (a servo that still holds DoFs it will release delays it).
bool UpdatePlateau(const Observation& obs, const HybridOptions& o, HybridState& n) {
  if (obs.intensity_valid) {
    if (obs.error_mean_abs < n.plateau_ref * (1 - o.plateau_tolerance)) {
      n.plateau_ref = obs.error_mean_abs;
      n.plateau = 0;
    } else if (obs.dofs_pending && n.pending_waited < 4 * o.plateau_iterations) {
      ++n.pending_waited;  // wait for the servo's release (bounded: it may never come)
    } else {
      ++n.plateau;
    }
  }
  return n.plateau >= o.plateau_iterations;
}

bool BrightnessChanged(const Observation& obs, const HybridOptions& o, const HybridState& n) {
  return obs.mean_grey > 0 && n.last_mean_grey > 0 &&
         std::abs(obs.mean_grey - n.last_mean_grey) > o.max_brightness_change * n.last_mean_grey;
}

// The refinement visits its slots (−h, +h, 0) in passes up and down
// alternately, one frame per visit: −h, +h, 0, 0, +h, −h, … Each slot's
// frames then have the same mean time, so a G drifting linearly in time
// (brightness wander) biases every slot alike and not the vertex.
void StartRefineStep(HybridState& n, int step) {
  const int pass = step / 3, k = step % 3;
  n.refine_step = step;
  n.refine_slot = pass % 2 == 0 ? k : 2 - k;
  n.refine_count = 0;
  n.refine_waited = 0;
}

// The final z refinement in progress (see HybridOptions::z_refine_frames):
// samples the current slot, moves on, fits the vertex; returns the z step.
double RefineZStep(const Observation& obs, const HybridOptions& o, HybridState& n, std::string* event) {
  const double h = o.z_refine_fraction * o.depth_of_field_um;
  const double slot_z[3] = {-h, +h, 0};
  const int N = o.z_refine_frames;
  if (BrightnessChanged(obs, o, n) && n.brightness_restarts < o.brightness_restarts) {
    ++n.brightness_restarts;
    n.refine_g = {};
    StartRefineStep(n, 0);
    *event = "z refinement: the brightness changed, started again";
  }
  const double want = n.refine_center_um + slot_z[n.refine_slot];
  // A frame off the slot (the stage still moving there) is not counted;
  // after 10 such frames it counts anyway (a stage that cannot get closer).
  if (std::abs(n.z_um - want) < 0.25 * h || ++n.refine_waited > 10) {
    n.refine_g[n.refine_slot] += obs.g;
    ++n.refine_count;
  }
  if (n.refine_count >= 1 && n.refine_step + 1 < 3 * N) {
    StartRefineStep(n, n.refine_step + 1);
  } else if (n.refine_count >= 1) {
    const double gm = n.refine_g[0] / N, gp = n.refine_g[1] / N, g0 = n.refine_g[2] / N;
    const double curv = gm + gp - 2 * g0;
    // Vertex of the parabola through (−h, gm), (0, g0), (+h, gp); a
    // non-concave triple (noise on a flat top) keeps the centre.
    double v = curv < 0 ? 0.5 * h * (gm - gp) / curv : 0;
    v = std::clamp(v, -2 * h, 2 * h);
    if (std::abs(v) > h && n.refine_rounds < 2) {
      ++n.refine_rounds;
      n.refine_center_um += v;
      n.refine_g = {};
      StartRefineStep(n, 0);
      *event = "z refinement: re-centred";
    } else {
      n.refine_slot = 3;
      n.refine_target_um = n.refine_center_um + v - o.g_peak_offset_um;
      *event = "z refinement done";
    }
  }
  n.settled = 0;
  return (n.refine_slot < 3 ? n.refine_center_um + slot_z[n.refine_slot] : n.refine_target_um) - n.z_um;
}

// Stage 3 settled for settle_iterations: wait for the plateau, then the z
// refinement, then converged. Returns the (possibly new) z step.
double OnSettled(bool plateau, double dz, const HybridOptions& o, HybridState& n, HybridCommand& cmd) {
  if (o.z_refine_frames > 0 && n.refine_slot < 0 && !plateau) {
    n.settled = 0;  // settled but still improving: wait for the plateau
  } else if (o.z_refine_frames > 0 && n.refine_slot < 0) {
    StartRefineStep(n, 0);
    n.refine_center_um = n.z_um + dz;
    n.refine_g = {};
    dz = n.refine_center_um - o.z_refine_fraction * o.depth_of_field_um - n.z_um;
    n.settled = 0;
    cmd.event = "in-plane settled: z refinement";
  } else {
    n.stage = Stage::kConverged;
    cmd.done = true;
    cmd.event = "converged";
  }
  return dz;
}

// On a plateau the tilt no longer holds convergence back, or (with
// tilt_mean_window) only once the mean of its last steps is small.
bool TiltSettledOnPlateau(bool plateau, const Eigen::Vector2d& tilt_step, const HybridOptions& o, HybridState& n) {
  if (o.tilt_mean_window <= 0) return plateau;
  n.tilt_steps.push_back(tilt_step);
  while (static_cast<int>(n.tilt_steps.size()) > o.tilt_mean_window) n.tilt_steps.pop_front();
  if (!plateau || static_cast<int>(n.tilt_steps.size()) < o.tilt_mean_window) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& t : n.tilt_steps) mean += t;
  return (mean / o.tilt_mean_window).norm() < o.converge_rotation_rad;
}

// Stage 3: all six DoFs; z by Newton on dG/dZ = 0 with the local fit (see
// the header), the refinement once settled, convergence.
double AllStep(const Observation& obs, const HybridOptions& o, HybridState& n, HybridCommand& cmd, Twist6* inplane) {
  const bool plateau = UpdatePlateau(obs, o, n);
  if (obs.intensity_valid)
    *inplane = o.lambda * (plateau ? o.schedule_factor : 1.0) * obs.intensity_twist * obs.period_s;
  double dz = 0;
  if (auto peak = QuadraticPeak(n.samples, o.peak_window); peak.ok())
    dz = Clamp(cmd.z_gain * (*peak - o.g_peak_offset_um - n.z_um), 0.25 * o.depth_of_field_um);
  const bool small_inplane = inplane->head<2>().norm() < o.converge_translation_um &&
                             std::abs((*inplane)[5]) < o.converge_rotation_rad &&
                             (TiltSettledOnPlateau(plateau, inplane->segment<2>(3), o, n) ||
                              inplane->segment<2>(3).norm() < o.converge_rotation_rad);
  if (n.refine_slot >= 0 && n.refine_slot < 3) return RefineZStep(obs, o, n, &cmd.event);
  // z is final: only the in-plane DoFs still move (z held at its target).
  bool z_small = std::abs(dz) < o.converge_z_um;
  if (n.refine_slot == 3 && o.z_by_intensity_final && obs.intensity_valid) {
    dz = (*inplane)[2];  // perspective: the scale tells z finer than G's peak
    z_small = std::abs(dz) < o.converge_translation_um;
  } else if (n.refine_slot == 3) {
    dz = n.refine_target_um - n.z_um;
    if (std::abs(dz) < o.converge_z_um) dz = 0;
    z_small = std::abs(dz) < o.converge_z_um;
  }
  const bool small = small_inplane && z_small;
  // A zero step from an invalid servo output is not convergence.
  n.settled = (small && obs.intensity_valid) ? n.settled + 1 : 0;
  if (n.settled >= o.settle_iterations) dz = OnSettled(plateau, dz, o, n, cmd);
  return dz;
}

// Divergence and the iteration limit end the run.
void CheckStop(const HybridOptions& o, HybridState& n, HybridCommand& cmd, double* dz, Twist6* inplane) {
  if (cmd.done) return;
  if (n.worse >= o.diverge_iterations) {
    n.stage = Stage::kDiverged;
    cmd.done = true;
    cmd.event = "diverged: intensity error grew " + std::to_string(o.diverge_factor) + "x above its best";
    *dz = 0;
    inplane->setZero();
  } else if (n.iteration >= o.max_iterations) {
    n.stage = Stage::kLimit;
    cmd.done = true;
    cmd.event = "iteration limit reached";
  }
}

}  // namespace

HybridCommand HybridStep(const Observation& obs, const HybridState& state, const HybridOptions& o) {
  HybridCommand cmd;
  HybridState& n = cmd.next;
  n = state;
  ++n.iteration;
  ++n.stage_iteration;
  cmd.e_g = obs.g - obs.g_desired;
  if (std::isfinite(obs.z_measured_um)) n.z_um = obs.z_measured_um;
  CorrectCoupling(obs, o, n);
  AddZSample(obs.g, o, n);
  TrackDivergence(obs, o, n);
  cmd.z_gain = o.lambda_z;
  if (std::abs(cmd.e_g) < o.schedule_threshold * std::abs(obs.g_desired)) cmd.z_gain *= o.schedule_factor;
  double dz = 0;
  Twist6 inplane = Twist6::Zero();
  switch (n.stage) {
    case Stage::kDepth: dz = DepthStep(cmd, o, n, &cmd.event); break;
    case Stage::kInPlane: inplane = InPlaneStep(obs, o, n, &cmd.event); break;
    case Stage::kAll: dz = AllStep(obs, o, n, cmd, &inplane); break;
    default: cmd.done = true; return cmd;
  }
  CheckStop(o, n, cmd, &dz, &inplane);
  cmd.step = inplane;
  cmd.step[2] = dz;
  n.last_g = obs.g;
  n.last_mean_grey = obs.mean_grey;
  n.last_z_step = dz;
  n.last_q_step = InPlane(inplane);
  n.have_last = true;
  n.z_um += dz;
  return cmd;
}

}  // namespace semvs::supervisor
