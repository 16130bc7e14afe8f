#include "semvs/autofocus/autofocus.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "semvs/common/check.h"

namespace semvs::autofocus {
namespace {

constexpr double kGolden = 0.3819660112501051;  // (3 − √5) / 2

std::string Fmt(double v, int precision = 4) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

// Vertex of the parabola through three points (x_i, y_i), x0 < x1 < x2.
// Returns false when the points are collinear or the parabola opens the
// wrong way for `maximum`.
bool ParabolaVertex(double x0, double y0, double x1, double y1, double x2, double y2,
                    bool maximum, double* vertex) {
  const double d10 = x1 - x0, d12 = x1 - x2;
  const double num = d10 * d10 * (y1 - y2) - d12 * d12 * (y1 - y0);
  const double den = d10 * (y1 - y2) - d12 * (y1 - y0);
  if (std::abs(den) < 1e-300) return false;
  // Curvature sign: 2a = 2[(y2−y1)/(x2−x1) − (y1−y0)/(x1−x0)]/(x2−x0).
  const double a = ((y2 - y1) / (x2 - x1) - (y1 - y0) / (x1 - x0)) / (x2 - x0);
  if (maximum ? a >= 0 : a <= 0) return false;
  *vertex = x1 - 0.5 * num / den;
  return std::isfinite(*vertex);
}

// Nearest samples below and above `index` in working distance (−1 if none).
void Neighbours(const std::vector<Sample>& samples, int index, int* lower, int* upper) {
  *lower = *upper = -1;
  const double w = samples[index].wd_mm;
  for (int i = 0; i < static_cast<int>(samples.size()); ++i) {
    const double wi = samples[i].wd_mm;
    if (wi < w && (*lower < 0 || wi > samples[*lower].wd_mm)) *lower = i;
    if (wi > w && (*upper < 0 || wi < samples[*upper].wd_mm)) *upper = i;
  }
}

// Peak estimate from the best sample and its neighbours: vertex of 1/G
// (rational law eq. 4.40: 1/G is quadratic in W) or of G (quadratic model).
bool PeakFromNeighbours(const std::vector<Sample>& s, int lo, int b, int hi, bool rational,
                        double* peak) {
  if (lo < 0 || hi < 0) return false;
  const auto y = [&](int i) { return rational ? 1.0 / std::max(s[i].g, 1e-12) : s[i].g; };
  double v = 0;
  if (!ParabolaVertex(s[lo].wd_mm, y(lo), s[b].wd_mm, y(b), s[hi].wd_mm, y(hi), !rational, &v))
    return false;
  *peak = std::clamp(v, s[lo].wd_mm, s[hi].wd_mm);
  return true;
}

}  // namespace

std::string_view ToString(Method m) {
  switch (m) {
    case Method::kClosedLoop: return "closed-loop";
    case Method::kSearch: return "search";
    case Method::kBrent: return "brent";
    case Method::kModel: return "model";
  }
  return "?";
}

Result<Method> ParseMethod(std::string_view name) {
  for (Method m : {Method::kClosedLoop, Method::kSearch, Method::kBrent, Method::kModel})
    if (name == ToString(m)) return m;
  if (name.empty()) return Method::kClosedLoop;
  return InvalidInput("unknown autofocus method '" + std::string(name) +
                      "' (closed-loop | search | brent | model)");
}

std::string_view ToString(Outcome o) {
  switch (o) {
    case Outcome::kRunning: return "running";
    case Outcome::kConverged: return "converged";
    case Outcome::kNotConverged: return "not-converged";
    case Outcome::kRefused: return "refused";
    case Outcome::kCancelled: return "cancelled";
    case Outcome::kFailed: return "failed";
  }
  return "?";
}

bool ClosedLoopOptions::IsValid(std::string* why) const {
  std::ostringstream os;
  if (!(alpha > 0)) os << "closed_loop.alpha must be > 0";
  else if (!(gamma > 0 && gamma < alpha)) os << "closed_loop.gamma must be in (0, alpha)";
  else if (!(lambda > 0 && lambda <= 10)) os << "closed_loop.lambda must be in (0, 10]";
  else if (!(in_focus_sigma_px > 0)) os << "closed_loop.in_focus_sigma_px must be > 0";
  else if (!(probe_step_dof > 0)) os << "closed_loop.probe_step_dof must be > 0";
  else if (!(stop_step_dof > 0)) os << "closed_loop.stop_step_dof must be > 0";
  else if (!(max_step_fraction > 0 && max_step_fraction <= 1))
    os << "closed_loop.max_step_fraction must be in (0, 1]";
  else if (!(significance >= 0 && significance < 0.5))
    os << "closed_loop.significance must be in [0, 0.5)";
  else if (!(polish_step_dof >= 0 && polish_step_dof <= 5))
    os << "closed_loop.polish_step_dof must be in [0, 5]";
  else if (polish_image_limit < 3) os << "closed_loop.polish_image_limit must be >= 3";
  else if (!(approach_premove_dof >= 0 && approach_premove_dof <= 2))
    os << "closed_loop.approach_premove_dof must be in [0, 2]";
  if (why) *why = os.str();
  return os.str().empty();
}

bool SearchOptions::IsValid(std::string* why) const {
  const bool ok = coarse_steps > 0 && medium_steps > 0 && fine_steps > 0 &&
                  coarse_steps >= medium_steps && medium_steps >= fine_steps;
  if (why) *why = ok ? "" : "search steps must be positive and coarse >= medium >= fine";
  return ok;
}

bool BrentOptions::IsValid(std::string* why) const {
  const bool ok = tolerance_dof > 0;
  if (why) *why = ok ? "" : "brent.tolerance_dof must be > 0";
  return ok;
}

bool ModelOptions::IsValid(std::string* why) const {
  std::ostringstream os;
  if (initial_samples < 3 || initial_samples > 50) os << "model.initial_samples must be in [3, 50]";
  else if (!(tolerance_dof > 0)) os << "model.tolerance_dof must be > 0";
  if (why) *why = os.str();
  return os.str().empty();
}

bool SceneOptions::IsValid(std::string* why) const {
  std::ostringstream os;
  if (!(min_texture_std >= 0)) os << "scene.min_texture_std must be >= 0";
  else if (!(min_texture_to_noise >= 0)) os << "scene.min_texture_to_noise must be >= 0";
  else if (!(max_saturated_fraction > 0 && max_saturated_fraction <= 1))
    os << "scene.max_saturated_fraction must be in (0, 1]";
  if (why) *why = os.str();
  return os.str().empty();
}

bool Options::IsValid(std::string* why) const {
  std::string sub;
  std::ostringstream os;
  if (!(std::isfinite(wd_min_mm) && std::isfinite(wd_max_mm) && wd_min_mm > 0 &&
        wd_max_mm > wd_min_mm))
    os << "working-distance range must satisfy 0 < wd_min_mm < wd_max_mm (got " << wd_min_mm
       << ", " << wd_max_mm << ")";
  else if (!(depth_of_field_um > 0 && std::isfinite(depth_of_field_um)))
    os << "depth_of_field_um must be > 0 (got " << depth_of_field_um << ")";
  else if (depth_of_field_um * 1e-3 > wd_max_mm - wd_min_mm)
    os << "working-distance range (" << (wd_max_mm - wd_min_mm) * 1e3
       << " um) is smaller than one depth of field (" << depth_of_field_um << " um)";
  else if (max_images < 3) os << "max_images must be >= 3";
  else if (!(hysteresis_um >= 0 && hysteresis_clearance_um >= 0))
    os << "hysteresis_um and hysteresis_clearance_um must be >= 0";
  else if (roi.x < 0 || roi.y < 0 || roi.width < 0 || roi.height < 0)
    os << "roi must have non-negative origin and size";
  else if (!measure.IsValid(&sub) || !scene.IsValid(&sub) || !closed_loop.IsValid(&sub) ||
           !search.IsValid(&sub) || !brent.IsValid(&sub) || !model.IsValid(&sub))
    os << sub;
  if (why) *why = os.str();
  return os.str().empty();
}

Autofocus::Autofocus(const Options& options, SharpnessFn sharpness, FocusMeter meter)
    : options_(options), sharpness_(std::move(sharpness)), meter_(std::move(meter)) {}

Result<Autofocus> Autofocus::Create(const Options& options_in, SharpnessFn sharpness) {
  Options options = options_in;
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput(why);
  if (!options.focus_model) options.focus_model = std::make_shared<LinearFocusModel>(10.0);
  auto meter = FocusMeter::Create(options.measure);
  if (!meter.ok()) return meter.status();
  if (!sharpness) {
    auto g = MakeSharpness("gradient", options.measure);
    if (!g.ok()) return g.status();
    sharpness = std::move(g).value();
  }
  return Autofocus(options, std::move(sharpness), std::move(meter).value());
}

double Autofocus::Clamp(double wd_mm) const {
  return std::clamp(wd_mm, options_.wd_min_mm, options_.wd_max_mm);
}

StepOutput Autofocus::Start(double column_wd_mm) const {
  State s;
  s.method = options_.method;
  s.start_command_mm = s.command_mm = column_wd_mm;
  s.lens.half_width_um = 0.5 * options_.hysteresis_um;
  s.lens.effective_mm = column_wd_mm;  // unknown history: assume centred
  s.result_wd_mm = s.result_command_mm = column_wd_mm;
  return {Command{Command::kAcquire, {}}, std::move(s)};
}

// The pre-move (µm) of an approach from a given side: past the hysteresis
// and the clearance, and for the closed loop at least approach_premove_dof·DoF.
double Autofocus::PremoveUm() const {
  const double h_um = options_.hysteresis_um;
  const double known = h_um > 0 ? h_um + options_.hysteresis_clearance_um : 0.0;
  if (options_.method != Method::kClosedLoop) return known;
  return std::max(known, options_.closed_loop.approach_premove_dof * options_.depth_of_field_um);
}

StepOutput Autofocus::Acquire(State s, double target_mm, int approach) const {
  Command c{Command::kAcquire, {}};
  const double target = Clamp(target_mm);
  const auto move_to = [&](double wd_mm) {
    const double cmd = std::clamp(s.lens.CommandFor(Clamp(wd_mm)), options_.wd_min_mm, options_.wd_max_mm);
    if (cmd == s.command_mm) return;
    c.wd_mm.push_back(cmd);
    s.lens = s.lens.After(cmd);
    s.command_mm = cmd;
  };
  // Reach the target moving `approach`-wards: pre-move past it when needed.
  const int move = target > s.lens.effective_mm ? 1 : -1;
  const double pre_um = PremoveUm();
  if (approach != 0 && pre_um > 0 && move != approach) move_to(target - approach * pre_um * 1e-3);
  move_to(target);
  return {std::move(c), std::move(s)};
}

StepOutput Autofocus::Finish(State s, Outcome outcome, double target_mm,
                             std::string message) const {
  Command c{Command::kDone, {}};
  const double target = Clamp(target_mm);
  const double h_um = options_.hysteresis_um;
  if (outcome != Outcome::kRefused && std::abs(target - s.lens.effective_mm) > 1e-9) {
    // Approach the final WD from the side its reference frame was taken from,
    // so an error in the hysteresis estimate cancels (pre-move past it).
    int want = 0;
    if (s.best >= 0) want = s.samples[s.best].approach;
    const int move = target > s.lens.effective_mm ? 1 : -1;
    const double pre_um = options_.method == Method::kClosedLoop ? PremoveUm()
                          : h_um > 0 ? h_um + options_.hysteresis_clearance_um
                                     : 0.0;
    if (pre_um > 0 && want != 0 && move != want) {
      const double pre = target - want * pre_um * 1e-3;
      const double cmd = std::clamp(s.lens.CommandFor(Clamp(pre)), options_.wd_min_mm,
                                    options_.wd_max_mm);
      c.wd_mm.push_back(cmd);
      s.lens = s.lens.After(cmd);
      s.command_mm = cmd;
    }
    const double cmd =
        std::clamp(s.lens.CommandFor(target), options_.wd_min_mm, options_.wd_max_mm);
    if (cmd != s.command_mm) {
      c.wd_mm.push_back(cmd);
      s.lens = s.lens.After(cmd);
      s.command_mm = cmd;
    }
  }
  s.outcome = outcome;
  s.message = std::move(message);
  s.result_wd_mm = s.lens.effective_mm;
  s.result_command_mm = s.command_mm;
  s.confidence = Confidence(s, outcome);
  return {std::move(c), std::move(s)};
}

double Autofocus::Confidence(const State& s, Outcome outcome) const {
  // Prominence of the peak over the worst frame, halved when the best frame
  // is not bracketed by worse frames on both sides, halved again when the
  // method did not converge. 0 for refusals and failures.
  if (s.best < 0 || outcome == Outcome::kRefused || outcome == Outcome::kFailed) return 0;
  double g_min = s.samples[s.best].g;
  for (const Sample& x : s.samples) g_min = std::min(g_min, x.g);
  const double g_best = s.samples[s.best].g;
  if (!(g_best > 0)) return 0;
  double c = std::clamp((g_best - g_min) / g_best, 0.0, 1.0);
  int lo = -1, hi = -1;
  Neighbours(s.samples, s.best, &lo, &hi);
  if (lo < 0 || hi < 0) c *= 0.5;
  if (outcome != Outcome::kConverged) c *= 0.5;
  return c;
}

StepOutput Autofocus::Cancel(const State& state) const {
  if (state.done()) return {Command{Command::kDone, {}}, state};
  const double target = state.best >= 0 ? state.samples[state.best].wd_mm : state.lens.effective_mm;
  return Finish(state, Outcome::kCancelled, target,
                "cancelled after " + std::to_string(state.images) + " images; left at the best WD seen");
}

StepOutput Autofocus::Step(const Frame& frame, const State& state) const {
  if (state.done()) return {Command{Command::kDone, {}}, state};
  State s = state;
  const auto fail_target = [&] {
    return s.best >= 0 ? s.samples[s.best].wd_mm : s.lens.effective_mm;
  };
  auto measures = meter_.Measure(frame.image, options_.roi);
  if (!measures.ok())
    return Finish(std::move(s), Outcome::kFailed, fail_target(),
                  "bad frame: " + measures.status().message());
  auto g = sharpness_(frame.image, options_.roi);
  if (!g.ok() || !std::isfinite(g.value()))
    return Finish(std::move(s), Outcome::kFailed, fail_target(),
                  "sharpness failed: " + (g.ok() ? std::string("not finite") : g.status().message()));

  Sample smp;
  smp.wd_command_mm = s.command_mm;
  smp.wd_mm = s.lens.effective_mm;
  smp.approach = s.lens.direction;
  smp.g = g.value();
  smp.measures = measures.value();
  s.samples.push_back(smp);
  ++s.images;
  const int k = static_cast<int>(s.samples.size()) - 1;
  if (s.best < 0 || smp.g > s.samples[s.best].g) s.best = k;

  if (k == 0) {
    // Scene checks on the first frame, before any move: the column stays put.
    const FocusMeasures& m = smp.measures;
    const double to8 = 255.0 / m.full_scale;
    if (m.saturated_fraction > options_.scene.max_saturated_fraction)
      return Finish(std::move(s), Outcome::kRefused, s.start_command_mm,
                    "saturated scene: " + Fmt(100 * m.saturated_fraction, 3) +
                        "% of the ROI at 0 or full scale (limit " +
                        Fmt(100 * options_.scene.max_saturated_fraction, 3) +
                        "%); adjust brightness/contrast");
    const double tex = m.texture_std * to8;
    const double ratio = m.noise_std > 0 ? m.texture_std / m.noise_std : 1e9;
    if (tex < options_.scene.min_texture_std || ratio < options_.scene.min_texture_to_noise)
      return Finish(std::move(s), Outcome::kRefused, s.start_command_mm,
                    "texture-less scene: smoothed contrast " + Fmt(tex, 3) +
                        " grey levels (min " + Fmt(options_.scene.min_texture_std, 3) +
                        "), contrast/noise " + Fmt(ratio, 3) + " (min " +
                        Fmt(options_.scene.min_texture_to_noise, 3) + ")");
  }

  Next next;
  switch (options_.method) {
    case Method::kClosedLoop: next = NextClosedLoop(s); break;
    case Method::kSearch: next = NextSearch(s); break;
    case Method::kBrent: next = NextBrent(s); break;
    case Method::kModel: next = NextModel(s); break;
  }
  if (next.finish) return Finish(std::move(s), next.outcome, next.target_mm, next.message);
  if (s.images >= options_.max_images)
    return Finish(std::move(s), Outcome::kNotConverged, s.samples[s.best].wd_mm,
                  "image budget of " + std::to_string(options_.max_images) +
                      " exhausted; left at the best WD seen");
  return Acquire(std::move(s), next.target_mm, next.approach);
}

// ---------------------------------------------------------------- closed loop
namespace {

// Distance to focus predicted by the blur model (eq. 4.19 with
// ∂σ/∂W = α p / 2 = 1/D px per µm): |W − W*| ≈ σ_defocus · D.
double DefocusMm(const Sample& x, const ClosedLoopOptions& o, double dof_mm) {
  const double sig = x.measures.sigma_px, sf = o.in_focus_sigma_px;
  return sig > sf ? std::sqrt(sig * sig - sf * sf) * dof_mm : 0.0;
}

}  // namespace

Autofocus::Next Autofocus::NextClosedLoop(State& s) const {
  if (s.samples.size() == 1) return ClosedLoopProbe(s);
  if (s.cl.polishing) return ClosedLoopPolish(s);
  int lo = -1, hi = -1;
  Neighbours(s.samples, s.best, &lo, &hi);
  ClosedLoopDirection(s, lo, hi);
  const bool bracketed = lo >= 0 && hi >= 0;
  double step_mm = 0;
  if (ClosedLoopLawStep(s, bracketed, &step_mm))
    return ClosedLoopConverged(s, "converged: epsilon " + Fmt(s.cl.epsilon, 3) + " < gamma " +
                                      Fmt(options_.closed_loop.gamma, 3));
  return ClosedLoopMove(s, lo, hi, step_mm);
}

// First frame: the direction probe G(W0) vs G(W0 + dW) (§6.3, ERRATA on
// eq. 6.11), towards the middle of the range.
Autofocus::Next Autofocus::ClosedLoopProbe(State& s) const {
  const ClosedLoopOptions& o = options_.closed_loop;
  const double dof_mm = options_.depth_of_field_um * 1e-3;
  const double range_mm = options_.wd_max_mm - options_.wd_min_mm;
  const Sample& x = s.samples[0];
  int d0 = x.wd_mm < 0.5 * (options_.wd_min_mm + options_.wd_max_mm) ? 1 : -1;
  double probe = std::max(o.probe_step_dof * dof_mm, 0.1 * DefocusMm(x, o, dof_mm));
  probe = std::min(probe, 0.25 * range_mm);
  if (Clamp(x.wd_mm + d0 * probe) == x.wd_mm) d0 = -d0;
  s.cl.max_step_um = o.max_step_fraction * range_mm * 1e3;
  s.cl.current = 0;
  return Go(x.wd_mm + d0 * probe);
}

// Which way the peak lies: the probe's sign after the second frame; then a
// frame that is not the new best means the peak was passed (or not reached):
// reverse, and halve the step bound. Once the best frame is bracketed, the
// side the 1/G parabola through it and its neighbours points to.
void Autofocus::ClosedLoopDirection(State& s, int lo, int hi) const {
  const ClosedLoopOptions& o = options_.closed_loop;
  ClosedLoopState& cl = s.cl;
  const int k = static_cast<int>(s.samples.size()) - 1;
  if (k == 1) {
    const Sample &a = s.samples[0], &b = s.samples[1];
    const int d0 = b.wd_mm > a.wd_mm ? 1 : -1;
    const double rel = (b.g - a.g) / std::max({a.g, b.g, 1e-300});
    cl.dir = rel < -o.significance ? -d0 : d0;  // a tie keeps going towards the middle
  } else if (s.best != k) {
    cl.dir = -cl.dir;
    ++cl.reversals;
    const double stop_um = o.stop_step_dof * options_.depth_of_field_um;
    cl.max_step_um = std::max(stop_um, 0.5 * std::abs(s.samples[k].wd_mm - s.samples[cl.current].wd_mm) * 1e3);
  }
  cl.current = s.best;
  const double wb = s.samples[s.best].wd_mm;
  double v = 0;
  if (lo >= 0 && hi >= 0 && PeakFromNeighbours(s.samples, lo, s.best, hi, true, &v) && std::abs(v - wb) > 1e-12)
    cl.dir = v > wb ? 1 : -1;
}

// The control law on the best frame: ε = α e^(−βG) − γ (eq. 6.6) with the
// adaptive β = ln(α/γ)/Ĝ*, J_G = ∂G/∂σ · ∂σ/∂W (eq. 6.5; ∂G/∂σ from
// focus_measures.h, |∂σ/∂W| = 1/D), ξ = λε / ((ε+γ) β J_G) (eq. 6.9),
// ΔW = ξ Δt (eq. 6.10, Δt = one frame), never past the focus the blur model
// predicts, within the step bound. True when ε < γ with the peak bracketed.
bool Autofocus::ClosedLoopLawStep(State& s, bool bracketed, double* step_mm) const {
  const ClosedLoopOptions& o = options_.closed_loop;
  const double dof_mm = options_.depth_of_field_um * 1e-3;
  const double stop_mm = o.stop_step_dof * dof_mm;
  const Sample& b = s.samples[s.best];
  const FocusMeasures& m = b.measures;
  const double g = m.g_signal_per_px;
  double g_star = g;
  if (m.sigma_px > o.in_focus_sigma_px)
    g_star = g * (m.sigma_px * m.sigma_px) / (o.in_focus_sigma_px * o.in_focus_sigma_px);
  *step_mm = s.cl.max_step_um * 1e-3;  // no measurable gradient signal: the bound
  if (g > 0 && g_star > 0) {
    const double beta = std::log(o.alpha / o.gamma) / g_star;
    const double eps = o.alpha * std::exp(-beta * g) - o.gamma;
    s.cl.epsilon = s.epsilon = eps;
    if (eps < o.gamma && bracketed) return true;
    const double j_g = std::abs(m.dg_dsigma_per_px) / options_.depth_of_field_um;  // per µm
    const double xi_um = j_g > 0 ? o.lambda * std::max(eps, 0.0) / ((eps + o.gamma) * beta * j_g)
                                 : std::numeric_limits<double>::infinity();
    *step_mm = std::min(xi_um * 1e-3, std::max(DefocusMm(b, o, dof_mm), stop_mm));
  }
  *step_mm = std::min(*step_mm, s.cl.max_step_um * 1e-3);
  s.cl.xi_um = s.cl.dir * *step_mm * 1e3;
  return false;
}

// The next WD from the law's step: converged when the step falls below
// stop_step_dof·DoF or the bracket is that narrow; inside a bracket at most
// half-way to the neighbour; unbracketed at least the stop step.
Autofocus::Next Autofocus::ClosedLoopMove(State& s, int lo, int hi, double step_mm) const {
  const ClosedLoopOptions& o = options_.closed_loop;
  const double stop_mm = o.stop_step_dof * options_.depth_of_field_um * 1e-3;
  const double wb = s.samples[s.best].wd_mm;
  const int dir = s.cl.dir;
  if (lo >= 0 && hi >= 0) {
    if (step_mm < stop_mm)
      return ClosedLoopConverged(s, "converged: step " + Fmt(step_mm * 1e3, 3) + " um below " +
                                        Fmt(o.stop_step_dof, 3) + " DoF");
    const double edge = dir > 0 ? s.samples[hi].wd_mm : s.samples[lo].wd_mm;
    step_mm = std::min(step_mm, 0.5 * std::abs(edge - wb));
    if (std::abs(s.samples[hi].wd_mm - s.samples[lo].wd_mm) < 2 * stop_mm)
      return ClosedLoopConverged(s, "converged: peak bracketed within " +
                                        Fmt((s.samples[hi].wd_mm - s.samples[lo].wd_mm) * 1e3, 3) + " um");
  } else {
    step_mm = std::max(step_mm, stop_mm);  // unbracketed: keep looking for the far side
  }
  const double target = Clamp(wb + dir * step_mm);
  if (std::abs(target - wb) < 0.5 * stop_mm)
    return Stop(wb, Outcome::kNotConverged,
                "sharpness still rising at the working-distance limit " + Fmt(target, 6) + " mm");
  return Go(target);
}

// Converged with the peak bracketed: the vertex of 1/G through the best frame
// and its neighbours (eq. 4.40), then the polish around it when enabled and
// within the image limit.
Autofocus::Next Autofocus::ClosedLoopConverged(State& s, std::string why) const {
  const ClosedLoopOptions& o = options_.closed_loop;
  const Sample& b = s.samples[s.best];
  int lo = -1, hi = -1;
  Neighbours(s.samples, s.best, &lo, &hi);
  double v = b.wd_mm;
  if (o.refine_vertex) PeakFromNeighbours(s.samples, lo, s.best, hi, true, &v);
  const double delta_mm = o.polish_step_dof * options_.depth_of_field_um * 1e-3;
  const bool room = s.images + 2 <= std::min(o.polish_image_limit, options_.max_images);
  if (!(o.refine_vertex && delta_mm > 0 && room)) return Stop(v, Outcome::kConverged, std::move(why));
  ClosedLoopState& cl = s.cl;
  cl.polishing = true;
  cl.converged_reason = std::move(why);
  cl.polish_approach = b.approach != 0 ? b.approach : 1;
  // Both frames approached from the best frame's side: the first on that side.
  const double first = Clamp(v - cl.polish_approach * delta_mm);
  cl.polish_second_mm = Clamp(v + cl.polish_approach * delta_mm);
  cl.polish_frames_left = 1;
  return Go(first, cl.polish_approach);
}

// The polish frames, then the final vertex through the best frame and its
// neighbours (the polish frames when they bracket it).
Autofocus::Next Autofocus::ClosedLoopPolish(State& s) const {
  ClosedLoopState& cl = s.cl;
  if (cl.polish_frames_left > 0) {
    --cl.polish_frames_left;
    return Go(cl.polish_second_mm, cl.polish_approach);
  }
  int lo = -1, hi = -1;
  Neighbours(s.samples, s.best, &lo, &hi);
  double v = s.samples[s.best].wd_mm;
  const bool refined = PeakFromNeighbours(s.samples, lo, s.best, hi, true, &v);
  return Stop(v, Outcome::kConverged, cl.converged_reason + (refined ? "; polished" : "; polish not bracketed"));
}

// ---------------------------------------------------------------- three-fold search
std::vector<double> Autofocus::SearchPlan(double center_mm, double half_span_steps,
                                          double step) const {
  const FocusStepModel& fm = *options_.focus_model;
  std::vector<double> plan;
  const int n = static_cast<int>(std::floor(half_span_steps / step + 1e-9));
  const double fc = fm.StepsFromWdMm(center_mm);
  for (int i = -n; i <= n; ++i) {
    const double w = fm.WdMmFromSteps(fc + i * step);
    if (w >= options_.wd_min_mm - 1e-12 && w <= options_.wd_max_mm + 1e-12) plan.push_back(w);
  }
  std::sort(plan.begin(), plan.end());
  plan.erase(std::unique(plan.begin(), plan.end(),
                         [](double a, double b) { return std::abs(a - b) < 1e-9; }),
             plan.end());
  return plan;
}

Autofocus::Next Autofocus::NextSearch(State& s) const {
  const SearchOptions& o = options_.search;
  SearchState& ss = s.search;
  const int k = static_cast<int>(s.samples.size()) - 1;
  const FocusStepModel& fm = *options_.focus_model;
  if (k == 0) {
    // Pass 1: the whole range every `coarse_steps` focus steps.
    const double f0 = fm.StepsFromWdMm(options_.wd_min_mm), f1 = fm.StepsFromWdMm(options_.wd_max_mm);
    const double half = 0.5 * std::abs(f1 - f0);
    ss.plan_mm = SearchPlan(fm.WdMmFromSteps(0.5 * (f0 + f1)), half, o.coarse_steps);
    ss.pass = 0;
    ss.next = 0;
    ss.pass_begin = 1;
    if (ss.plan_mm.empty()) return Stop(s.samples[0].wd_mm, Outcome::kNotConverged, "empty search plan");
    return Go(ss.plan_mm[0]);
  }
  ++ss.next;
  if (ss.next < ss.plan_mm.size()) return Go(ss.plan_mm[ss.next]);
  // Pass complete: best frame of this pass.
  int b = ss.pass_begin;
  for (int i = ss.pass_begin; i <= k; ++i)
    if (s.samples[i].g > s.samples[b].g) b = i;
  if (ss.pass == 2)
    return Stop(s.samples[b].wd_mm, Outcome::kConverged, "three-fold search complete");
  const double span = ss.pass == 0 ? o.coarse_steps : o.medium_steps;
  const double step = ss.pass == 0 ? o.medium_steps : o.fine_steps;
  ++ss.pass;
  ss.plan_mm = SearchPlan(s.samples[b].wd_mm, span, step);
  ss.next = 0;
  ss.pass_begin = k + 1;
  return Go(ss.plan_mm[0]);
}

// ---------------------------------------------------------------- Brent
Autofocus::Next Autofocus::NextBrent(State& s) const {
  // Brent (1973) localmin on f(W) = −G(W), resumable: one evaluation per frame.
  BrentState& br = s.brent;
  const double tol = options_.brent.tolerance_dof * options_.depth_of_field_um * 1e-3;
  const double fu = -s.samples.back().g;
  if (!br.started) {
    br.started = true;
    br.a = options_.wd_min_mm;
    br.b = options_.wd_max_mm;
    br.x = br.w = br.v = Clamp(s.samples.back().wd_mm);
    br.fx = br.fw = br.fv = fu;
    br.d = br.e = 0;
  } else {
    const double u = br.u;
    if (fu <= br.fx) {
      (u < br.x ? br.b : br.a) = br.x;
      br.v = br.w; br.fv = br.fw;
      br.w = br.x; br.fw = br.fx;
      br.x = u; br.fx = fu;
    } else {
      (u < br.x ? br.a : br.b) = u;
      if (fu <= br.fw || br.w == br.x) {
        br.v = br.w; br.fv = br.fw;
        br.w = u; br.fw = fu;
      } else if (fu <= br.fv || br.v == br.x || br.v == br.w) {
        br.v = u; br.fv = fu;
      }
    }
  }
  const double m = 0.5 * (br.a + br.b);
  const double tol1 = 0.5 * tol, tol2 = 2 * tol1;
  if (std::abs(br.x - m) <= tol2 - 0.5 * (br.b - br.a))
    return Stop(br.x, Outcome::kConverged,
            "Brent converged: bracket " + Fmt((br.b - br.a) * 1e3, 3) + " um");
  bool golden = true;
  if (std::abs(br.e) > tol1) {
    // Parabolic step through x, w, v.
    double r = (br.x - br.w) * (br.fx - br.fv);
    double q = (br.x - br.v) * (br.fx - br.fw);
    double p = (br.x - br.v) * q - (br.x - br.w) * r;
    q = 2 * (q - r);
    if (q > 0) p = -p; else q = -q;
    const double e_prev = br.e;
    if (std::abs(p) < std::abs(0.5 * q * e_prev) && p > q * (br.a - br.x) && p < q * (br.b - br.x)) {
      br.e = br.d;
      br.d = p / q;
      const double u = br.x + br.d;
      if (u - br.a < tol2 || br.b - u < tol2) br.d = br.x < m ? tol1 : -tol1;
      golden = false;
    }
  }
  if (golden) {
    br.e = br.x < m ? br.b - br.x : br.a - br.x;
    br.d = kGolden * br.e;
  }
  br.u = br.x + (std::abs(br.d) >= tol1 ? br.d : (br.d > 0 ? tol1 : -tol1));
  return Go(br.u);
}

// ---------------------------------------------------------------- model fit
Autofocus::Next Autofocus::NextModel(State& s) const {
  const ModelOptions& o = options_.model;
  ModelState& ms = s.model;
  const double tol = o.tolerance_dof * options_.depth_of_field_um * 1e-3;
  const int k = static_cast<int>(s.samples.size()) - 1;
  if (k == 0) {
    // Uniform grid over the range; the grid point nearest the start frame is
    // replaced by the start frame itself.
    const int n = o.initial_samples;
    const double w0 = s.samples[0].wd_mm;
    const double span = options_.wd_max_mm - options_.wd_min_mm;
    int nearest = 0;
    std::vector<double> grid;
    for (int i = 0; i < n; ++i) grid.push_back(options_.wd_min_mm + (i + 0.5) * span / n);
    for (int i = 1; i < n; ++i)
      if (std::abs(grid[i] - w0) < std::abs(grid[nearest] - w0)) nearest = i;
    grid.erase(grid.begin() + nearest);
    ms.plan_mm = grid;
    ms.next = 0;
    return Go(ms.plan_mm[0]);
  }
  if (ms.next + 1 < ms.plan_mm.size()) return Go(ms.plan_mm[++ms.next]);
  ms.next = ms.plan_mm.size();

  const int b = s.best;
  int lo = -1, hi = -1;
  Neighbours(s.samples, b, &lo, &hi);
  const double wb = s.samples[b].wd_mm;
  if (lo < 0 || hi < 0) {
    // Best frame at the edge of what was sampled: look between it and the limit.
    const double limit = lo < 0 ? options_.wd_min_mm : options_.wd_max_mm;
    if (std::abs(limit - wb) < tol)
      return Stop(wb, Outcome::kNotConverged, "sharpness peak at the working-distance limit");
    return Go(0.5 * (limit + wb));
  }
  double pred = wb;
  if (!PeakFromNeighbours(s.samples, lo, b, hi, o.model == FitModel::kRational, &pred))
    pred = std::abs(s.samples[hi].wd_mm - wb) > std::abs(wb - s.samples[lo].wd_mm)
               ? 0.5 * (wb + s.samples[hi].wd_mm)
               : 0.5 * (wb + s.samples[lo].wd_mm);
  double nearest = std::numeric_limits<double>::infinity();
  for (const Sample& x : s.samples) nearest = std::min(nearest, std::abs(x.wd_mm - pred));
  const bool settled = ms.have_prediction && std::abs(pred - ms.last_prediction_mm) < tol;
  if (settled || nearest < 0.5 * tol)
    return Stop(pred, Outcome::kConverged,
            "model peak settled at " + Fmt(pred, 7) + " mm");
  ms.have_prediction = true;
  ms.last_prediction_mm = pred;
  return Go(pred);
}

}  // namespace semvs::autofocus
