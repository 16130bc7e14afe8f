#pragma once
// Autofocus as a step-wise state machine (thesis ch. 6), driven frame by frame:
//
//   Autofocus af = Autofocus::Create(options).value();
//   StepOutput out = af.Start(column_wd_mm);
//   while (out.command.kind == Command::kAcquire) {
//     for (double wd : out.command.wd_mm) column.SetWorkingDistance(wd);
//     out = af.Step(column.Grab(), out.state);
//   }
//   for (double wd : out.command.wd_mm) column.SetWorkingDistance(wd);   // final move
//   // out.state.outcome / .result_wd_mm / .confidence / .message
//
// The same core runs in-process against the simulator (the benchmark) and
// over DDS (semvs-autofocus). Step and Cancel are const and pure: all that
// changes lives in State.
//
// Methods (all on the same frames and the same sharpness):
//  - kClosedLoop (§6.3): cost ε = α e^(−βG) − γ (eq. 6.6), Jacobian
//    J_ε = −(ε+γ) β J_G (eq. 6.8) with J_G = ∂G/∂σ ∂σ/∂W (eq. 6.5) computed
//    from the frame (see focus_measures.h), velocity ξ = λ ε / ((ε+γ) β J_G)
//    (eq. 6.9), step ΔW = ξ Δt (eq. 6.10). The direction comes from a probe
//    step G(W0) vs G(W0 + dW) (ERRATA on eq. 6.11), and is reversed, with the
//    step bound halved, whenever G drops. Stops when ε < γ or |ΔW| is below
//    stop_step_dof depths of field.
//  - kSearch (§6.4.3, Batten 2000): three passes over focus steps of 50, 5, 1
//    units of the FocusStepModel, each around the previous best.
//  - kBrent: Brent's minimisation (golden section + parabolic steps) of −G on
//    the working-distance range, to a tolerance in depths of field.
//  - kModel: fits the rational law G(W) = 1/(q0 + q1 W + q2 W²) (eq. 4.40,
//    linear in q as eq. 4.41) or a quadratic to the samples around the best
//    and jumps to the predicted peak, until the prediction settles.
//
// Lens hysteresis: the core keeps a play-operator estimate of the effective
// focus (LensHysteresis, half-width Options::hysteresis_um / 2). Methods plan in
// effective working distance; commands are offset by ±h so the focal plane
// lands where planned, and the final move approaches the chosen WD from the
// side its best frame was taken from (pre-move of h + clearance if needed).
// hysteresis_um = 0 reproduces an uncompensated controller.
//
// Refusals (before any WD command, column unchanged): texture-less or
// saturated first frame, each with the measured reason. A run that does not
// converge (image budget, range edge, no focus response) ends at the best
// working distance seen. Cancel() ends at the best working distance seen.
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/autofocus/device_model.h"
#include "semvs/autofocus/focus_measures.h"
#include "semvs/common/frame.h"
#include "semvs/common/status.h"

namespace semvs::autofocus {

enum class Method { kClosedLoop, kSearch, kBrent, kModel };
std::string_view ToString(Method m);                     // "closed-loop", "search", "brent", "model"
Result<Method> ParseMethod(std::string_view name);

// A sharpness function on a frame's ROI (higher is sharper). The default is G
// of eq. 6.3 (FocusMeasures::g_signal_per_px); MakeSharpness adds the named
// functions of the dfd core when it is built.
using SharpnessFn = std::function<Result<double>(const cv::Mat& image, const cv::Rect& roi)>;
// "gradient" (default, also "" and "G") and, when semvs_dfd_core is linked,
// every dfd::SharpnessFunction name (per pixel). InvalidInput lists the names.
Result<SharpnessFn> MakeSharpness(std::string_view name, const MeasureOptions& measure = {});
std::vector<std::string> SharpnessNames();

struct ClosedLoopOptions {
  double alpha = 1.0;            // α of eq. 6.6 (gain of the cost)
  double gamma = 1e-3;           // γ of eq. 6.6: convergence threshold, ε < γ
  double lambda = 1.5;           // λ of eq. 6.7 (Δt = one frame, absorbed in λ)
  // σ̂ of a sharp frame (pre-filter + probe), pixels. With it the peak of G is
  // predicted as Ĝ* = G σ̂² / σ_f² (G ∝ 1/σ², eq. 4.40) and β = ln(α/γ) / Ĝ*
  // (adaptive gain), so that ε reaches 0 at the predicted peak.
  double in_focus_sigma_px = 1.2;
  double probe_step_dof = 2.0;   // direction probe dW, depths of field (minimum)
  double stop_step_dof = 0.25;   // stop when |ΔW| < this × DoF
  double max_step_fraction = 0.5;  // |ΔW| ≤ this × range (first bound)
  double significance = 0.01;    // relative G change below which two frames tie
  bool refine_vertex = true;     // final WD: parabola vertex through best and neighbours
  // Polish (ours): once converged, two more frames at v ± polish_step_dof·DoF
  // around the vertex v, both approached from the best frame's side, and the
  // vertex again through the best frame and its (now close) neighbours: a
  // nearly symmetric bracket, so the 1/G law's departure from a parabola far
  // from focus no longer biases v. 0: off. Skipped when the run would exceed
  // polish_image_limit images.
  double polish_step_dof = 0.5;
  int polish_image_limit = 15;
  // The polish frames and the final WD are reached moving the best frame's
  // way, with a pre-move past the target of at least this many DoF (or
  // h + clearance when larger), also when no hysteresis is known
  // (hysteresis_um = 0): a lens hysteresis too small to be learned then
  // offsets every frame of the final bracket and the final WD alike, and
  // cancels (measured: 16–21 µm error at 100x, D ≈ 500 µm, where the learned
  // 20 µm hysteresis is below its own 1-σ and not used). 0: only with h > 0.
  double approach_premove_dof = 0.1;
  bool IsValid(std::string* why) const;
};

struct SearchOptions {
  double coarse_steps = 50, medium_steps = 5, fine_steps = 1;  // focus-step units (§6.4.3)
  bool IsValid(std::string* why) const;
};

struct BrentOptions {
  double tolerance_dof = 0.25;   // x tolerance, depths of field
  bool IsValid(std::string* why) const;
};

enum class FitModel { kRational, kQuadratic };
struct ModelOptions {
  FitModel model = FitModel::kRational;
  int initial_samples = 5;       // uniform over the range (including the start frame's WD)
  double tolerance_dof = 0.25;   // stop when the predicted peak moves less than this
  bool IsValid(std::string* why) const;
};

struct SceneOptions {
  double min_texture_std = 2.0;          // grey levels (8-bit scale), smoothed ROI
  double min_texture_to_noise = 0.15;    // texture_std / noise_std below this: texture-less
  double max_saturated_fraction = 0.25;  // of ROI pixels at 0 or full scale
  bool IsValid(std::string* why) const;
};

struct Options {
  Method method = Method::kClosedLoop;
  double wd_min_mm = 5.0;        // working-distance limits of this run
  double wd_max_mm = 30.0;
  double depth_of_field_um = 0;  // D at this column setting (eq. 1.2), required > 0
  int max_images = 60;           // image budget; exhausted → best WD seen
  // Lens hysteresis h: effective focus after an upward approach minus after a
  // downward approach to the same command (full width, as the simulator's
  // PhysicsOptions::lens_hysteresis_um). 0: uncompensated.
  double hysteresis_um = 0;
  double hysteresis_clearance_um = 5;  // extra overshoot of the final pre-move
  cv::Rect roi;                  // empty: whole frame
  MeasureOptions measure;
  SceneOptions scene;
  ClosedLoopOptions closed_loop;
  SearchOptions search;
  BrentOptions brent;
  ModelOptions model;
  std::shared_ptr<const FocusStepModel> focus_model;  // null: LinearFocusModel(10 um)
  bool IsValid(std::string* why) const;
};

enum class Outcome { kRunning, kConverged, kNotConverged, kRefused, kCancelled, kFailed };
std::string_view ToString(Outcome o);

struct Sample {
  double wd_command_mm = 0;      // what the column was set to
  double wd_mm = 0;              // effective focus (hysteresis model)
  int approach = 0;              // direction of the last effective move before it (±1, 0)
  double g = 0;                  // sharpness
  FocusMeasures measures;
};

struct ClosedLoopState {
  int dir = 0;                   // +1: increasing W sharpens, −1: decreasing, 0 unknown
  int current = -1;              // sample the law steps from
  double max_step_um = 0;        // bound on |ΔW|, halved on every reversal
  double epsilon = 0;            // ε of the last frame (eq. 6.6)
  double xi_um = 0;              // last ΔW (eq. 6.10), signed
  int reversals = 0;
  bool polishing = false;        // the two polish frames are being taken
  int polish_frames_left = 0;    // polish frames still to take after the one requested
  double polish_second_mm = 0;   // the second polish frame's WD
  int polish_approach = 0;       // side both polish frames are approached from
  std::string converged_reason;  // why the loop converged (before the polish)
};

struct SearchState {
  int pass = 0;                  // 0, 1, 2
  std::vector<double> plan_mm;   // effective WDs of this pass, ascending
  size_t next = 0;
  int pass_begin = 0;            // first sample index of this pass
};

struct BrentState {
  double a = 0, b = 0, x = 0, w = 0, v = 0, fx = 0, fw = 0, fv = 0, d = 0, e = 0, u = 0;  // um, −G
  bool started = false;
};

struct ModelState {
  std::vector<double> plan_mm;   // initial samples still to take
  size_t next = 0;
  double last_prediction_mm = 0;
  bool have_prediction = false;
};

struct State {
  Method method = Method::kClosedLoop;
  Outcome outcome = Outcome::kRunning;
  std::string message;
  int images = 0;
  double start_command_mm = 0;
  double command_mm = 0;         // column setting now
  LensHysteresis lens;           // effective-focus estimate
  std::vector<Sample> samples;
  int best = -1;                 // index of the sharpest sample
  double result_wd_mm = 0;       // final effective WD (target of the last move)
  double result_command_mm = 0;  // final column setting
  double confidence = 0;         // 0..1
  double epsilon = 0;            // ε of the last frame (closed loop), else 0
  ClosedLoopState cl;
  SearchState search;
  BrentState brent;
  ModelState model;
  bool done() const { return outcome != Outcome::kRunning; }
};

struct Command {
  enum Kind { kAcquire, kDone };
  Kind kind = kAcquire;
  std::vector<double> wd_mm;     // set these working distances in order, then acquire (or stop)
};

struct StepOutput {
  Command command;
  State state;
};

class Autofocus {
 public:
  // Validates options; the sharpness defaults to G (eq. 6.3).
  static Result<Autofocus> Create(const Options& options, SharpnessFn sharpness = nullptr);

  // First command: acquire at the current working distance (no move).
  StepOutput Start(double column_wd_mm) const;
  // Consumes the frame acquired after the previous command.
  StepOutput Step(const Frame& frame, const State& state) const;
  // Ends the run at the best WD seen so far (or where it is when none).
  StepOutput Cancel(const State& state) const;

  const Options& options() const { return options_; }

 private:
  Autofocus(const Options& options, SharpnessFn sharpness, FocusMeter meter);

  struct Next {                  // what a method wants after a frame
    bool finish = false;
    double target_mm = 0;        // effective WD to acquire at, or the final WD
    Outcome outcome = Outcome::kConverged;
    std::string message;
    int approach = 0;            // ±1: reach target_mm moving this way (pre-move if needed)
  };
  static Next Go(double target_mm, int approach = 0) {
    return Next{false, target_mm, Outcome::kRunning, {}, approach};
  }
  static Next Stop(double target_mm, Outcome outcome, std::string message) {
    return Next{true, target_mm, outcome, std::move(message), 0};
  }
  Next NextClosedLoop(State& s) const;
  // Closed-loop steps (services/autofocus/core/src/autofocus.cpp).
  Next ClosedLoopProbe(State& s) const;
  void ClosedLoopDirection(State& s, int lo, int hi) const;
  bool ClosedLoopLawStep(State& s, bool bracketed, double* step_mm) const;
  Next ClosedLoopMove(State& s, int lo, int hi, double step_mm) const;
  Next ClosedLoopConverged(State& s, std::string why) const;
  Next ClosedLoopPolish(State& s) const;
  Next NextSearch(State& s) const;
  Next NextBrent(State& s) const;
  Next NextModel(State& s) const;
  StepOutput Acquire(State s, double target_mm, int approach = 0) const;
  StepOutput Finish(State s, Outcome outcome, double target_mm, std::string message) const;
  double Clamp(double wd_mm) const;
  double PremoveUm() const;
  double Confidence(const State& s, Outcome outcome) const;
  std::vector<double> SearchPlan(double center_mm, double half_span_steps, double step) const;

  Options options_;
  SharpnessFn sharpness_;
  FocusMeter meter_;
};

}  // namespace semvs::autofocus
