// Image formation of the simulated SEM (see sim.h for the geometry and
// ../shared/brief/PHYSICS.md for the physics). One frame is:
//  1. per pixel, the beam ray (parallel or perspective) is intersected with
//     the sample's height field in the plate frame (fixed-point iteration);
//  2. the secondary-electron signal there = texture (box-filtered over the
//     pixel footprint: anti-aliasing) x 1/cos(theta) tilt yield x edge term;
//  3. per-pixel Gaussian defocus from the depth map (layered: a few blur
//     levels, linearly blended per pixel by that pixel's sigma);
//  4. gain/offset (with optional wander and steps), Poisson shot noise with
//     mean count proportional to dwell x current x averaging, Gaussian
//     detector noise, optional line correlation, 8-bit quantisation.
#include "semvs/imaging/sim.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "semvs/common/check.h"
#include "semvs/imaging/samples.h"

namespace semvs::sim {
namespace {

constexpr double kDefaultK = 0.00897;   // px/um/x at 1024 px (thesis Table 2.3)
constexpr double kLineFlybackUs = 20;   // per scan line
constexpr double kTwoPi = 6.283185307179586;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
double HashUniform(uint64_t seed, uint64_t i) {
  return (SplitMix64(seed ^ SplitMix64(i)) >> 11) * (1.0 / 9007199254740992.0);
}
double HashNormal(uint64_t seed, uint64_t i) {
  const double u1 = std::max(1e-300, HashUniform(seed, 2 * i));
  const double u2 = HashUniform(seed, 2 * i + 1);
  return std::sqrt(-2 * std::log(u1)) * std::cos(kTwoPi * u2);
}

// A smooth, zero-mean, unit-rms random function of time: four sinusoids with
// seeded frequencies around 1/period and seeded phases. Used for the slow
// drift random walk and the brightness wander (band-limited, continuous in t,
// so successive frames see a coherent path).
double SmoothWander(uint64_t seed, double t_s, double period_s) {
  double v = 0;
  for (int j = 0; j < 4; ++j) {
    const double f = (0.5 + 1.5 * HashUniform(seed, 10 + j)) / period_s;
    const double phase = kTwoPi * HashUniform(seed, 20 + j);
    v += std::sin(kTwoPi * f * t_s + phase);
  }
  return v * std::sqrt(2.0 / 4.0);
}

// Sum of the brightness steps that happened before t (a random walk of
// steps, one every `interval_s`).
double StepsUntil(uint64_t seed, double t_s, double interval_s) {
  const long long n = std::min<long long>(100000, static_cast<long long>(std::floor(t_s / interval_s)));
  double v = 0;
  for (long long i = 1; i <= n; ++i) v += HashNormal(seed, static_cast<uint64_t>(i));
  return v;
}

// Poisson deviate of mean lambda from a standard normal z (so the noise field
// can be drawn in bulk and line-correlated before the transform): exact
// inversion of the Poisson CDF at u = Phi(z) for small means, the normal
// approximation lambda + sqrt(lambda) z above 30 counts.
inline float PoissonFromNormal(double lambda, float z) {
  if (lambda <= 0) return 0;
  if (lambda >= 30) return static_cast<float>(lambda + std::sqrt(lambda) * z);
  const double u = 0.5 * std::erfc(-z * 0.7071067811865476);
  double p = std::exp(-lambda), cdf = p;
  int k = 0;
  while (u > cdf && k < 200) {
    ++k;
    p *= lambda / k;
    cdf += p;
  }
  return static_cast<float>(k);
}

bool Fail(std::string* why, const std::string& msg) {
  if (why) *why = msg;
  return false;
}

// Gaussian blur of `src` into `out` (reused between frames).
void BlurSigma(const cv::Mat& src, double sigma_px, cv::Mat& out) {
  if (sigma_px < 0.02) {
    src.copyTo(out);
    return;
  }
  if (sigma_px < 0.7) {
    // A sampled Gaussian degenerates to a delta below ~0.5 px, which would make
    // the whole depth of field look identical. Use the 3-tap kernel
    // [a, 1 - 2a, a] with the same variance (2a = sigma^2), so the blur (and
    // any sharpness measure) keeps changing smoothly through focus.
    const float a = static_cast<float>(0.5 * sigma_px * sigma_px);
    const cv::Mat k = (cv::Mat_<float>(3, 1) << a, 1 - 2 * a, a);
    cv::sepFilter2D(src, out, CV_32F, k, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    return;
  }
  if (sigma_px <= 6) {
    cv::GaussianBlur(src, out, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_REFLECT);
    return;
  }
  // Large blur: filter at reduced resolution (the result is smooth anyway).
  int d = 1;
  while (sigma_px / (2 * d) >= 3) d *= 2;
  thread_local cv::Mat small;
  cv::resize(src, small, cv::Size((src.cols + d - 1) / d, (src.rows + d - 1) / d), 0, 0, cv::INTER_AREA);
  const double s_small = std::sqrt(std::max(0.25, sigma_px * sigma_px - d * d / 4.0)) / d;
  cv::GaussianBlur(small, small, cv::Size(0, 0), s_small, s_small, cv::BORDER_REFLECT);
  cv::resize(small, out, src.size(), 0, 0, cv::INTER_LINEAR);
}

// Per-pixel defocus, layered: blur the sharp signal at L sigmas spanning the
// frame's range and blend the two levels bracketing each pixel's sigma.
void LayeredDefocus(const cv::Mat& sharp, const cv::Mat& sigma_px, cv::Mat& out) {
  double smin = 0, smax = 0;
  cv::minMaxLoc(sigma_px, &smin, &smax);
  if (smax < 0.02) {
    sharp.copyTo(out);
    return;
  }
  if (smax - smin < 0.1) {
    BlurSigma(sharp, 0.5 * (smin + smax), out);
    return;
  }
  const int levels = std::clamp(static_cast<int>(std::ceil((smax - smin) / 0.4)) + 1, 2, 8);
  const double step = (smax - smin) / (levels - 1);
  // Thread-local scratch, accessed through a reference: the parallel_for_
  // workers must see this thread's buffers, not their own.
  thread_local std::vector<cv::Mat> tl_blurred;
  std::vector<cv::Mat>& blurred = tl_blurred;
  blurred.resize(levels);
  for (int k = 0; k < levels; ++k) BlurSigma(sharp, smin + k * step, blurred[k]);
  out.create(sharp.size(), CV_32F);
  cv::parallel_for_(cv::Range(0, sharp.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* s = sigma_px.ptr<float>(y);
      float* o = out.ptr<float>(y);
      for (int x = 0; x < sharp.cols; ++x) {
        const double f = (s[x] - smin) / step;
        const int k = std::clamp(static_cast<int>(f), 0, levels - 2);
        const float t = static_cast<float>(std::clamp(f - k, 0.0, 1.0));
        o[x] = (1 - t) * blurred[k].ptr<float>(y)[x] + t * blurred[k + 1].ptr<float>(y)[x];
      }
    }
  });
}

}  // namespace

// ---------------------------------------------------------------- options

bool ColumnState::IsValid(std::string* why) const {
  if (!(magnification >= 10 && magnification <= 1e6)) return Fail(why, "magnification must be in [10, 1e6]");
  if (!(working_distance_mm >= 1 && working_distance_mm <= 60)) return Fail(why, "working_distance_mm must be in [1, 60]");
  if (!(dwell_time_us >= 0.05 && dwell_time_us <= 1000)) return Fail(why, "dwell_time_us must be in [0.05, 1000]");
  if (!(probe_current_pa >= 0.1 && probe_current_pa <= 1e5)) return Fail(why, "probe_current_pa must be in [0.1, 1e5]");
  if (frame_averaging < 1 || frame_averaging > 64) return Fail(why, "frame_averaging must be in [1, 64]");
  if (width < 16 || width > 4096 || height < 16 || height > 4096) return Fail(why, "frame size must be in [16, 4096] px");
  return true;
}

double ColumnState::PixelsPerUm() const { return kDefaultK * magnification * width / 1024.0; }

double ColumnState::FrameTimeS() const {
  return (dwell_time_us * width + kLineFlybackUs) * height * frame_averaging * 1e-6;
}

bool PhysicsOptions::IsValid(std::string* why) const {
  if (!(k_px_per_um_per_x_at_1024 > 0)) return Fail(why, "k must be positive");
  if (!(aperture_radius_um > 0)) return Fail(why, "aperture_radius_um must be positive");
  if (!(probe_size_um >= 0)) return Fail(why, "probe_size_um must be >= 0");
  if (!(nominal_wd_mm > 0)) return Fail(why, "nominal_wd_mm must be positive");
  if (!(electrons_per_pa_us > 0)) return Fail(why, "electrons_per_pa_us must be positive");
  if (!(detector_noise >= 0)) return Fail(why, "detector_noise must be >= 0");
  if (!(line_correlation >= 0 && line_correlation < 1)) return Fail(why, "line_correlation must be in [0, 1)");
  if (!(contrast > 0)) return Fail(why, "contrast must be positive");
  if (!(lens_hysteresis_um >= 0)) return Fail(why, "lens_hysteresis_um must be >= 0");
  if (!(edge_gain >= 0 && max_tilt_factor >= 1)) return Fail(why, "edge_gain >= 0 and max_tilt_factor >= 1 required");
  if (!(wander_period_s > 0 && step_interval_s > 0)) return Fail(why, "wander_period_s and step_interval_s must be positive");
  if (!(drift_walk_um >= 0 && wander_gain >= 0 && wander_offset >= 0 && step_size >= 0))
    return Fail(why, "drift/wander/step amplitudes must be >= 0");
  for (double v : {brightness, drift_rate_x_um_per_s, drift_rate_y_um_per_s, wd_rotation_rad_per_mm, wd_scale_per_mm})
    if (!std::isfinite(v)) return Fail(why, "brightness, drift rates and wd_rotation/scale must be finite");
  if (!(blur_margin_grid >= 1 && blur_margin_grid <= 64)) return Fail(why, "blur_margin_grid must be in [1, 64]");
  if (!(blur_margin_sigmas > 0 && blur_margin_sigmas <= 10)) return Fail(why, "blur_margin_sigmas must be in (0, 10]");
  if (!(max_blur_margin_px >= 0 && max_blur_margin_px <= 512))
    return Fail(why, "max_blur_margin_px must be in [0, 512]");
  return true;
}

Eigen::Isometry3d DefaultCameraTStage(double nominal_wd_mm) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  T.translation() = Eigen::Vector3d(0, 0, nominal_wd_mm * 1000.0);
  return T;
}

LensHysteresisState StepLensHysteresis(double commanded_wd_mm, double hysteresis_um,
                                       const LensHysteresisState& state) {
  LensHysteresisState next = state;
  const double eps_mm = 1e-9;
  const double previous_command = state.effective_wd_mm + state.last_direction * hysteresis_um * 0.5e-3;
  if (state.last_direction == 0 && state.effective_wd_mm == 0) {
    next.effective_wd_mm = commanded_wd_mm;  // first command: no history
    return next;
  }
  if (commanded_wd_mm > previous_command + eps_mm) next.last_direction = 1;
  if (commanded_wd_mm < previous_command - eps_mm) next.last_direction = -1;
  next.effective_wd_mm = commanded_wd_mm - next.last_direction * hysteresis_um * 0.5e-3;
  return next;
}

// ---------------------------------------------------------------- Microscope

Microscope::Microscope(const Scenario& scenario) : scenario_(scenario) {
  std::string why;
  SEMVS_THROW_UNLESS(scenario_.sample != nullptr, "scenario '" << scenario_.name << "' has no sample");
  SEMVS_THROW_UNLESS(scenario_.column.IsValid(&why), "scenario column: " << why);
  SEMVS_THROW_UNLESS(scenario_.physics.IsValid(&why), "scenario physics: " << why);
  // The optical axis must meet the sample in front of the pole piece at the
  // goal pose (catches a hand-built Scenario left with camera_T_stage = Identity).
  bool in_front = false;
  try {
    in_front = InFocusWorkingDistanceMm(scenario_.goal_pose) > 0;
  } catch (const InputError&) {
  }
  SEMVS_THROW_UNLESS(in_front, "scenario '" << scenario_.name
                                            << "': the beam does not meet the sample in front of the column at the "
                                               "goal pose (camera_T_stage: use DefaultCameraTStage(W0))");
}

double Microscope::PixelsPerUm(const ColumnState& column) const {
  return scenario_.physics.k_px_per_um_per_x_at_1024 * column.magnification * column.width / 1024.0;
}

double Microscope::DefocusSigmaPx(const ColumnState& column, double depth_um) const {
  const double w_um = column.working_distance_mm * 1000.0;
  const double alpha = scenario_.physics.aperture_radius_um / w_um;  // beam half-angle
  const double blur_um = 0.5 * alpha * std::abs(depth_um - w_um);
  const double probe = scenario_.physics.probe_size_um;
  return std::sqrt(probe * probe + blur_um * blur_um) * PixelsPerUm(column);
}

double Microscope::DepthOfFieldUm(const ColumnState& column) const {
  // Eq. 1.2: D = 2 s / alpha, s = pixel size on the sample, alpha = R_a / W.
  const double alpha = scenario_.physics.aperture_radius_um / (column.working_distance_mm * 1000.0);
  return 2.0 / PixelsPerUm(column) / alpha;
}

namespace {

// The camera-frame ray of each pixel, in plate coordinates, as affine
// functions of (u, v): origin o = o0 + u ou + v ov, direction d = d0 + u du + v dv,
// with the direction's camera z component 1 so the ray parameter t is Z_c.
struct RayField {
  Eigen::Vector3d o0, ou, ov, d0, du, dv;
};

struct FrameGeometry {
  RayField rays;
  double p_px_per_um = 0;   // parallel pixel scale (perspective: at Z_c = W0)
  double f_px = 0;          // perspective focal length (px), 0 in parallel
  double image_scale = 1;   // WD-dependent image scale (1 when off)
};

FrameGeometry MakeGeometry(const Scenario& sc, double p, const Pose6& pose, const ColumnState& col,
                           double drift_x_um, double drift_y_um, int margin) {
  const PhysicsOptions& ph = sc.physics;
  FrameGeometry g;
  g.p_px_per_um = p;
  // stage_T_plate = Trans(q.t) Trans(pivot) R(q.r) Trans(-pivot).
  Eigen::Isometry3d R = pose.ToIsometry();
  R.translation().setZero();
  Eigen::Isometry3d stage_T_plate = Eigen::Translation3d(Eigen::Vector3d(pose.x_um, pose.y_um, pose.z_um)) *
                                    Eigen::Translation3d(sc.pivot_um) * R *
                                    Eigen::Translation3d(-sc.pivot_um);
  const Eigen::Isometry3d plate_T_camera = (sc.camera_T_stage * stage_T_plate).inverse();
  const Eigen::Matrix3d A = plate_T_camera.linear();
  const Eigen::Vector3d b = plate_T_camera.translation();

  // Small rotation and scale of the image with the WD change (§6.4.3).
  double theta = 0, scale = 1;
  if (ph.wd_rotation_scale) {
    const double dw_mm = col.working_distance_mm - ph.nominal_wd_mm;
    theta = ph.wd_rotation_rad_per_mm * dw_mm;
    scale = 1 + ph.wd_scale_per_mm * dw_mm;
  }
  g.image_scale = scale;
  // Ideal (unrotated, unscaled) centred coordinates of padded pixel (u, v):
  // [a; b] = R(-theta) ([u; v] - c) / scale.
  const double u0 = 0.5 * (col.width - 1) + margin, v0 = 0.5 * (col.height - 1) + margin;
  const double c = std::cos(theta) / scale, s = std::sin(theta) / scale;
  // a = c (u-u0) + s (v-v0), b = -s (u-u0) + c (v-v0)
  const Eigen::Vector2d da_du(c, -s), da_dv(s, c);  // d(a,b)/du, d(a,b)/dv
  const Eigen::Vector2d ab0 = -u0 * da_du - v0 * da_dv;

  if (col.projection == Projection::kParallel) {
    // Camera origin (X_c, Y_c, 0) = (a/p - drift_x, b/p - drift_y, 0), direction (0, 0, 1).
    auto origin_of = [&](const Eigen::Vector2d& ab, bool affine_part) {
      Eigen::Vector3d oc(ab.x() / p, ab.y() / p, 0);
      if (!affine_part) oc -= Eigen::Vector3d(drift_x_um, drift_y_um, 0);
      return affine_part ? Eigen::Vector3d(A * oc) : Eigen::Vector3d(A * oc + b);
    };
    g.rays.o0 = origin_of(ab0, false);
    g.rays.ou = origin_of(da_du, true);
    g.rays.ov = origin_of(da_dv, true);
    g.rays.d0 = A * Eigen::Vector3d(0, 0, 1);
    g.rays.du.setZero();
    g.rays.dv.setZero();
  } else {
    // Pinhole at the pole piece: direction (a/f - drift_x/W0, b/f - drift_y/W0, 1),
    // f = p W0 so that p = f / Z_c at the nominal distance.
    const double w0_um = ph.nominal_wd_mm * 1000.0;
    g.f_px = p * w0_um;
    g.rays.o0 = b;
    g.rays.ou.setZero();
    g.rays.ov.setZero();
    g.rays.d0 = A * Eigen::Vector3d(ab0.x() / g.f_px - drift_x_um / w0_um, ab0.y() / g.f_px - drift_y_um / w0_um, 1);
    g.rays.du = A * Eigen::Vector3d(da_du.x() / g.f_px, da_du.y() / g.f_px, 0);
    g.rays.dv = A * Eigen::Vector3d(da_dv.x() / g.f_px, da_dv.y() / g.f_px, 0);
  }
  return g;
}

struct SurfaceHit {
  bool hit = false;
  double depth_um = 0;
  float x_um = 0, y_um = 0;
  Sample::Surface surface;
  Eigen::Vector3d dir;
};

// `t_guess`: a starting ray parameter (the neighbouring pixel's depth), or
// NaN to start from the plane z = 0.
inline SurfaceHit IntersectRay(const Sample& sample, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                               double t_guess = std::numeric_limits<double>::quiet_NaN()) {
  SurfaceHit h;
  h.dir = d;
  if (std::abs(d.z()) < 1e-6) return h;  // grazing: no hit
  // Plane z = 0 first, then Newton on f(t) = o_z + t d_z - h(o_xy + t d_xy),
  // f'(t) = d_z - grad h . d_xy (a fixed-point step where f' is small: steep
  // walls seen at grazing angles). A beam along the plate normal converges
  // after one evaluation, the stage's tilts after two or three.
  double t = -o.z() / d.z();
  if (!sample.flat() && std::isfinite(t_guess)) t = t_guess;
  h.x_um = static_cast<float>(o.x() + t * d.x());
  h.y_um = static_cast<float>(o.y() + t * d.y());
  if (!sample.flat()) {
    for (int it = 0; it < 8; ++it) {
      h.surface = sample.SurfaceAt(h.x_um, h.y_um);
      const Sample::Surface& sf = h.surface;
      const double f = o.z() + t * d.z() - sf.height_um;
      const double df = d.z() - (sf.dhdx * d.x() + sf.dhdy * d.y());
      const double dt = std::abs(df) > 0.2 * std::abs(d.z()) ? -f / df : -f / d.z();
      t += dt;
      const double moved_um = std::abs(dt) * (std::abs(d.x()) + std::abs(d.y()));
      h.x_um = static_cast<float>(o.x() + t * d.x());
      h.y_um = static_cast<float>(o.y() + t * d.y());
      if (moved_um < 1e-3) break;  // 1 nm: the surface sample above is still valid
    }
  }
  h.hit = t > 0;
  h.depth_um = t;  // the direction's camera z is 1: t = Z_c
  return h;
}

}  // namespace

double Microscope::InFocusWorkingDistanceMm(const Pose6& stage_pose) const {
  ColumnState col = scenario_.column;
  const FrameGeometry g = MakeGeometry(scenario_, PixelsPerUm(col), stage_pose, col, 0, 0, 0);
  const double u0 = 0.5 * (col.width - 1), v0 = 0.5 * (col.height - 1);
  const Eigen::Vector3d o = g.rays.o0 + u0 * g.rays.ou + v0 * g.rays.ov;
  const Eigen::Vector3d d = g.rays.d0 + u0 * g.rays.du + v0 * g.rays.dv;
  const SurfaceHit h = IntersectRay(*scenario_.sample, o, d);
  SEMVS_THROW_UNLESS(h.hit, "the optical axis does not meet the sample at this pose");
  return h.depth_um / 1000.0;
}

namespace {

double DriftX(const Scenario& sc, double t_s) {
  const PhysicsOptions& ph = sc.physics;
  return ph.drift_rate_x_um_per_s * t_s + ph.drift_walk_um * SmoothWander(sc.seed ^ 0xd1, t_s, 120);
}
double DriftY(const Scenario& sc, double t_s) {
  const PhysicsOptions& ph = sc.physics;
  return ph.drift_rate_y_um_per_s * t_s + ph.drift_walk_um * SmoothWander(sc.seed ^ 0xd2, t_s, 120);
}

struct RenderRequest {
  const Scenario* scenario;
  double p;
  Pose6 pose;
  ColumnState column;
  bool noise;
  uint64_t seed;
  double time_s;
};

// Time effects (off in the noise-free render), driven by the scenario seed so
// consecutive frames follow one coherent path: drift, brightness wander, steps.
struct TimeEffects {
  double drift_x = 0, drift_y = 0, gain = 1, offset = 0;
};

TimeEffects TimeEffectsAt(const Scenario& sc, bool timed, double t_s) {
  const PhysicsOptions& ph = sc.physics;
  TimeEffects te;
  te.gain = ph.contrast;
  te.offset = ph.brightness;
  if (timed && ph.drift) {
    te.drift_x = DriftX(sc, t_s);
    te.drift_y = DriftY(sc, t_s);
  }
  if (timed && ph.brightness_wander) {
    te.gain *= 1 + ph.wander_gain * SmoothWander(sc.seed ^ 0xb1, t_s, ph.wander_period_s);
    te.offset += ph.wander_offset * SmoothWander(sc.seed ^ 0xb2, t_s, ph.wander_period_s);
  }
  if (timed && ph.brightness_steps) {
    te.gain *= std::max(0.05, 1 + ph.step_size * StepsUntil(sc.seed ^ 0x51, t_s, ph.step_interval_s));
    te.offset += ph.step_size * StepsUntil(sc.seed ^ 0x52, t_s, ph.step_interval_s);
  }
  return te;
}

// Margin (px) so the blur near the frame border sees the sample beyond it:
// blur_margin_sigmas x the largest sigma (+0.5 px) found on a grid of rays,
// at most max_blur_margin_px (PhysicsOptions).
int BlurMarginPx(const RenderRequest& rq, const TimeEffects& te, double alpha, double w_um) {
  const Scenario& sc = *rq.scenario;
  const ColumnState& col = rq.column;
  const FrameGeometry g = MakeGeometry(sc, rq.p, rq.pose, col, te.drift_x, te.drift_y, 0);
  const int n = sc.physics.blur_margin_grid;
  double smax = 0;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double u = (col.width - 1) * i / double(n), v = (col.height - 1) * j / double(n);
      const SurfaceHit h = IntersectRay(*sc.sample, g.rays.o0 + u * g.rays.ou + v * g.rays.ov,
                                        g.rays.d0 + u * g.rays.du + v * g.rays.dv);
      if (!h.hit) continue;
      const double p_local = g.f_px > 0 ? g.f_px / h.depth_um : rq.p;
      smax = std::max(smax, 0.5 * alpha * std::abs(h.depth_um - w_um) * p_local * g.image_scale);
    }
  }
  smax = std::hypot(smax, sc.physics.probe_size_um * rq.p) + 0.5;
  return std::min(sc.physics.max_blur_margin_px, static_cast<int>(std::ceil(sc.physics.blur_margin_sigmas * smax)));
}

// SE yield of a surface point seen along `beam`: ~ 1/cos(theta) (theta between
// the surface normal and the beam, capped at max_tilt), times the edge effect
// (more SE escape on convex edges: negative Laplacian).
inline float TiltEdgeFactor(const Sample::Surface& sf, const Eigen::Vector3d& beam, float max_tilt, float edge_gain) {
  const double nz = 1.0 / std::sqrt(1.0 + sf.dhdx * sf.dhdx + sf.dhdy * sf.dhdy);
  const double cos_t = std::abs((-sf.dhdx * beam.x() - sf.dhdy * beam.y() + beam.z()) * nz);
  float tilt = static_cast<float>(1.0 / std::max(cos_t, 1e-3));
  tilt = std::min(tilt, max_tilt);
  const float edge = 1.0f + std::min(1.0f, edge_gain * std::max(0.0f, -sf.laplacian_per_um));
  return tilt * edge;
}

// Ray-traces the sharp signal, the depth Z_c (um) and the blur sigma (px) of
// every pixel of the (margin-extended) frame.
void TraceSharp(const Scenario& sc, const FrameGeometry& g, double p, double alpha, double w_um, cv::Mat& sharp,
                cv::Mat& depth, cv::Mat& sigma) {
  const PhysicsOptions& ph = sc.physics;
  const Sample& sample = *sc.sample;
  const int W = sharp.cols;
  const double probe2 = ph.probe_size_um * ph.probe_size_um;
  const float max_tilt = static_cast<float>(ph.max_tilt_factor);
  const float edge_gain = static_cast<float>(ph.edge_gain);
  const bool contrast_on = ph.edge_tilt_contrast;
  const bool perspective = g.f_px > 0;
  const Eigen::Vector3d beam_parallel = g.rays.d0.normalized();
  const double p_parallel = p * g.image_scale;
  const float footprint_parallel = static_cast<float>(1.0 / p_parallel / std::max(0.3, std::abs(beam_parallel.z())));
  cv::parallel_for_(cv::Range(0, sharp.rows), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      float* s_row = sharp.ptr<float>(v);
      float* z_row = depth.ptr<float>(v);
      float* b_row = sigma.ptr<float>(v);
      const Eigen::Vector3d o_v = g.rays.o0 + v * g.rays.ov;
      const Eigen::Vector3d d_v = g.rays.d0 + v * g.rays.dv;
      double t_prev = std::numeric_limits<double>::quiet_NaN();  // warm start along the line
      for (int u = 0; u < W; ++u) {
        const Eigen::Vector3d o = o_v + u * g.rays.ou;
        const Eigen::Vector3d d = d_v + u * g.rays.du;
        const SurfaceHit h = IntersectRay(sample, o, d, t_prev);
        t_prev = h.hit ? h.depth_um : std::numeric_limits<double>::quiet_NaN();
        if (!h.hit) {
          s_row[u] = z_row[u] = b_row[u] = 0;
          continue;
        }
        // Parallel: one beam direction and pixel scale for the whole frame.
        const Eigen::Vector3d beam = perspective ? Eigen::Vector3d(d.normalized()) : beam_parallel;
        const double p_local = perspective ? g.f_px / h.depth_um * g.image_scale : p_parallel;
        // Footprint of the pixel on the (mean) sample plane: anti-aliasing.
        const float footprint = perspective ? static_cast<float>(1.0 / p_local / std::max(0.3, std::abs(beam.z())))
                                            : footprint_parallel;
        float signal = sample.Albedo(h.x_um, h.y_um, footprint);
        if (contrast_on) signal *= TiltEdgeFactor(h.surface, beam, max_tilt, edge_gain);
        s_row[u] = signal;
        z_row[u] = static_cast<float>(h.depth_um);
        // sigma_um = sqrt(probe^2 + (alpha/2 |Z_c - W|)^2)  (defocus cone)
        const double blur_um = 0.5 * alpha * std::abs(h.depth_um - w_um);
        b_row[u] = static_cast<float>((probe2 > 0 ? std::sqrt(probe2 + blur_um * blur_um) : blur_um) * p_local);
      }
    }
  });
}

// Grey levels 255 (offset + gain signal) of the blurred signal `s`, with shot
// noise n ~ Poisson(N s) (N = e/(pA us) * I * dwell * averaging counts for
// full-scale signal) and detector noise sigma / sqrt(averaging), line-correlated.
// Blocks of kNoiseBlockLines lines, each with its own generator seeded from
// (seed, block): parallel, and the bytes do not depend on the number of threads.
constexpr int kNoiseBlockLines = 16;
void ComposeGrey(const cv::Mat& s, const RenderRequest& rq, const TimeEffects& te, SimImage* out) {
  const PhysicsOptions& ph = rq.scenario->physics;
  const ColumnState& col = rq.column;
  out->signal.create(col.height, col.width, CV_32F);
  out->frame.image.create(col.height, col.width, CV_8U);
  const double n_full = ph.electrons_per_pa_us * col.probe_current_pa * col.dwell_time_us * col.frame_averaging;
  const double det = ph.detector_noise / std::sqrt(static_cast<double>(col.frame_averaging));
  const float rho = static_cast<float>(ph.line_correlation);
  const float innov = std::sqrt(1 - rho * rho);
  const double gain = te.gain, offset = te.offset;
  const int blocks = (col.height + kNoiseBlockLines - 1) / kNoiseBlockLines;
  cv::parallel_for_(cv::Range(0, blocks), [&](const cv::Range& range) {
    std::vector<float> z1(col.width), z2(col.width);
    for (int b = range.start; b < range.end; ++b) {
      cv::RNG rng(SplitMix64(rq.seed ^ SplitMix64(static_cast<uint64_t>(b) + 1)) | 1);
      for (int y = b * kNoiseBlockLines; y < std::min(col.height, (b + 1) * kNoiseBlockLines); ++y) {
        const float* a = s.ptr<float>(y);
        float* sig = out->signal.ptr<float>(y);
        uchar* o = out->frame.image.ptr<uchar>(y);
        for (int x = 0; x < col.width; ++x) sig[x] = static_cast<float>(255.0 * (offset + gain * a[x]));
        if (!rq.noise) {
          for (int x = 0; x < col.width; ++x) o[x] = cv::saturate_cast<uchar>(sig[x]);
          continue;
        }
        cv::Mat r1(1, col.width, CV_32F, z1.data()), r2(1, col.width, CV_32F, z2.data());
        rng.fill(r1, cv::RNG::NORMAL, 0, 1);
        rng.fill(r2, cv::RNG::NORMAL, 0, 1);
        if (rho > 0) {
          // AR(1) along the scan line; keeps unit variance.
          for (int x = 1; x < col.width; ++x) {
            z1[x] = rho * z1[x - 1] + innov * z1[x];
            z2[x] = rho * z2[x - 1] + innov * z2[x];
          }
        }
        for (int x = 0; x < col.width; ++x) {
          const double lambda = n_full * std::max(0.0f, a[x]);
          const double counts = PoissonFromNormal(lambda, z1[x]);
          o[x] = cv::saturate_cast<uchar>(255.0 * (offset + gain * counts / n_full) + det * z2[x]);
        }
      }
    }
  });
}

// Trace, defocus (layered), grey levels and noise, then the frame's metadata.
SimImage RenderFrame(const RenderRequest& rq) {
  const Scenario& sc = *rq.scenario;
  const ColumnState& col = rq.column;
  std::string why;
  SEMVS_THROW_UNLESS(col.IsValid(&why), "column: " << why);
  SEMVS_THROW_UNLESS(rq.pose.AllFinite(), "stage pose is not finite");
  const double w_um = col.working_distance_mm * 1000.0;
  const double alpha = sc.physics.aperture_radius_um / w_um;  // beam half-angle R_a / W
  const TimeEffects te = TimeEffectsAt(sc, rq.noise, rq.time_s);
  const int margin = BlurMarginPx(rq, te, alpha, w_um);
  const FrameGeometry g = MakeGeometry(sc, rq.p, rq.pose, col, te.drift_x, te.drift_y, margin);
  // Scratch buffers reused between frames (no per-frame page faults).
  // (Thread-local, used through references so the parallel_for_ workers
  // see this thread's buffers.)
  thread_local cv::Mat tl_sharp, tl_depth, tl_sigma, tl_blurred;
  cv::Mat &sharp = tl_sharp, &depth = tl_depth, &sigma = tl_sigma, &blurred = tl_blurred;
  const int W = col.width + 2 * margin, H = col.height + 2 * margin;
  sharp.create(H, W, CV_32F);
  depth.create(H, W, CV_32F);
  sigma.create(H, W, CV_32F);
  TraceSharp(sc, g, rq.p, alpha, w_um, sharp, depth, sigma);
  LayeredDefocus(sharp, sigma, blurred);
  const cv::Rect roi(margin, margin, col.width, col.height);
  SimImage out;
  out.depth_um = depth(roi).clone();
  out.sigma_px = sigma(roi).clone();
  ComposeGrey(blurred(roi), rq, te, &out);
  out.frame.stamp_s = rq.time_s;
  out.frame.pixel_size_um = 1.0 / rq.p;
  out.frame.magnification = col.magnification;
  out.frame.working_distance_mm = col.working_distance_mm;
  out.frame.dwell_time_us = col.dwell_time_us;
  out.frame.stage_pose = rq.pose;
  return out;
}

}  // namespace

SimImage Microscope::Render(const Pose6& stage_pose, const ColumnState& column, uint64_t seed,
                            double time_s) const {
  return RenderFrame({&scenario_, PixelsPerUm(column), stage_pose, column, true, seed, time_s});
}

SimImage Microscope::RenderNoiseFree(const Pose6& stage_pose, const ColumnState& column) const {
  return RenderFrame({&scenario_, PixelsPerUm(column), stage_pose, column, false, 0, 0});
}

SimImage Microscope::RenderDuringMotion(const std::function<Pose6(double)>& pose_at, const ColumnState& column,
                                        uint64_t seed, double time_s, int bands) const {
  SEMVS_THROW_UNLESS(bands >= 1 && bands <= column.height, "bands must be in [1, frame height], got " << bands);
  const double frame_s = column.FrameTimeS();
  const int h = column.height;
  SimImage out;
  for (int b = 0; b < bands; ++b) {
    const int y0 = b * h / bands, y1 = (b + 1) * h / bands;
    const double t = frame_s * (0.5 * (y0 + y1)) / h;  // the band's middle line
    SimImage band = Render(pose_at(t), column, seed, time_s + t);
    if (b == 0) {
      out = std::move(band);
      continue;
    }
    const cv::Rect rows(0, y0, column.width, y1 - y0);
    band.frame.image(rows).copyTo(out.frame.image(rows));
    for (auto [src, dst] : {std::pair{&band.depth_um, &out.depth_um}, std::pair{&band.sigma_px, &out.sigma_px},
                            std::pair{&band.signal, &out.signal}})
      if (!src->empty() && !dst->empty()) (*src)(rows).copyTo((*dst)(rows));
  }
  out.frame.stage_pose = pose_at(0);  // the stamp: stage state at scan start
  return out;
}

Eigen::Vector2d Microscope::DriftUm(double time_s) const {
  if (!scenario_.physics.drift) return Eigen::Vector2d::Zero();
  return Eigen::Vector2d(DriftX(scenario_, time_s), DriftY(scenario_, time_s));
}

}  // namespace semvs::sim
