#pragma once
// The hybrid 6-DoF positioning law of thesis ch. 5, as one pure step:
// z by the image gradient G (eq. 5.11, 5.13), the other five DoFs by image
// intensity (eq. 5.8–5.10, computed by the servo core and passed in), with the
// three-stage schedule of §5.3.3:
//   stage 1  z only, by gradient          (coarse depth)
//   stage 2  vx, vy, wx, wy, wz by intensity (coarse in-plane)
//   stage 3  all six: intensity + gradient with the coupling of eq. 5.13
// plus gain scheduling near the goal (§5.3.3, second experiment),
// convergence and divergence criteria, and iteration limits.
//
// The z task. G(Z) peaks at focus, where the desired image was taught, so
// e_G = G − G* has a Jacobian J_G that vanishes at the goal: eq. 5.11 is
// well conditioned far from focus and singular at it. We therefore use eq.
// 5.11 with J_G from a secant of the last (Z, G) pairs while far (after a
// probe step has found the side of focus, cf. ERRATA on eq. 6.11), and near
// the goal drive dG/dZ to zero with a local quadratic fit of G(Z) over the
// recent samples (a Newton step on the peak). The samples are corrected for
// the G change the other DoFs cause, G_corr = G − J_g·Δq (eq. 5.12), with J_g
// estimated online (Broyden update) — that is eq. 5.13's coupling term.
//
// Units: µm, rad; the twist is in the stage frame at the servo's reference
// point. Step mode: the command is a displacement to apply before the next
// frame (twist × period).
#include <array>
#include <deque>
#include <limits>
#include <string>

#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::supervisor {

enum class Stage { kDepth, kInPlane, kAll, kConverged, kDiverged, kLimit };
const char* ToString(Stage s);

struct HybridOptions {
  // Stage 1 (z by gradient)
  // Step sizes scale with the depth of field (a 60x optical column has 4x
  // the SEM's at 1000x): 0 means "this fraction of depth_of_field_um".
  double probe_step_um = 0;           // first z step, its sign found by G (0: 0.3 DoF)
  double max_z_step_um = 0;           // clamp of one z step (0: 1.2 DoF)
  double ProbeStepUm() const { return probe_step_um > 0 ? probe_step_um : 0.3 * depth_of_field_um; }
  double MaxZStepUm() const { return max_z_step_um > 0 ? max_z_step_um : 1.2 * depth_of_field_um; }
  double lambda_z = 0.8;              // eq. 5.11 gain
  double depth_bracket_fraction = 0.2; // stage 1 ends when the G peak is bracketed within this × depth of field
  double depth_of_field_um = 50;      // (set from the column)
  int peak_window = 4;                // samples (largest G) in the local quadratic fit
  // Where G peaks relative to the goal (µm, measured at teach by TeachGPeak):
  // the desired image is taken at the goal, but with relief, a perspective
  // column or an autofocus that maximises another sharpness function, G
  // need not peak there (2 µm at 1000x, 12 µm at 60x in the simulator).
  double g_peak_offset_um = 0;
  // Final z refinement (stage 3, once the in-plane DoFs have settled): G is
  // flat at its peak, so the samples the run happened to take leave the
  // vertex uncertain by a few µm. Visit z_c − h, z_c + h, z_c (h =
  // z_refine_fraction × depth of field), `z_refine_frames` frames each (in
  // passes up and down: linear drift cancels), and move to the vertex of the parabola through the three means
  // (re-centred up to twice when the vertex lies beyond ±h). 0 frames: off.
  int z_refine_frames = 2;
  double z_refine_fraction = 0.2;
  // A brightness change during the refinement (the frame mean grey level
  // moved by more than this fraction from the previous frame's: defocus and
  // a few-µm z step keep it) mixes G of two gains: the refinement starts
  // again, at most `brightness_restarts` times per run.
  double max_brightness_change = 0.01;
  int brightness_restarts = 3;
  double z_bin_um = 0.5;              // samples closer than this in z are merged
  // Stage 2/3 (intensity)
  double lambda = 0.8;                // applied to the servo twist (it has its own gain)
  double inplane_done_error = 6.0;    // stage 2 → 3 when the mean |e| per pixel falls below
  int inplane_min_iterations = 3;
  // Gain scheduling (§5.3.3): z gain × this when |G − G*| / G* < threshold.
  double schedule_threshold = 0.03;
  double schedule_factor = 0.3;
  // Convergence: every controlled step below these for `settle_iterations`.
  double converge_translation_um = 0.02;
  double converge_rotation_rad = 2e-5;
  double converge_z_um = 0.5;
  int settle_iterations = 3;
  // Plateau (stage 3): the intensity error has not improved by
  // `plateau_tolerance` (relative) for `plateau_iterations`. Tilts on a
  // relief are weakly observable: at the noise floor their steps wander
  // (±0.005° at 1000x) and never fall below converge_rotation_rad. On a
  // plateau the intensity gain is scheduled down (× schedule_factor) and the
  // tilt steps no longer hold convergence back; the final z refinement waits
  // for it, so that it runs once every DoF has settled.
  double plateau_tolerance = 0.01;
  int plateau_iterations = 6;
  // Tilt on a plateau (issue 16). 0: as above, the tilt steps no longer hold
  // convergence back (parallel model: tilt seen only through the relief, its
  // steps at the noise floor are noise). N > 0: the mean of the last N tilt
  // steps must also be below converge_rotation_rad — for the perspective
  // model, where a tilt moves the image to first order and its small steps
  // on a plateau are the remaining error being removed, not noise (optical
  // 60x: released on the plateau, tilt stopped 0.01–0.027° short; see
  // docs/supervisor.md). The averaging keeps the frame noise out.
  int tilt_mean_window = 0;
  // After the z refinement, z from the intensity law's v_z instead of G
  // (perspective model only, where the image scale observes z; the servo
  // must then control v_z). Its steps must fall below converge_translation_um.
  bool z_by_intensity_final = false;
  // Divergence: error per pixel above `diverge_factor` × its best for this many iterations.
  double diverge_factor = 3.0;
  int diverge_iterations = 8;
  int max_iterations = 300;
  bool coupling = true;               // eq. 5.13 term (J_g q̇)

  bool IsValid(std::string* why) const;
};

// What one frame tells the law.
struct Observation {
  double g = 0;                       // G per pixel of the current frame
  double g_desired = 0;               // G* of the desired image
  double error_mean_abs = 0;          // intensity error per pixel
  Twist6 intensity_twist = Twist6::Zero();  // servo output (5 DoF, vz = 0), per second
  double period_s = 1.0;              // the servo's period: twist × period = step
  bool intensity_valid = true;        // servo status ok
  // The stage z at this frame's scan start relative to the run's start (µm),
  // when known: continuous mode, where the stage does not stop exactly where
  // the previous step asked. NaN: the accumulated commanded z is used.
  double z_measured_um = std::numeric_limits<double>::quiet_NaN();
  // The servo still holds weakly observable DoFs it will release once the
  // others settle (its staged schedule): a flat error then is not a plateau.
  bool dofs_pending = false;
  double mean_grey = 0;               // the frame's mean grey level (0: unknown)
};

// G observed at one z (bins of `z_bin_um`; repeated frames at the same z are
// averaged, which is what beats the SEM noise near focus).
struct ZSample {
  double z_um;                        // accumulated commanded z (stage encoder frame)
  double g;
  int count = 1;
};

// Explicit state: no hidden memory between steps.
struct HybridState {
  Stage stage = Stage::kDepth;
  int iteration = 0;
  int stage_iteration = 0;
  double z_um = 0;                    // accumulated commanded z since start
  int z_side = 0;                     // +1/−1: direction of increasing G; 0 unknown
  std::deque<ZSample> samples;
  Eigen::Matrix<double, 5, 1> j_g = Eigen::Matrix<double, 5, 1>::Zero();  // ∂G/∂(vx,vy,wx,wy,wz) per step
  Eigen::Matrix<double, 5, 1> last_q_step = Eigen::Matrix<double, 5, 1>::Zero();
  double last_g = 0;
  double last_z_step = 0;
  bool have_last = false;
  int settled = 0;
  // Final z refinement (see HybridOptions::z_refine_frames).
  double plateau_ref = 1e300;         // stage 3 error the plateau is judged against
  int plateau = 0;                    // iterations without improvement on it
  int pending_waited = 0;             // stage 3 iterations the servo held DoFs back
  // Slots z_c − h, z_c + h, z_c, visited up and down; a frame counts for the
  // current slot only when its (measured) z is within a quarter of h of it,
  // so a stage still on its way (continuous mode) is not sampled early.
  int refine_slot = -1;               // -1: not started; 0..2: sampling; 3: done
  int refine_step = 0;                // visit index (see StartRefineStep): slot order −h, +h, 0, 0, +h, −h, …
  int refine_count = 0;               // frames taken in the current visit
  int refine_rounds = 0;
  int refine_waited = 0;              // frames spent off the slot's z (bounded)
  double refine_center_um = 0;
  double refine_target_um = 0;        // the final z once done: held there
  std::array<double, 3> refine_g{};   // G summed per slot
  int brightness_restarts = 0;        // refinements restarted on a brightness change
  double last_mean_grey = 0;          // the previous frame's mean grey level
  double best_error = 1e300;
  int worse = 0;
  std::deque<Eigen::Vector2d> tilt_steps;  // the last tilt_mean_window (wx, wy) steps of stage 3
};

struct HybridCommand {
  Twist6 step = Twist6::Zero();       // displacement to apply (µm, rad), stage frame at P_ref
  HybridState next;
  bool done = false;                  // converged, diverged or at the limit
  std::string event;                  // a stage change or a stop reason, for logs
  double e_g = 0;                     // G − G*
  double z_gain = 0;                  // the z gain used (after scheduling)
};

HybridCommand HybridStep(const Observation& obs, const HybridState& state, const HybridOptions& options);

// The pose law (second mode): the in-plane step from a pose estimate
// (tracker) of the observed DoFs x, y, θz, −gain × (estimate − goal), as the
// Observation's intensity_twist (period 1 s); z and tilt are zero (z is the
// gradient task's, tilt is not observed).
Twist6 PoseLawStep(const Pose6& estimate, const Pose6& goal, double gain);

// Teach-time measurement of g_peak_offset_um: G observed at known z offsets
// from the goal (e.g. ±0.15 and ±0.3 depth of field, frames averaged);
// returns the z of the fitted G peak relative to the goal.
Result<double> TeachGPeak(const std::deque<ZSample>& samples_about_goal);

// The peak of a least-squares parabola through `samples` (z of max G), if
// the fit is concave; for tests and the report.
Result<double> QuadraticPeak(const std::deque<ZSample>& samples, int window);

}  // namespace semvs::supervisor
