#include "semvs/imaging/samples.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semvs/common/check.h"
#include "semvs/common/image_file.h"
#include "semvs/common/yaml_options.h"

namespace semvs::sim {
namespace {

// Bilinear lookup in a single-channel float raster at continuous texel
// coordinates (texel centres at integers); out-of-raster texels read `outside`.
inline float Bilinear1(const cv::Mat& m, float fx, float fy, float outside) {
  const int x0 = static_cast<int>(std::floor(fx));
  const int y0 = static_cast<int>(std::floor(fy));
  const float ax = fx - x0, ay = fy - y0;
  auto at = [&](int x, int y) -> float {
    if (x < 0 || y < 0 || x >= m.cols || y >= m.rows) return outside;
    return m.ptr<float>(y)[x];
  };
  if (x0 >= 0 && y0 >= 0 && x0 + 1 < m.cols && y0 + 1 < m.rows) {
    const float* r0 = m.ptr<float>(y0) + x0;
    const float* r1 = m.ptr<float>(y0 + 1) + x0;
    return (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
  }
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
         ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

// Box average of the +-1 square wave S(xi) = (-1)^floor(xi) over
// [xi - w/2, xi + w/2]: the primitive of S is the triangle wave T (period 2).
inline float SquareWaveBoxAverage(double xi, double w) {
  auto tri = [](double v) {
    double m = std::fmod(v, 2.0);
    if (m < 0) m += 2.0;
    return m < 1.0 ? m : 2.0 - m;
  };
  if (w < 1e-3) return (static_cast<long long>(std::floor(xi)) % 2 == 0) ? 1.f : -1.f;
  return static_cast<float>((tri(xi + 0.5 * w) - tri(xi - 0.5 * w)) / w);
}

// Overlap of [c - w/2, c + w/2] with [a, b], as a fraction of w.
inline float Coverage(double c, double w, double a, double b) {
  if (w < 1e-9) return (c >= a && c <= b) ? 1.f : 0.f;
  const double lo = std::max(c - 0.5 * w, a), hi = std::min(c + 0.5 * w, b);
  return static_cast<float>(std::max(0.0, hi - lo) / w);
}

// Zero-mean, unit-std smooth isotropic random field of `n` x `n` texels with
// features about `feature_texels` wide: white noise Gaussian-blurred
// (sigma = feature / 4) on a grid coarse enough for the blur to cover ~1.5
// cells, then upsampled (the field is already smooth, so no grid artefacts).
cv::Mat SmoothNoise(int n, double feature_texels, cv::RNG& rng) {
  const double sigma = std::max(0.5, feature_texels / 4.0);
  const double cell = std::max(1.0, sigma / 1.5);
  const int m = static_cast<int>(std::ceil(n / cell)) + 1;
  cv::Mat grid(m, m, CV_32F);
  rng.fill(grid, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(grid, grid, cv::Size(0, 0), sigma / cell, sigma / cell, cv::BORDER_REFLECT);
  cv::Mat out = grid;
  if (m != n) cv::resize(grid, out, cv::Size(n, n), 0, 0, cv::INTER_CUBIC);
  cv::Scalar mean, stddev;
  cv::meanStdDev(out, mean, stddev);
  out = (out - mean[0]) / std::max(1e-6, stddev[0]);
  return out;
}

// Packs h, dh/dx, dh/dy and the Laplacian (per um^2) into CV_32FC4.
cv::Mat PackSurface(const cv::Mat& height_um, double texel_um) {
  cv::Mat hx, hy, lap;
  cv::Sobel(height_um, hx, CV_32F, 1, 0, 3, 1.0 / (8.0 * texel_um), 0, cv::BORDER_REPLICATE);
  cv::Sobel(height_um, hy, CV_32F, 0, 1, 3, 1.0 / (8.0 * texel_um), 0, cv::BORDER_REPLICATE);
  cv::Laplacian(height_um, lap, CV_32F, 1, 1.0 / (texel_um * texel_um), 0, cv::BORDER_REPLICATE);
  cv::Mat out;
  cv::merge(std::vector<cv::Mat>{height_um, hx, hy, lap}, out);
  return out;
}

bool Fail(std::string* why, const std::string& msg) {
  if (why) *why = msg;
  return false;
}

}  // namespace

// ---------------------------------------------------------------- Sample

std::shared_ptr<const Sample> Sample::FromRasters(std::string kind, double size_x_um,
                                                  double size_y_um, const cv::Mat& albedo,
                                                  const cv::Mat& height_um,
                                                  float background_albedo) {
  SEMVS_THROW_UNLESS(size_x_um > 0 && size_y_um > 0, "sample size must be positive");
  SEMVS_THROW_UNLESS(!albedo.empty() && albedo.type() == CV_32F, "albedo must be CV_32F");
  SEMVS_THROW_UNLESS(height_um.empty() || height_um.type() == CV_32F, "height must be CV_32F");
  auto s = std::shared_ptr<Sample>(new Sample());
  s->kind_ = std::move(kind);
  s->size_x_um_ = size_x_um;
  s->size_y_um_ = size_y_um;
  s->texel_um_ = size_x_um / albedo.cols;
  s->background_albedo_ = background_albedo;
  s->albedo_mips_.push_back(albedo.clone());
  while (s->albedo_mips_.back().cols > 8 && s->albedo_mips_.back().rows > 8) {
    cv::Mat down;
    cv::pyrDown(s->albedo_mips_.back(), down, cv::Size(), cv::BORDER_REPLICATE);
    s->albedo_mips_.push_back(down);
  }
  double hmin = 0, hmax = 0;
  if (!height_um.empty()) cv::minMaxLoc(height_um, &hmin, &hmax);
  s->flat_ = height_um.empty() || (hmin == 0 && hmax == 0);
  if (!s->flat_) {
    s->surface_texel_um_ = size_x_um / height_um.cols;
    s->surface_ = PackSurface(height_um, s->surface_texel_um_);
  }
  return s;
}

std::shared_ptr<const Sample> Sample::ChessboardRig(std::vector<RigField> fields,
                                                    float dark_albedo, float light_albedo) {
  SEMVS_THROW_UNLESS(!fields.empty(), "a rig needs at least one field");
  auto s = std::shared_ptr<Sample>(new Sample());
  s->kind_ = "chessboard_rig";
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const RigField& f : fields) {
    SEMVS_THROW_UNLESS(f.square_um > 0 && f.squares_x >= 2 && f.squares_y >= 2,
                       "bad rig field");
    const double hx = 0.5 * (f.squares_x + 2) * f.square_um;
    const double hy = 0.5 * (f.squares_y + 2) * f.square_um;
    x0 = std::min(x0, f.centre_x_um - hx);
    x1 = std::max(x1, f.centre_x_um + hx);
    y0 = std::min(y0, f.centre_y_um - hy);
    y1 = std::max(y1, f.centre_y_um + hy);
  }
  s->size_x_um_ = 2 * std::max(std::abs(x0), std::abs(x1));
  s->size_y_um_ = 2 * std::max(std::abs(y0), std::abs(y1));
  s->rig_fields_ = std::move(fields);
  s->dark_ = dark_albedo;
  s->light_ = light_albedo;
  s->background_albedo_ = light_albedo;
  return s;
}

float Sample::Albedo(float x_um, float y_um, float footprint_um) const {
  return rig_fields_.empty() ? RasterAlbedo(x_um, y_um, footprint_um)
                             : RigAlbedo(x_um, y_um, footprint_um);
}

float Sample::RasterAlbedo(float x_um, float y_um, float footprint_um) const {
  // Trilinear mip lookup: level l has texels 2^l * texel_um_ (pyrDown).
  // The footprint is usually the same for a whole frame: cache its log2.
  thread_local const Sample* last_sample = nullptr;
  thread_local float last_footprint = -1, last_lod = 0;
  if (footprint_um != last_footprint || last_sample != this) {
    last_sample = this;
    last_footprint = footprint_um;
    last_lod = std::log2(std::max(footprint_um, 1e-9f) / static_cast<float>(texel_um_));
  }
  const float lod = last_lod;
  const int last = static_cast<int>(albedo_mips_.size()) - 1;
  const float l = std::clamp(lod, 0.0f, static_cast<float>(last));
  const int l0 = static_cast<int>(l);
  const int l1 = std::min(l0 + 1, last);
  const float t = l - l0;
  auto at_level = [&](int lev) {
    const cv::Mat& m = albedo_mips_[lev];
    const float tx = static_cast<float>(size_x_um_) / m.cols;
    const float ty = static_cast<float>(size_y_um_) / m.rows;
    return Bilinear1(m, (x_um + 0.5f * static_cast<float>(size_x_um_)) / tx - 0.5f,
                     (y_um + 0.5f * static_cast<float>(size_y_um_)) / ty - 0.5f,
                     background_albedo_);
  };
  const float a0 = at_level(l0);
  return t > 0 && l1 != l0 ? (1 - t) * a0 + t * at_level(l1) : a0;
}

float Sample::RigAlbedo(float x_um, float y_um, float footprint_um) const {
  // Exact box filter of each chessboard (separable square waves), blended by
  // the footprint's coverage of the field; outside the fields: light.
  for (const RigField& f : rig_fields_) {
    const double w = f.squares_x * f.square_um, h = f.squares_y * f.square_um;
    const double left = f.centre_x_um - 0.5 * w, top = f.centre_y_um - 0.5 * h;
    if (x_um + footprint_um < left || x_um - footprint_um > left + w ||
        y_um + footprint_um < top || y_um - footprint_um > top + h) {
      continue;
    }
    const float cov = Coverage(x_um, footprint_um, left, left + w) *
                      Coverage(y_um, footprint_um, top, top + h);
    const float sx = SquareWaveBoxAverage((x_um - left) / f.square_um, footprint_um / f.square_um);
    const float sy = SquareWaveBoxAverage((y_um - top) / f.square_um, footprint_um / f.square_um);
    const float mid = 0.5f * (dark_ + light_), half = 0.5f * (light_ - dark_);
    const float board = mid - half * sx * sy;  // square (0, 0) is dark
    return cov * board + (1 - cov) * light_;
  }
  return light_;
}

// ---------------------------------------------------------------- options

bool MembraneOptions::IsValid(std::string* why) const {
  if (!(size_um > 0 && size_um <= 5000)) return Fail(why, "membrane size_um must be in (0, 5000]");
  if (!(texel_um > 0 && size_um / texel_um <= 6000)) return Fail(why, "membrane texel_um too small for its size (max 6000 texels)");
  if (!(relief_um >= 0 && wrinkle_height_um >= 0)) return Fail(why, "membrane heights must be >= 0");
  if (!(texture_contrast >= 0 && texture_contrast <= 1)) return Fail(why, "texture_contrast must be in [0, 1]");
  if (wrinkles < 0 || debris < 0) return Fail(why, "wrinkles/debris must be >= 0");
  return true;
}

bool RigOptions::IsValid(std::string* why) const {
  if (squares_um.empty()) return Fail(why, "rig needs at least one square size");
  for (double s : squares_um)
    if (!(s > 0)) return Fail(why, "rig square sizes must be positive");
  if (squares_x < 3 || squares_y < 3) return Fail(why, "rig fields need at least 3x3 squares");
  if (std::find(squares_um.begin(), squares_um.end(), centre_square_um) == squares_um.end())
    return Fail(why, "centre_square_um must be one of squares_um");
  if (!(dark_albedo >= 0 && light_albedo <= 1 && dark_albedo < light_albedo))
    return Fail(why, "need 0 <= dark_albedo < light_albedo <= 1");
  return true;
}

bool MemsOptions::IsValid(std::string* why) const {
  if (!(size_um > 0 && texel_um > 0 && size_um / texel_um <= 6000)) return Fail(why, "mems size/texel out of range (max 6000 texels)");
  if (!(structure_height_um >= 0)) return Fail(why, "structure_height_um must be >= 0");
  if (!(finger_width_um > 0 && finger_gap_um > 0 && finger_length_um > 0)) return Fail(why, "finger sizes must be positive");
  return true;
}

bool ParticlesOptions::IsValid(std::string* why) const {
  if (!(size_um > 0 && texel_um > 0 && size_um / texel_um <= 6000)) return Fail(why, "particles size/texel out of range (max 6000 texels)");
  if (particles < 0) return Fail(why, "particles must be >= 0");
  if (!(min_radius_um > 0 && max_radius_um >= min_radius_um)) return Fail(why, "need 0 < min_radius_um <= max_radius_um");
  return true;
}

// ---------------------------------------------------------------- makers

std::shared_ptr<const Sample> MakeMembrane(const MembraneOptions& o) {
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  cv::RNG rng(o.seed);
  const int n = static_cast<int>(std::lround(o.size_um / o.texel_um));
  // Texture: a thin film with multi-scale mottling, 1-40 um features
  // (4-180 px at 1000x): rich enough for photometric servoing, still "low
  // texture" (no sharp structures except debris).
  cv::Mat albedo(n, n, CV_32F, cv::Scalar(0));
  const double scales_um[] = {40, 15, 6, 2.5, 1.0};
  const double weights[] = {0.8, 0.7, 0.55, 0.4, 0.25};
  double wsum = 0;
  for (int i = 0; i < 5; ++i) {
    albedo += weights[i] * SmoothNoise(n, scales_um[i] / o.texel_um, rng);
    wsum += weights[i] * weights[i];
  }
  albedo = 0.45 + (o.texture_contrast * 0.5 / std::sqrt(wsum)) * albedo;

  // Relief on a coarser grid: slow bulges + wrinkles with steep flanks.
  const double htexel = std::max({o.texel_um, 0.5, o.size_um / 2000.0});
  const int hn = static_cast<int>(std::lround(o.size_um / htexel));
  cv::Mat height = o.relief_um * 0.5 * SmoothNoise(hn, 120.0 / htexel, rng);
  cv::Mat ridges(hn, hn, CV_32F, cv::Scalar(0));
  for (int i = 0; i < o.wrinkles; ++i) {
    // A gently curved wrinkle: a few connected segments.
    cv::Point2f p(rng.uniform(0.f, static_cast<float>(hn)), rng.uniform(0.f, static_cast<float>(hn)));
    float angle = rng.uniform(0.f, 6.2831853f);
    const int segments = rng.uniform(3, 8);
    const float seg_len = static_cast<float>(rng.uniform(8.0, 25.0) / htexel);
    const float amp = static_cast<float>(rng.uniform(0.4, 1.0));
    for (int k = 0; k < segments; ++k) {
      angle += rng.uniform(-0.5f, 0.5f);
      const cv::Point2f q = p + seg_len * cv::Point2f(std::cos(angle), std::sin(angle));
      cv::line(ridges, p * 16, q * 16, cv::Scalar(amp), 2, cv::LINE_AA, 4);
      p = q;
    }
  }
  // Ridge profile: Gaussian of sigma 0.8 um; normalised by the peak of one
  // isolated unit-amplitude line so a wrinkle of amp 1 is wrinkle_height_um tall.
  const double ridge_sigma = std::max(0.8 / htexel, 0.7);
  cv::GaussianBlur(ridges, ridges, cv::Size(0, 0), ridge_sigma);
  cv::Mat probe(64, 64, CV_32F, cv::Scalar(0));
  cv::line(probe, cv::Point(0, 32 * 16), cv::Point(63 * 16, 32 * 16), cv::Scalar(1.0), 2, cv::LINE_AA, 4);
  cv::GaussianBlur(probe, probe, cv::Size(0, 0), ridge_sigma);
  const double peak = probe.at<float>(32, 32);
  if (peak > 0) height += (o.wrinkle_height_um / peak) * ridges;

  // Debris: small bright particles (raised) and dark pits, 0.3-1.5 um.
  cv::Mat bumps(hn, hn, CV_32F, cv::Scalar(0));
  for (int i = 0; i < o.debris; ++i) {
    const float cx = rng.uniform(0.f, static_cast<float>(n)), cy = rng.uniform(0.f, static_cast<float>(n));
    const double r_um = 0.3 * std::pow(5.0, rng.uniform(0.0, 1.0));
    const bool bright = rng.uniform(0.0, 1.0) < 0.7;
    const float r = static_cast<float>(r_um / o.texel_um);
    cv::circle(albedo, cv::Point(cvRound(cx * 16), cvRound(cy * 16)), cvRound(r * 16),
               cv::Scalar(bright ? 0.85 : 0.12), cv::FILLED, cv::LINE_AA, 4);
    if (bright) {
      const float s = static_cast<float>(htexel / o.texel_um);
      cv::circle(bumps, cv::Point(cvRound(cx / s * 16), cvRound(cy / s * 16)),
                 std::max(16, cvRound(r / s * 16)), cv::Scalar(r_um * 0.6), cv::FILLED,
                 cv::LINE_AA, 4);
    }
  }
  cv::GaussianBlur(bumps, bumps, cv::Size(0, 0), 0.7);
  height += bumps;
  cv::GaussianBlur(albedo, albedo, cv::Size(0, 0), 0.5);
  cv::min(cv::max(albedo, 0.02), 1.0, albedo);
  return Sample::FromRasters("membrane", o.size_um, o.size_um, albedo, height, 0.3f);
}

std::shared_ptr<const Sample> MakeChessboardRig(const RigOptions& o) {
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  // Fields side by side along x (largest first), 2 squares of the larger field apart.
  std::vector<double> sizes = o.squares_um;
  std::sort(sizes.begin(), sizes.end(), std::greater<>());
  std::vector<RigField> fields;
  double x = 0;
  for (size_t i = 0; i < sizes.size(); ++i) {
    RigField f;
    f.square_um = sizes[i];
    f.squares_x = o.squares_x;
    f.squares_y = o.squares_y;
    const double half = 0.5 * (o.squares_x + 2) * sizes[i];
    if (i > 0) x += 0.5 * (o.squares_x + 2) * sizes[i - 1] + half + 2 * sizes[i - 1];
    f.centre_x_um = x;
    fields.push_back(f);
  }
  double shift = 0;
  for (const RigField& f : fields)
    if (f.square_um == o.centre_square_um) shift = f.centre_x_um;
  for (RigField& f : fields) f.centre_x_um -= shift;
  return Sample::ChessboardRig(std::move(fields), o.dark_albedo, o.light_albedo);
}

std::shared_ptr<const Sample> MakeMems(const MemsOptions& o) {
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  cv::RNG rng(o.seed);
  const int n = static_cast<int>(std::lround(o.size_um / o.texel_um));
  const double px = 1.0 / o.texel_um;  // texels per um
  const double c = 0.5 * o.size_um;
  auto P = [&](double x_um, double y_um) { return cv::Point(cvRound((x_um + c) * px), cvRound((y_um + c) * px)); };
  cv::Mat mask(n, n, CV_32F, cv::Scalar(0));
  auto rect = [&](double x0, double y0, double x1, double y1, double v) {
    cv::rectangle(mask, P(x0, y0), P(x1, y1), cv::Scalar(v), cv::FILLED);
  };
  // Proof mass with a grid of etch holes.
  const double mw = 0.35 * o.size_um, mh = 0.25 * o.size_um;
  rect(-mw / 2, -mh / 2, mw / 2, mh / 2, 1);
  for (double hy = -mh / 2 + 6; hy < mh / 2 - 6; hy += 10)
    for (double hx = -mw / 2 + 6; hx < mw / 2 - 6; hx += 10) rect(hx, hy, hx + 3, hy + 3, 0);
  // Comb fingers: moving fingers on the mass, fixed fingers on the stators.
  const double pitch = o.finger_width_um + o.finger_gap_um;
  for (int side : {-1, 1}) {
    const double edge = side * mh / 2;
    const double stator = edge + side * (o.finger_length_um + 10);
    rect(-mw / 2, stator, mw / 2, stator + side * 15, 1);
    for (double fx = -mw / 2 + 2; fx + o.finger_width_um < mw / 2; fx += 2 * pitch) {
      rect(fx, edge, fx + o.finger_width_um, edge + side * o.finger_length_um, 1);
      const double gx = fx + pitch;
      if (gx + o.finger_width_um < mw / 2)
        rect(gx, stator, gx + o.finger_width_um, stator - side * o.finger_length_um, 1);
    }
  }
  // Folded springs and anchors.
  for (int side : {-1, 1}) {
    const double x0 = side * mw / 2;
    rect(x0, -2, x0 + side * 40, 2, 1);
    rect(x0 + side * 40, -30, x0 + side * 44, 30, 1);
    rect(x0 + side * 44, -30, x0 + side * 64, -10, 1);
    rect(x0 + side * 44, 10, x0 + side * 64, 30, 1);
  }
  cv::Mat height;
  cv::GaussianBlur(mask, height, cv::Size(0, 0), 0.3 * px);
  height *= o.structure_height_um;
  // Texture: bright polysilicon top, darker substrate, fine grain everywhere.
  cv::Mat grain = SmoothNoise(n, 0.8 * px, rng) * 0.05 + SmoothNoise(n, 6 * px, rng) * 0.04;
  cv::Mat albedo = 0.25 + 0.35 * mask + grain;
  cv::GaussianBlur(albedo, albedo, cv::Size(0, 0), 0.5);
  cv::min(cv::max(albedo, 0.02), 1.0, albedo);
  return Sample::FromRasters("mems", o.size_um, o.size_um, albedo, height, 0.25f);
}

std::shared_ptr<const Sample> MakeGoldOnCarbon(const ParticlesOptions& o) {
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  cv::RNG rng(o.seed);
  const int n = static_cast<int>(std::lround(o.size_um / o.texel_um));
  cv::Mat albedo = 0.14 + 0.04 * SmoothNoise(n, 0.15 / o.texel_um, rng) +
                   0.03 * SmoothNoise(n, 1.5 / o.texel_um, rng);
  cv::Mat height(n, n, CV_32F, cv::Scalar(0));
  for (int i = 0; i < o.particles; ++i) {
    const double r_um = o.min_radius_um * std::pow(o.max_radius_um / o.min_radius_um, rng.uniform(0.0, 1.0));
    const double cx = rng.uniform(0.0, static_cast<double>(n));
    const double cy = rng.uniform(0.0, static_cast<double>(n));
    const double r = r_um / o.texel_um;
    const int x0 = std::max(0, static_cast<int>(cx - r - 1)), x1 = std::min(n - 1, static_cast<int>(cx + r + 1));
    const int y0 = std::max(0, static_cast<int>(cy - r - 1)), y1 = std::min(n - 1, static_cast<int>(cy + r + 1));
    const float gold = static_cast<float>(rng.uniform(0.45, 0.6));
    for (int y = y0; y <= y1; ++y) {
      float* a = albedo.ptr<float>(y);
      float* h = height.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const double d2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (r * r);
        if (d2 >= 1) continue;
        // Flattened hemisphere (faceted grains are lower than they are wide).
        const float hv = static_cast<float>(0.6 * r_um * std::sqrt(1 - d2));
        if (hv > h[x]) {
          h[x] = hv;
          a[x] = gold;
        }
      }
    }
  }
  cv::GaussianBlur(albedo, albedo, cv::Size(0, 0), 0.6);
  cv::GaussianBlur(height, height, cv::Size(0, 0), 0.6);
  cv::min(cv::max(albedo, 0.02), 1.0, albedo);
  return Sample::FromRasters("gold_on_carbon", o.size_um, o.size_um, albedo, height, 0.14f);
}

namespace {

// A grey-level raster of an image file scaled to [0, 1] (mono8: /255, mono16:
// /65535; colour files are converted to grey), rows flipped so that the file's
// first row lies at +y: the rendered image then shows the file upright
// (image v grows towards −y, sim.h).
cv::Mat ReadUnitRaster(const std::string& path, const char* what) {
  SEMVS_THROW_UNLESS(std::filesystem::exists(path),
                     what << " file '" << path << "' not found (the shipped real-texture scenarios use images "
                          << "of the Debian packages visp-images-data and opencv-doc: install them, or give "
                          << "your own PNG/TIFF)");
  Result<cv::Mat> read = ReadImageFile(path, cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH);
  SEMVS_THROW_UNLESS(read.ok(), "cannot read " << what << " file: " << read.status().message());
  const cv::Mat raw = std::move(*read);
  SEMVS_THROW_UNLESS(raw.depth() == CV_8U || raw.depth() == CV_16U,
                     what << " file '" << path << "' must be 8- or 16-bit grey (or colour)");
  cv::Mat unit;
  raw.convertTo(unit, CV_32F, raw.depth() == CV_8U ? 1.0 / 255.0 : 1.0 / 65535.0);
  cv::flip(unit, unit, 0);
  return unit;
}

}  // namespace

std::shared_ptr<const Sample> MakeFromImageFile(const std::string& path, double width_um,
                                                double height_per_grey_um) {
  ImageSampleOptions o;
  o.albedo_path = path;
  o.width_um = width_um;
  o.height_range_um = 255.0 * height_per_grey_um;
  return MakeFromImageFiles(o);
}

bool ImageSampleOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (albedo_path.empty()) return fail("image sample needs 'path'");
  if (!(width_um > 0) || !std::isfinite(width_um)) return fail("image sample width_um must be positive");
  if (!std::isfinite(height_range_um)) return fail("image sample height_range_um must be finite");
  if (!(height_smoothing_texels >= 0)) return fail("image sample height_smoothing_texels must be >= 0");
  if (!(background_albedo >= 0 && background_albedo <= 1)) return fail("image sample background_albedo must be in [0, 1]");
  return true;
}

std::shared_ptr<const Sample> MakeFromImageFiles(const ImageSampleOptions& o) {
  std::string why;
  SEMVS_THROW_UNLESS(o.IsValid(&why), why);
  const cv::Mat albedo = ReadUnitRaster(o.albedo_path, "image sample");
  cv::Mat height;
  if (o.height_range_um != 0) {
    // From its own file, else from the albedo's grey levels.
    height = o.height_path.empty() ? albedo.clone() : ReadUnitRaster(o.height_path, "image sample height");
    height *= o.height_range_um;
    if (o.height_smoothing_texels > 0)
      cv::GaussianBlur(height, height, cv::Size(0, 0), o.height_smoothing_texels);
  }
  const double size_y_um = o.width_um * albedo.rows / albedo.cols;
  return Sample::FromRasters("image", o.width_um, size_y_um, albedo, height, static_cast<float>(o.background_albedo));
}

std::shared_ptr<const Sample> MakeUniform(std::string kind, double size_um, float albedo) {
  SEMVS_THROW_UNLESS(size_um > 0 && albedo >= 0 && albedo <= 1, "uniform sample: bad size/albedo");
  cv::Mat a(4, 4, CV_32F, cv::Scalar(albedo));
  return Sample::FromRasters(std::move(kind), size_um, size_um, a, cv::Mat(), albedo);
}

std::shared_ptr<const Sample> MakeSampleFromYaml(const YAML::Node& node) {
  SEMVS_THROW_UNLESS(node && node.IsMap(), "scenario 'sample' must be a map with a 'kind'");
  SEMVS_THROW_UNLESS(node["kind"], "scenario 'sample' needs a 'kind'");
  const std::string key = YAML::Dump(node);
  static std::mutex mu;
  // Strong references: samples are immutable and a process uses only a few.
  // At most kCached: a process that loads many distinct samples (the fuzz
  // target scenario grew without bound) starts the cache again; the holders
  // of a dropped sample keep it.
  constexpr size_t kCached = 16;
  static std::map<std::string, std::shared_ptr<const Sample>> cache;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  std::string kind;
  ReadOpt(node, "kind", &kind);  // a list or map here threw YAML::TypedBadConversion (fuzz target scenario)
  std::shared_ptr<const Sample> sample;
  if (kind == "membrane") {
    RejectUnknownKeys(node, {"kind", "size_um", "texel_um", "relief_um", "wrinkle_height_um", "wrinkles", "texture_contrast", "debris", "seed"}, "sample (membrane)");
    MembraneOptions o;
    ReadOpt(node, "size_um", &o.size_um);
    ReadOpt(node, "texel_um", &o.texel_um);
    ReadOpt(node, "relief_um", &o.relief_um);
    ReadOpt(node, "wrinkle_height_um", &o.wrinkle_height_um);
    ReadOpt(node, "wrinkles", &o.wrinkles);
    ReadOpt(node, "texture_contrast", &o.texture_contrast);
    ReadOpt(node, "debris", &o.debris);
    ReadOpt(node, "seed", &o.seed);
    sample = MakeMembrane(o);
  } else if (kind == "chessboard_rig") {
    RejectUnknownKeys(node, {"kind", "squares_um", "squares_x", "squares_y", "centre_square_um", "dark_albedo", "light_albedo"}, "sample (chessboard_rig)");
    RigOptions o;
    ReadOpt(node, "squares_um", &o.squares_um);
    ReadOpt(node, "squares_x", &o.squares_x);
    ReadOpt(node, "squares_y", &o.squares_y);
    ReadOpt(node, "centre_square_um", &o.centre_square_um);
    ReadOpt(node, "dark_albedo", &o.dark_albedo);
    ReadOpt(node, "light_albedo", &o.light_albedo);
    sample = MakeChessboardRig(o);
  } else if (kind == "mems") {
    RejectUnknownKeys(node, {"kind", "size_um", "texel_um", "structure_height_um", "finger_width_um", "finger_gap_um", "finger_length_um", "seed"}, "sample (mems)");
    MemsOptions o;
    ReadOpt(node, "size_um", &o.size_um);
    ReadOpt(node, "texel_um", &o.texel_um);
    ReadOpt(node, "structure_height_um", &o.structure_height_um);
    ReadOpt(node, "finger_width_um", &o.finger_width_um);
    ReadOpt(node, "finger_gap_um", &o.finger_gap_um);
    ReadOpt(node, "finger_length_um", &o.finger_length_um);
    ReadOpt(node, "seed", &o.seed);
    sample = MakeMems(o);
  } else if (kind == "gold_on_carbon") {
    RejectUnknownKeys(node, {"kind", "size_um", "texel_um", "particles", "min_radius_um", "max_radius_um", "seed"}, "sample (gold_on_carbon)");
    ParticlesOptions o;
    ReadOpt(node, "size_um", &o.size_um);
    ReadOpt(node, "texel_um", &o.texel_um);
    ReadOpt(node, "particles", &o.particles);
    ReadOpt(node, "min_radius_um", &o.min_radius_um);
    ReadOpt(node, "max_radius_um", &o.max_radius_um);
    ReadOpt(node, "seed", &o.seed);
    sample = MakeGoldOnCarbon(o);
  } else if (kind == "image") {
    RejectUnknownKeys(node, {"kind", "path", "width_um", "height_per_grey_um", "height_path", "height_range_um",
                             "height_smoothing_texels", "background_albedo"},
                      "sample (image)");
    ImageSampleOptions o;
    double hpg = 0;
    ReadOpt(node, "path", &o.albedo_path);
    ReadOpt(node, "width_um", &o.width_um);
    ReadOpt(node, "height_per_grey_um", &hpg);
    ReadOpt(node, "height_path", &o.height_path);
    ReadOpt(node, "height_range_um", &o.height_range_um);
    ReadOpt(node, "height_smoothing_texels", &o.height_smoothing_texels);
    ReadOpt(node, "background_albedo", &o.background_albedo);
    SEMVS_THROW_UNLESS(hpg == 0 || o.height_range_um == 0,
                       "image sample: give height_per_grey_um or height_range_um, not both");
    if (hpg != 0) o.height_range_um = 255.0 * hpg;
    SEMVS_THROW_UNLESS(!o.albedo_path.empty(), "image sample needs 'path'");
    // Relative paths: from the source root.
    for (std::string* p : {&o.albedo_path, &o.height_path})
      if (!p->empty() && (*p)[0] != '/') *p = SourceRoot() + "/" + *p;
    sample = MakeFromImageFiles(o);
  } else if (kind == "uniform") {
    RejectUnknownKeys(node, {"kind", "size_um", "albedo"}, "sample (uniform)");
    double size_um = 1000, albedo = 0.5;
    ReadOpt(node, "size_um", &size_um);
    ReadOpt(node, "albedo", &albedo);
    sample = MakeUniform(albedo >= 1.0 ? "saturated" : "textureless", size_um, static_cast<float>(albedo));
  } else {
    SEMVS_THROW_UNLESS(false, "unknown sample kind '" << kind
                                  << "' (membrane, chessboard_rig, mems, gold_on_carbon, image, uniform)");
  }
  std::lock_guard<std::mutex> lock(mu);
  if (cache.size() >= kCached) cache.clear();
  cache[key] = sample;
  return sample;
}

}  // namespace semvs::sim
