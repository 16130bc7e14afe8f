#include "semvs/tracker/template_tracker.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#endif

#include "semvs/common/check.h"

namespace semvs::tracker {

namespace {

constexpr int kMaxUnknowns = kMaxWarpParams + 1;  // warp + sigma
// A level ends when kMaxStalledSteps steps in a row lowered the cost by less
// than kMinCostDecrease (relative): the minimum is reached to that precision.
constexpr double kMinCostDecrease = 1e-4;
constexpr int kMaxStalledSteps = 2;
// The region of the frame a step works on: the predicted template's bounding
// box grown by this (level-0 px: the motion the refinement may still make,
// plus the pyrDown borders); the whole frame when the region would be more
// than kMaxRegionFraction of it.
constexpr double kRegionMarginPx = 40;
constexpr double kMaxRegionFraction = 0.7;
// Corner tolerance (level pixels) of the coarse levels: the next level
// corrects the rest (0.01 was tried: more coarse iterations, no fewer fine ones).
constexpr double kCoarseTolerancePx = 0.05;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnknowns, kMaxUnknowns>;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnknowns, 1>;
using MapVecf = Eigen::Map<Eigen::VectorXf>;
using CMapVecf = Eigen::Map<const Eigen::VectorXf>;

cv::Mat ToFloat(const cv::Mat& image) {
  SEMVS_THROW_UNLESS(!image.empty(), "empty image");
  SEMVS_THROW_UNLESS(image.channels() == 1, "tracker needs a single-channel image, got "
                                                << image.channels() << " channels");
  SEMVS_THROW_UNLESS(image.depth() == CV_8U || image.depth() == CV_16U || image.depth() == CV_32F,
                     "tracker needs a CV_8U, CV_16U or CV_32F image");
  cv::Mat f;
  image.convertTo(f, CV_32F);
  return f;
}

// Sums are taken in single precision over chunks of kChunk values (vector
// arithmetic) and the chunks added in double: 8-bit to 16-bit grey levels
// over a chunk keep a relative error below 1e-5.
constexpr int kChunk = 256;

// Mean over the interior of the squared central-difference gradient: the
// gradient feature G of eq. 7.13 divided by the pixel count (so it does not
// depend on the template size).
double MeanGradient(const float* img, int w, int h) {
  if (w < 3 || h < 3) return 0.0;
  double sum = 0;
  const int n = w - 2;
  for (int r = 1; r + 1 < h; ++r) {
    const float* p = img + r * w;
    for (int c0 = 1; c0 <= n; c0 += kChunk) {
      const int len = std::min(kChunk, n + 1 - c0);
      const auto gx = 0.5f * (CMapVecf(p + c0 + 1, len) - CMapVecf(p + c0 - 1, len));
      const auto gy = 0.5f * (CMapVecf(p + c0 + w, len) - CMapVecf(p + c0 - w, len));
      sum += static_cast<double>(gx.squaredNorm() + gy.squaredNorm());
    }
  }
  return sum / (static_cast<double>(n) * (h - 2));
}

// Σa, Σa² of n values.
void SumAndSquares(const float* a, int n, double* sum, double* squares) {
  double s = 0, ss = 0;
  for (int i = 0; i < n; i += kChunk) {
    const CMapVecf v(a + i, std::min(kChunk, n - i));
    s += static_cast<double>(v.sum());
    ss += static_cast<double>(v.squaredNorm());
  }
  *sum = s;
  *squares = ss;
}

// ZNCC of a and b over the pixels not listed in `out` (whose a values are 0).
double MaskedZncc(const float* a, const float* b, int n, const std::vector<int>& out) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (int i = 0; i < n; i += kChunk) {
    const int len = std::min(kChunk, n - i);
    const CMapVecf x(a + i, len), y(b + i, len);
    sa += static_cast<double>(x.sum());
    sb += static_cast<double>(y.sum());
    saa += static_cast<double>(x.squaredNorm());
    sbb += static_cast<double>(y.squaredNorm());
    sab += static_cast<double>(x.dot(y));
  }
  for (int i : out) {  // remove the masked pixels (a = 0 there)
    const double y = b[i];
    sb -= y;
    sbb -= y * y;
  }
  const double m = n - static_cast<double>(out.size());
  if (m < 2) return -1;
  const double va = saa - sa * sa / m, vb = sbb - sb * sb / m, cab = sab - sa * sb / m;
  if (va <= 1e-12 || vb <= 1e-12) return 0;
  return cab / std::sqrt(va * vb);
}

}  // namespace

const char* ToString(Method method) {
  switch (method) {
    case Method::kSsd: return "ssd";
    case Method::kZncc: return "zncc";
    case Method::kDefocus: return "defocus";
  }
  return "?";
}

Result<Method> ParseMethod(const std::string& text) {
  if (text == "ssd") return Method::kSsd;
  if (text == "zncc") return Method::kZncc;
  if (text == "defocus") return Method::kDefocus;
  return InvalidInput("unknown method '" + text + "' (ssd | zncc | defocus)");
}

bool TrackerOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (pyramid_levels < 1 || pyramid_levels > 5) return fail("pyramid_levels must be in 1..5");
  if (max_iterations < 1 || max_iterations > 500) return fail("max_iterations must be in 1..500");
  if (!(convergence_px > 0)) return fail("convergence_px must be > 0");
  if (!(sigma_step_px > 0) || !(sigma_max_px >= sigma_step_px) || sigma_max_px > 30)
    return fail("need 0 < sigma_step_px <= sigma_max_px <= 30");
  if (sigma_max_px / sigma_step_px > 200) return fail("sigma grid too fine (> 200 levels)");
  if (!(min_quality >= -1 && min_quality < 1)) return fail("min_quality must be in [-1, 1)");
  if (!(min_visible_fraction > 0 && min_visible_fraction <= 1))
    return fail("min_visible_fraction must be in (0, 1]");
  if (!(max_scale_change > 0)) return fail("max_scale_change must be > 0");
  if (!(reacquire_min_zncc > -1 && reacquire_min_zncc < 1))
    return fail("reacquire_min_zncc must be in (-1, 1)");
  if (reacquire_level < 0 || reacquire_level > 4) return fail("reacquire_level must be in 0..4");
  return true;
}

// ---------------------------------------------------------------------------
// Precomputed template.

struct Template::Level {
  int w = 0, h = 0, n_px = 0;
  double scale = 1;                 // level coordinates = scale * level-0 coordinates
  std::vector<float> x, y;          // template coordinates of each pixel (level units)
  int n_warp = 0, n_unknowns = 0;
  // Per sigma grid index k:
  std::vector<std::vector<float>> T;    // blurred template (raw grey levels)
  std::vector<std::vector<float>> Tn;   // ZNCC: zero-mean, unit-norm template
  std::vector<std::vector<float>> D;    // defocus: dT/dsigma between k and k+1
  std::vector<std::vector<float>> SD;   // steepest descent images, column-major (n_warp x N)
  std::vector<MatN> H;                  // Gauss-Newton Hessian of [SD, D]
  std::vector<double> G;                // mean gradient of T_k (eq. 7.13 / pixel)
};

Template::Template() = default;
Template::~Template() = default;
Template::Template(Template&&) noexcept = default;
Template& Template::operator=(Template&&) noexcept = default;

TrackState Template::InitialState() const {
  TrackState s;
  s.warp = Warp::Translation(options_.warp, roi_.x + centre_px_.x(), roi_.y + centre_px_.y());
  s.velocity = Warp(options_.warp);
  s.sigma_px = 0;
  s.status = TrackStatus::kOk;
  return s;
}

double Template::TemplateGradient(double sigma_px) const {
  const Level& lv = *levels_.front();
  const double step = sigma_grid_px_.size() > 1 ? sigma_grid_px_[1] : 1.0;
  const int K = static_cast<int>(sigma_grid_px_.size());
  const double f = std::clamp(sigma_px / step, 0.0, K - 1.0);
  const int k = std::min(static_cast<int>(f), K - 1);
  if (k == K - 1) return lv.G[k];
  const double a = f - k;
  return (1 - a) * lv.G[k] + a * lv.G[k + 1];
}

cv::Mat Template::BlurredTemplate(double sigma_px) const {
  const Level& lv = *levels_.front();
  const double step = sigma_grid_px_.size() > 1 ? sigma_grid_px_[1] : 1.0;
  const int K = static_cast<int>(sigma_grid_px_.size());
  const double f = std::clamp(sigma_px / step, 0.0, K - 1.0);
  const int k = std::min(static_cast<int>(f), K - 1);
  const double a = f - k;
  cv::Mat out(lv.h, lv.w, CV_32F);
  for (int i = 0; i < lv.n_px; ++i) {
    const float v0 = lv.T[k][i];
    const float v1 = k + 1 < K ? lv.T[k + 1][i] : v0;
    out.at<float>(i / lv.w, i % lv.w) = static_cast<float>((1 - a) * v0 + a * v1);
  }
  return out;
}

Result<Template> BuildTemplate(const cv::Mat& reference, const cv::Rect& roi,
                               const TrackerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("tracker options: " + why);
  if (reference.empty()) return InvalidInput("empty reference image");
  if (reference.channels() != 1 ||
      !(reference.depth() == CV_8U || reference.depth() == CV_16U || reference.depth() == CV_32F))
    return InvalidInput("reference must be single-channel CV_8U, CV_16U or CV_32F");
  const cv::Rect image_rect(0, 0, reference.cols, reference.rows);
  if (roi.width < 16 || roi.height < 16)
    return InvalidInput("template ROI must be at least 16x16 px");
  if ((roi & image_rect) != roi) return InvalidInput("template ROI is not inside the image");
  const int n_levels = options.pyramid_levels;
  if ((roi.width >> (n_levels - 1)) < 8 || (roi.height >> (n_levels - 1)) < 8)
    return InvalidInput("template too small for " + std::to_string(n_levels) + " pyramid levels");

  Template t;
  t.options_ = options;
  t.roi_ = roi;
  t.centre_px_ = Eigen::Vector2d((roi.width - 1) * 0.5, (roi.height - 1) * 0.5);
  const bool defocus = options.method == Method::kDefocus;
  if (defocus) {
    const int K = static_cast<int>(std::floor(options.sigma_max_px / options.sigma_step_px + 1e-9)) + 1;
    for (int k = 0; k < K; ++k) t.sigma_grid_px_.push_back(k * options.sigma_step_px);
  } else {
    t.sigma_grid_px_ = {0.0};
  }
  const double sigma_max = t.sigma_grid_px_.back();
  // Margin: room for the blur kernel, the pyramid and the gradient stencil;
  // a multiple of 2^(levels-1) so the pyramid pixels stay aligned.
  const int align = 1 << (n_levels - 1);
  const int need = static_cast<int>(std::ceil(4 * sigma_max)) + 4 * align + 2;
  const int m = ((need + align - 1) / align) * align;
  t.margin_px_ = m;
  cv::Mat ref_f = ToFloat(reference);
  cv::Mat padded;
  cv::copyMakeBorder(ref_f, padded, m, m, m, m, cv::BORDER_REFLECT_101);
  t.reference_region_f32_ =
      padded(cv::Rect(roi.x, roi.y, roi.width + 2 * m, roi.height + 2 * m)).clone();

  const int K = static_cast<int>(t.sigma_grid_px_.size());
  const int n_warp = NumParams(options.warp);
  const Warp identity(options.warp);
  for (int L = 0; L < n_levels; ++L) {
    auto lv = std::make_unique<Template::Level>();
    lv->scale = 1.0 / (1 << L);
    lv->w = roi.width >> L;
    lv->h = roi.height >> L;
    lv->n_px = lv->w * lv->h;
    lv->n_warp = n_warp;
    lv->n_unknowns = n_warp + (defocus ? 1 : 0);
    const double cx = t.centre_px_.x() * lv->scale, cy = t.centre_px_.y() * lv->scale;
    lv->x.resize(lv->n_px);
    lv->y.resize(lv->n_px);
    for (int r = 0; r < lv->h; ++r)
      for (int c = 0; c < lv->w; ++c) {
        lv->x[r * lv->w + c] = static_cast<float>(c - cx);
        lv->y[r * lv->w + c] = static_cast<float>(r - cy);
      }
    lv->T.resize(K);
    lv->SD.resize(K);
    lv->H.resize(K);
    lv->G.resize(K);
    if (options.method == Method::kZncc) lv->Tn.resize(K);
    if (defocus) lv->D.resize(K);
    t.levels_.push_back(std::move(lv));
  }

  // Blur the region at each sigma of the grid (eq. 7.14-7.15), build the
  // pyramid, and cut the template plus its gradient at every level.
  std::vector<std::vector<std::vector<float>>> gx(n_levels), gy(n_levels);
  for (int L = 0; L < n_levels; ++L) {
    gx[L].resize(K);
    gy[L].resize(K);
  }
  for (int k = 0; k < K; ++k) {
    cv::Mat blurred;
    const double s = t.sigma_grid_px_[k];
    if (s > 0) {
      const int half = static_cast<int>(std::ceil(4 * s));
      cv::GaussianBlur(t.reference_region_f32_, blurred, cv::Size(2 * half + 1, 2 * half + 1), s, s,
                       cv::BORDER_REFLECT_101);
    } else {
      blurred = t.reference_region_f32_;
    }
    cv::Mat level_img = blurred;
    for (int L = 0; L < n_levels; ++L) {
      if (L > 0) {
        cv::Mat down;
        cv::pyrDown(level_img, down);
        level_img = down;
      }
      Template::Level& lv = *t.levels_[L];
      const int off = m >> L;
      lv.T[k].resize(lv.n_px);
      gx[L][k].resize(lv.n_px);
      gy[L][k].resize(lv.n_px);
      for (int r = 0; r < lv.h; ++r) {
        const float* p = level_img.ptr<float>(r + off) + off;
        const float* pu = level_img.ptr<float>(r + off - 1) + off;
        const float* pd = level_img.ptr<float>(r + off + 1) + off;
        for (int c = 0; c < lv.w; ++c) {
          const int i = r * lv.w + c;
          lv.T[k][i] = p[c];
          gx[L][k][i] = 0.5f * (p[c + 1] - p[c - 1]);
          gy[L][k][i] = 0.5f * (pd[c] - pu[c]);
        }
      }
      lv.G[k] = MeanGradient(lv.T[k].data(), lv.w, lv.h);
    }
  }

  for (int L = 0; L < n_levels; ++L) {
    Template::Level& lv = *t.levels_[L];
    const int N = lv.n_px;
    for (int k = 0; k < K; ++k) {
      // Steepest descent images at the identity warp: grad T * dw/du (eq. 7.2).
      std::vector<float>& sd = lv.SD[k];
      sd.assign(static_cast<size_t>(n_warp) * N, 0.f);
      for (int i = 0; i < N; ++i) {
        const WarpJacobian J = identity.Jacobian(Eigen::Vector2d(lv.x[i], lv.y[i]));
        for (int j = 0; j < n_warp; ++j)
          sd[static_cast<size_t>(j) * N + i] =
              static_cast<float>(gx[L][k][i] * J(0, j) + gy[L][k][i] * J(1, j));
      }
      if (options.method == Method::kZncc) {
        // ZNCC as SSD between zero-mean unit-norm patches: the Jacobian of the
        // normalised template is P * SD / |T - mean|, P projecting out the
        // constant and the template itself (gain/offset invariance).
        CMapVecf T(lv.T[k].data(), N);
        const double mean = T.mean();
        Eigen::VectorXf tn = (T.array() - static_cast<float>(mean)).matrix();
        const double norm = tn.norm();
        if (norm < 1e-6) return Refused("template has no texture (constant intensity)");
        tn /= static_cast<float>(norm);
        lv.Tn[k].assign(tn.data(), tn.data() + N);
        for (int j = 0; j < n_warp; ++j) {
          MapVecf col(sd.data() + static_cast<size_t>(j) * N, N);
          col.array() -= col.mean();
          col -= tn * tn.dot(col);
          col /= static_cast<float>(norm);
        }
      }
    }
    if (defocus) {
      for (int k = 0; k < K; ++k) {
        const int k0 = std::min(k, K - 2), k1 = k0 + 1;
        lv.D[k].resize(N);
        const float inv_step = static_cast<float>(1.0 / options.sigma_step_px);
        for (int i = 0; i < N; ++i) lv.D[k][i] = (lv.T[k1][i] - lv.T[k0][i]) * inv_step;
      }
    }
    const int n = lv.n_unknowns;
    for (int k = 0; k < K; ++k) {
      MatN H = MatN::Zero(n, n);
      auto col = [&](int j) -> CMapVecf {
        if (j < n_warp) return CMapVecf(lv.SD[k].data() + static_cast<size_t>(j) * N, N);
        return CMapVecf(lv.D[k].data(), N);
      };
      for (int a = 0; a < n; ++a)
        for (int b = a; b < n; ++b) {
          H(a, b) = H(b, a) = static_cast<double>(col(a).cast<double>().dot(col(b).cast<double>()));
        }
      lv.H[k] = H;
    }
  }
  // Refuse a template without texture: the translation block of the level-0
  // Hessian (in-focus) must be well away from singular.
  {
    const Template::Level& lv = *t.levels_.front();
    const double mean_grad2 = lv.G[0];
    if (!(mean_grad2 > 1e-6)) return Refused("template has no texture (zero gradient)");
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(
        lv.H[0].topLeftCorner(n_warp, n_warp).cast<double>());
    const double lmax = es.eigenvalues().maxCoeff(), lmin = es.eigenvalues().minCoeff();
    if (!(lmin > 1e-12 * lmax) || !(lmax > 0))
      return Refused("template is degenerate for the " + std::string(ToString(options.warp)) +
                     " warp (singular Hessian)");
  }
  return t;
}

// ---------------------------------------------------------------------------
// Per-frame tracking.

struct Tracker::Workspace {
  // CV_32F image per level, of the region of the frame starting at `origin`
  // (level-0 px, a multiple of the coarsest level's factor) or of it all.
  std::vector<cv::Mat> pyramid;
  // Their storage, kept across frames (the regions vary in size: allocating
  // each frame costs page faults): pyramid[L] is a view of store[L].
  std::vector<cv::Mat> store;
  cv::Point origin{0, 0};
  bool full_frame = true;
  const cv::Mat* frame = nullptr;   // the frame of the current Step
  // Two sampling buffers: one holds the lowest-cost evaluation of the level
  // while the other takes the next one (no copy, no re-sampling at the end).
  std::array<std::vector<float>, 2> warped;
  std::array<std::vector<int>, 2> out;  // template pixels falling outside the frame
  int final = 0;                    // the buffer of the returned estimate
  bool final_valid = false;         // it holds a level-0 sample of that estimate
  std::vector<float> residual, model;
  cv::Mat score;                    // re-acquisition search map
};

Tracker::Tracker(std::shared_ptr<const Template> tmpl) : tmpl_(std::move(tmpl)), ws_(new Workspace) {
  SEMVS_THROW_UNLESS(tmpl_ != nullptr, "tracker needs a template");
  const int N = tmpl_->levels_.front()->n_px;
  for (int i = 0; i < 2; ++i) {
    ws_->warped[i].resize(N);
    ws_->out[i].reserve(N);
  }
  ws_->residual.resize(N);
  ws_->model.resize(N);
  ws_->pyramid.resize(tmpl_->levels_.size());
  ws_->store.resize(tmpl_->levels_.size());
}
Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;

namespace {

// True when the whole template grid maps strictly inside the frame (then no
// pixel needs a bounds check): the image of the grid's rectangle is the
// convex hull of its mapped corners when the projective denominator stays
// positive over it, which holds when it is positive at the corners.
// The margin (px) keeps the single-precision sampling of the inside case
// (its rounding is ~1e-4 px) within the frame too.
bool GridInside(const Eigen::Matrix3d& M, const Template::Level& lv, double umax, double vmax) {
  constexpr double kMarginPx = 0.01;
  const double x0 = lv.x.front(), y0 = lv.y.front(), x1 = lv.x.back(), y1 = lv.y.back();
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(x0, y0), Eigen::Vector2d(x1, y0), Eigen::Vector2d(x1, y1),
                                  Eigen::Vector2d(x0, y1)}) {
    const Eigen::Vector3d p = M * c.homogeneous();
    if (!(p.z() > 1e-9)) return false;
    const double u = p.x() / p.z(), v = p.y() / p.z();
    if (!(u >= kMarginPx && v >= kMarginPx && u < umax - kMarginPx && v < vmax - kMarginPx)) return false;
  }
  return true;
}

// The sampling loop of WarpImage, one instance per case so that the inner
// loop carries no test it does not need: projective division, bounds check
// (kChecked: the grid is not wholly inside the frame).
template <bool kProjective, bool kChecked>
void WarpRows(const cv::Mat& I, const Eigen::Matrix3d& M, const Template::Level& lv, float* warped,
              std::vector<int>* out) {
  const double m00 = M(0, 0), m10 = M(1, 0), m20 = M(2, 0);
  const double umax = I.cols - 1, vmax = I.rows - 1;
  const size_t stride = I.step1();
  const float* base = I.ptr<float>(0);
  const double x0 = lv.x.front();
  for (int r = 0; r < lv.h; ++r) {
    const double y = lv.y[static_cast<size_t>(r) * lv.w];
    // Row start: (u, v, d) at x0, then + (m00, m10, m20) per column.
    const double u0 = M(0, 0) * x0 + M(0, 1) * y + M(0, 2), v0 = M(1, 0) * x0 + M(1, 1) * y + M(1, 2);
    const double d0 = M(2, 0) * x0 + M(2, 1) * y + M(2, 2);
    float* row = warped + static_cast<size_t>(r) * lv.w;
    for (int c = 0; c < lv.w; ++c) {
      double u = u0 + m00 * c, v = v0 + m10 * c;
      if constexpr (kProjective) {
        const double inv = 1.0 / (d0 + m20 * c);
        u *= inv;
        v *= inv;
      }
      if constexpr (kChecked) {
        if (!(u >= 0 && v >= 0 && u < umax && v < vmax)) {
          row[c] = 0;
          out->push_back(r * lv.w + c);
          continue;
        }
      }
      const int iu = static_cast<int>(u), iv = static_cast<int>(v);
      const float a = static_cast<float>(u - iu), b = static_cast<float>(v - iv);
      const float* p = base + static_cast<size_t>(iv) * stride + iu;
      const float* q = p + stride;
      const float top = p[0] + a * (p[1] - p[0]), bottom = q[0] + a * (q[1] - q[0]);
      row[c] = top + b * (bottom - top);
    }
  }
}

#if defined(__SSE2__)
// WarpRows for a grid wholly inside the frame, four pixels per step in single
// precision (SSE2): coordinates, weights and the interpolation are vector
// operations, only the four neighbours are fetched one by one. Every (u, v)
// is ≥ 0 there, so truncation is floor.
template <bool kProjective>
void WarpRowsInsideSse2(const cv::Mat& I, const Eigen::Matrix3d& M, const Template::Level& lv, float* warped) {
  const size_t stride = I.step1();
  const float* base = I.ptr<float>(0);
  const double x0 = lv.x.front();
  const __m128 m00 = _mm_set1_ps(static_cast<float>(M(0, 0))), m10 = _mm_set1_ps(static_cast<float>(M(1, 0)));
  const __m128 m20 = _mm_set1_ps(static_cast<float>(M(2, 0))), one = _mm_set1_ps(1.f);
  alignas(16) int iu[4], iv[4];
  for (int r = 0; r < lv.h; ++r) {
    const double y = lv.y[static_cast<size_t>(r) * lv.w];
    const __m128 u0 = _mm_set1_ps(static_cast<float>(M(0, 0) * x0 + M(0, 1) * y + M(0, 2)));
    const __m128 v0 = _mm_set1_ps(static_cast<float>(M(1, 0) * x0 + M(1, 1) * y + M(1, 2)));
    const __m128 d0 = _mm_set1_ps(static_cast<float>(M(2, 0) * x0 + M(2, 1) * y + M(2, 2)));
    float* row = warped + static_cast<size_t>(r) * lv.w;
    for (int c = 0; c < lv.w; c += 4) {
      const int c4 = std::min(c, lv.w - 4);  // the last block overlaps the previous one
      const __m128 cc = _mm_add_ps(_mm_set1_ps(static_cast<float>(c4)), _mm_setr_ps(0, 1, 2, 3));
      __m128 u = _mm_add_ps(u0, _mm_mul_ps(m00, cc)), v = _mm_add_ps(v0, _mm_mul_ps(m10, cc));
      if constexpr (kProjective) {
        const __m128 inv = _mm_div_ps(one, _mm_add_ps(d0, _mm_mul_ps(m20, cc)));
        u = _mm_mul_ps(u, inv);
        v = _mm_mul_ps(v, inv);
      }
      const __m128i ui = _mm_cvttps_epi32(u), vi = _mm_cvttps_epi32(v);
      const __m128 a = _mm_sub_ps(u, _mm_cvtepi32_ps(ui)), b = _mm_sub_ps(v, _mm_cvtepi32_ps(vi));
      _mm_store_si128(reinterpret_cast<__m128i*>(iu), ui);
      _mm_store_si128(reinterpret_cast<__m128i*>(iv), vi);
      // Pixel k's neighbours as one vector (p00 p01 p10 p11), then transposed
      // into one vector per neighbour.
      __m128 n[4];
      for (int k = 0; k < 4; ++k) {
        const float* p = base + static_cast<size_t>(iv[k]) * stride + iu[k];
        n[k] = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(p)),
                            reinterpret_cast<const __m64*>(p + stride));
      }
      _MM_TRANSPOSE4_PS(n[0], n[1], n[2], n[3]);
      const __m128 top = _mm_add_ps(n[0], _mm_mul_ps(a, _mm_sub_ps(n[1], n[0])));
      const __m128 bottom = _mm_add_ps(n[2], _mm_mul_ps(a, _mm_sub_ps(n[3], n[2])));
      _mm_storeu_ps(row + c4, _mm_add_ps(top, _mm_mul_ps(b, _mm_sub_ps(bottom, top))));
    }
  }
}
#endif

// Samples I at w(x, u) for every template pixel (bilinear), row by row on
// the template's regular grid. Pixels whose four neighbours are not all
// inside the frame are listed in `out`, value 0.
void WarpImage(const cv::Mat& I, const Eigen::Matrix3d& M, const Template::Level& lv, float* warped,
               std::vector<int>* out) {
  out->clear();
  const bool projective = M(2, 0) != 0 || M(2, 1) != 0 || M(2, 2) != 1;
  const bool checked = !GridInside(M, lv, I.cols - 1, I.rows - 1);
#if defined(__SSE2__)
  if (!checked && lv.w >= 4) {
    if (projective) WarpRowsInsideSse2<true>(I, M, lv, warped);
    else WarpRowsInsideSse2<false>(I, M, lv, warped);
    return;
  }
#endif
  if (projective) {
    if (checked) WarpRows<true, true>(I, M, lv, warped, out);
    else WarpRows<true, false>(I, M, lv, warped, out);
  } else {
    if (checked) WarpRows<false, true>(I, M, lv, warped, out);
    else WarpRows<false, false>(I, M, lv, warped, out);
  }
}

// The blur that bilinear resampling at w adds: the mean over the grid of the
// kernel variance a(1-a) per axis (a the fractional position), estimated on
// every other row and column (a smooth statistic of the warp alone).
double ResamplingVariance(const Eigen::Matrix3d& M, const Template::Level& lv) {
  double sum = 0;
  int n = 0;
  for (int r = 0; r < lv.h; r += 2)
    for (int c = 0; c < lv.w; c += 2) {
      const size_t i = static_cast<size_t>(r) * lv.w + c;
      const Eigen::Vector3d p = M * Eigen::Vector3d(lv.x[i], lv.y[i], 1);
      const double u = p.x() / p.z(), v = p.y() / p.z();
      const double a = u - std::floor(u), b = v - std::floor(v);
      sum += a * (1 - a) + b * (1 - b);
      ++n;
    }
  return n > 0 ? 0.5 * sum / n : 0.0;
}

double MaxCornerMotion(const Warp& inc, int w, int h) {
  const double hx = 0.5 * w, hy = 0.5 * h;
  double m = 0;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(-hx, -hy), Eigen::Vector2d(hx, -hy),
                                  Eigen::Vector2d(hx, hy), Eigen::Vector2d(-hx, hy)})
    m = std::max(m, (inc.Apply(c) - c).norm());
  return m;
}

// Sigma from the gradient G by inverting the template's G(sigma) table
// (eq. 7.12 and 7.18: the Newton step on G, done exactly on the grid).
double SigmaFromGradient(const std::vector<double>& G, double step, double g) {
  const int K = static_cast<int>(G.size());
  if (g >= G[0]) return 0;
  for (int k = 0; k + 1 < K; ++k) {
    if (g <= G[k] && g >= G[k + 1]) {
      const double d = G[k] - G[k + 1];
      return step * (k + (d > 0 ? (G[k] - g) / d : 0.0));
    }
  }
  return step * (K - 1);
}

// One Gauss-Newton update from the normal equations: the inverse-
// compositional warp update w <- w o w(du)^-1 and sigma (joint step, or the
// thesis's G matching on the warped image `warped`). False when the result
// is not finite. *moved_px: the largest corner motion of the step.
bool UpdateEstimate(const Template::Level& lv, const TrackerOptions& opt, double sigma_max, const VecN& b,
                    const MatN& H, const float* warped, Warp* w, double* sigma, double* moved_px,
                    double* dsigma) {
  const int nw = lv.n_warp;
  const bool defocus = opt.method == Method::kDefocus;
  const bool joint_sigma = defocus && opt.sigma_update == SigmaUpdate::kJointIntensity;
  VecN delta = VecN::Zero(lv.n_unknowns);
  if (joint_sigma) delta = H.ldlt().solve(b);
  else delta.head(nw) = H.topLeftCorner(nw, nw).ldlt().solve(b.head(nw));
  if (!delta.allFinite()) return false;
  const Warp inc(opt.warp, Warp(opt.warp).params() + delta.head(nw));
  *w = w->Compose(inc.Inverse());
  double sigma_new = *sigma;
  if (joint_sigma) {
    sigma_new = std::clamp(*sigma + delta(nw), 0.0, sigma_max);
  } else if (defocus) {
    // The thesis's alternation (eq. 7.12, 7.18): sigma such that
    // G(T_sigma) matches G of the warped image.
    sigma_new = SigmaFromGradient(lv.G, opt.sigma_step_px, MeanGradient(warped, lv.w, lv.h));
  }
  *dsigma = sigma_new - *sigma;
  *sigma = sigma_new;
  *moved_px = MaxCornerMotion(inc, lv.w, lv.h);
  return w->AllFinite();
}

// M (template point -> level-L image px) seen in the pyramid's region.
Eigen::Matrix3d InRegion(const Eigen::Matrix3d& M, cv::Point origin, int L) {
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S(0, 2) = -static_cast<double>(origin.x >> L);
  S(1, 2) = -static_cast<double>(origin.y >> L);
  return S * M;
}

}  // namespace

void Tracker::BuildPyramid(const Warp* around) {
  // The refinement only samples near the predicted template: convert and
  // pyramid that region (the template's bounding box plus a margin for the
  // motion within the refinement and the pyrDown borders); the whole frame
  // without a prediction or when the region is most of it.
  Workspace& ws = *ws_;
  const cv::Mat& image = *ws.frame;
  const int n_levels = static_cast<int>(tmpl_->levels_.size());
  const int align = 1 << (n_levels - 1);
  cv::Rect region(0, 0, image.cols, image.rows);
  if (around != nullptr && around->AllFinite()) {
    const double hx = 0.5 * tmpl_->roi_.width, hy = 0.5 * tmpl_->roi_.height;
    double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
    for (const Eigen::Vector2d& c : {Eigen::Vector2d(-hx, -hy), Eigen::Vector2d(hx, -hy), Eigen::Vector2d(hx, hy),
                                    Eigen::Vector2d(-hx, hy)}) {
      const Eigen::Vector2d p = around->Apply(c);
      u0 = std::min(u0, p.x()), v0 = std::min(v0, p.y()), u1 = std::max(u1, p.x()), v1 = std::max(v1, p.y());
    }
    const double m = kRegionMarginPx;
    const int x0 = std::max(0, static_cast<int>(std::floor((u0 - m) / align)) * align);
    const int y0 = std::max(0, static_cast<int>(std::floor((v0 - m) / align)) * align);
    const int x1 = std::min(image.cols, static_cast<int>(std::ceil(u1 + m)));
    const int y1 = std::min(image.rows, static_cast<int>(std::ceil(v1 + m)));
    if (x1 - x0 >= 8 * align && y1 - y0 >= 8 * align &&
        static_cast<double>(x1 - x0) * (y1 - y0) < kMaxRegionFraction * image.cols * image.rows)
      region = cv::Rect(x0, y0, x1 - x0, y1 - y0);
  }
  ws.origin = region.tl();
  ws.full_frame = region.width == image.cols && region.height == image.rows;
  cv::Size size = region.size();
  for (int L = 0; L < n_levels; ++L) {
    cv::Mat& store = ws.store[L];
    if (store.rows < size.height || store.cols < size.width)
      store.create(std::max(store.rows, size.height), std::max(store.cols, size.width), CV_32F);
    ws.pyramid[L] = store(cv::Rect(0, 0, size.width, size.height));
    size = cv::Size((size.width + 1) / 2, (size.height + 1) / 2);  // pyrDown's size
  }
  image(region).convertTo(ws.pyramid[0], CV_32F);
  for (int L = 1; L < n_levels; ++L) cv::pyrDown(ws.pyramid[L - 1], ws.pyramid[L]);
}

TrackResult Tracker::Step(const cv::Mat& image, const TrackState& state) {
  const Template& t = *tmpl_;
  const TrackerOptions& opt = t.options_;
  Workspace& ws = *ws_;
  SEMVS_THROW_UNLESS(!image.empty() && image.channels() == 1 &&
                         (image.depth() == CV_8U || image.depth() == CV_16U ||
                          image.depth() == CV_32F),
                     "tracker needs a non-empty single-channel CV_8U, CV_16U or CV_32F image");
  const int n_levels = static_cast<int>(t.levels_.size());
  SEMVS_THROW_UNLESS((image.cols >> (n_levels - 1)) >= 8 && (image.rows >> (n_levels - 1)) >= 8,
                     "image too small for the pyramid");
  ws.frame = &image;
  Warp start = state.warp;
  if (state.status != TrackStatus::kLost && opt.predict_motion) start = start.Compose(state.velocity);
  BuildPyramid(state.status == TrackStatus::kLost ? nullptr : &start);

  TrackResult result;
  result.state = state;
  const double sigma_max = t.sigma_grid_px_.back();
  const double sigma0 = std::clamp(state.sigma_px, 0.0, sigma_max);
  Warp warp = state.warp;
  double sigma = sigma0;
  bool searched = false;
  std::string why;
  if (state.status == TrackStatus::kLost) {
    if (!opt.reacquire) {
      result.state.frames_since_ok = state.frames_since_ok + 1;
      result.why_lost = "lost (re-acquisition off)";
      return result;
    }
    if (!Search(state.warp, sigma0, &warp, &why)) {
      result.state.frames_since_ok = state.frames_since_ok + 1;
      result.why_lost = why;
      return result;
    }
    searched = true;
  } else {
    warp = start;
  }

  Refinement run = Refine(&warp, &sigma);
  why = Judge(run, warp, sigma);
  if (!why.empty() && !ws.full_frame) {
    // The refinement may have left the region of the frame it had: again on the whole frame.
    BuildPyramid(nullptr);
    warp = searched ? warp : start;
    sigma = sigma0;
    run = Refine(&warp, &sigma);
    why = Judge(run, warp, sigma);
  }
  if (!why.empty() && !searched && opt.reacquire) {
    // The local optimum is bad (fast motion, occlusion): try the global
    // ZNCC search on this very frame before declaring the track lost.
    Warp found = state.warp;
    std::string why_search;
    if (Search(state.warp, sigma0, &found, &why_search)) {
      double s2 = sigma0;
      Refinement run2 = Refine(&found, &s2);
      run2.iterations += run.iterations;
      const std::string why2 = Judge(run2, found, s2);
      if (why2.empty()) {
        run = run2;
        warp = found;
        sigma = s2;
        why.clear();
        searched = true;
      }
    }
  }

  result.iterations = run.iterations;
  result.converged = run.converged;
  result.quality = run.quality;
  result.visible_fraction = run.visible;
  result.gradient_g = run.gradient;
  result.why_lost = why;
  // The bilinear resampling blurs by a(1-a) per axis on top of the image's
  // own blur; the reported sigma removes it (variances add).
  result.sigma_px = std::sqrt(std::max(0.0, sigma * sigma - run.interp_var_px2));
  TrackState& s = result.state;
  if (why.empty()) {
    s.velocity = searched ? Warp(opt.warp) : state.warp.Inverse().Compose(warp);
    s.warp = warp;
    s.sigma_px = sigma;
    s.status = TrackStatus::kOk;
    s.frames_since_ok = 0;
    result.reacquired = searched;
  } else {
    // Keep the last good warp and blur: re-acquisition starts from them.
    s.status = TrackStatus::kLost;
    s.velocity = Warp(opt.warp);
    s.frames_since_ok = state.frames_since_ok + 1;
  }
  return result;
}

std::string Tracker::Judge(const Refinement& run, const Warp& warp, double sigma) const {
  const TrackerOptions& opt = tmpl_->options_;
  std::ostringstream why;
  if (!warp.AllFinite() || !std::isfinite(sigma)) {
    why << "diverged (non-finite warp)";
  } else if (std::abs(std::log(std::max(warp.scale(), 1e-9))) > opt.max_scale_change) {
    why << "diverged (scale " << warp.scale() << ")";
  } else if (run.visible < opt.min_visible_fraction) {
    why << "template left the frame (visible " << run.visible << " < "
        << opt.min_visible_fraction << ")";
  } else if (run.quality < opt.min_quality) {
    why << "low quality (ZNCC " << run.quality << " < " << opt.min_quality << ")";
  }
  return why.str();
}

bool Tracker::Search(const Warp& last, double sigma, Warp* found, std::string* why) {
  // ZNCC search over the frame with the template as last seen (rotation,
  // scale and blur of the last good warp), at a coarse pyramid level.
  const Template& t = *tmpl_;
  const TrackerOptions& opt = t.options_;
  Workspace& ws = *ws_;
  const int n_levels = static_cast<int>(t.levels_.size());
  const int R = std::min(opt.reacquire_level, n_levels - 1);
  if (!ws.full_frame) BuildPyramid(nullptr);
  const Eigen::Matrix3d M = last.Matrix();
  const Eigen::Matrix2d A = M.topLeftCorner<2, 2>();
  cv::Mat patch;
  cv::Mat src = t.reference_region_f32_;
  if (sigma > 0.1) {
    const int half = static_cast<int>(std::ceil(4 * sigma));
    cv::GaussianBlur(src, src, cv::Size(2 * half + 1, 2 * half + 1), sigma, sigma,
                     cv::BORDER_REFLECT_101);
  }
  // patch(y) = region(c + margin + A^-1 (y - c)) on the template grid.
  const Eigen::Matrix2d Ai = A.inverse();
  const Eigen::Vector2d c = t.centre_px_, off(t.margin_px_, t.margin_px_);
  const Eigen::Vector2d b = c + off - Ai * c;
  const cv::Mat map = (cv::Mat_<double>(2, 3) << Ai(0, 0), Ai(0, 1), b.x(), Ai(1, 0), Ai(1, 1), b.y());
  cv::warpAffine(src, patch, map, cv::Size(t.roi_.width, t.roi_.height),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT_101);
  for (int L = 0; L < R; ++L) cv::pyrDown(patch, patch);
  const cv::Mat& search = ws.pyramid[R];
  if (search.cols < patch.cols || search.rows < patch.rows) {
    *why = "lost (frame smaller than the template)";
    return false;
  }
  cv::matchTemplate(search, patch, ws.score, cv::TM_CCOEFF_NORMED);
  double best = 0;
  cv::Point loc;
  cv::minMaxLoc(ws.score, nullptr, &best, nullptr, &loc);
  if (!(best >= opt.reacquire_min_zncc)) {
    std::ostringstream w;
    w << "lost (search peak ZNCC " << best << " < " << opt.reacquire_min_zncc << ")";
    *why = w.str();
    return false;
  }
  Eigen::Matrix3d Mn = Eigen::Matrix3d::Identity();
  Mn.topLeftCorner<2, 2>() = A;
  Mn(0, 2) = loc.x * double(1 << R) + t.centre_px_.x();
  Mn(1, 2) = loc.y * double(1 << R) + t.centre_px_.y();
  *found = Warp::FromMatrix(opt.warp, Mn);
  return true;
}

namespace {

// Where sigma falls on the blurred-template grid: T_sigma = T[k] + a D[k].
struct SigmaCell {
  int k = 0;
  float a = 0;
};
SigmaCell CellOf(bool defocus, double sigma, double step, int K) {
  if (!defocus) return {};
  const double f = std::clamp(sigma / step, 0.0, K - 1.0);
  const int k = std::min(static_cast<int>(f), K - 1);
  return {k, static_cast<float>(sigma - k * step)};
}

// The residual e = I(w(x)) - T_sigma(x) (SSD, defocus) or the difference of
// the zero-mean unit-norm patches (ZNCC), 0 on the pixels outside the frame.
// Returns the cost |e|^2 per visible pixel (ZNCC: |e|^2 = 2 (1 - ZNCC)).
double Residual(const Template::Level& lv, Method method, SigmaCell c, const float* warped,
                const std::vector<int>& out, float* residual) {
  const int N = lv.n_px;
  CMapVecf Iw(warped, N);
  MapVecf e(residual, N);
  const double m = N - static_cast<double>(out.size());
  if (method == Method::kZncc) {
    double sum = 0, ss = 0;
    SumAndSquares(warped, N, &sum, &ss);
    const double mean = sum / m;  // the outside pixels are 0 in Iw
    const double norm = std::sqrt(std::max(ss - m * mean * mean, 1e-12));
    e = ((Iw.array() - static_cast<float>(mean)) / static_cast<float>(norm)).matrix() - CMapVecf(lv.Tn[c.k].data(), N);
  } else if (method == Method::kDefocus) {
    e = Iw - CMapVecf(lv.T[c.k].data(), N) - c.a * CMapVecf(lv.D[c.k].data(), N);
  } else {
    e = Iw - CMapVecf(lv.T[0].data(), N);
  }
  for (int i : out) e[i] = 0;
  return static_cast<double>(e.squaredNorm()) / std::max(m, 1.0);
}

// The Gauss-Newton system of the inverse-compositional step (eq. 7.5, 7.6):
// b = J^T e with J = [SD, D] precomputed, H the precomputed Hessian minus
// the pixels that fell outside the frame.
void NormalEquations(const Template::Level& lv, bool defocus, int k, const float* residual,
                     const std::vector<int>& out, VecN* b, MatN* H) {
  const int N = lv.n_px, n = lv.n_unknowns, nw = lv.n_warp;
  CMapVecf e(residual, N);
  b->resize(n);
  for (int j = 0; j < nw; ++j) (*b)(j) = CMapVecf(lv.SD[k].data() + static_cast<size_t>(j) * N, N).dot(e);
  if (defocus) (*b)(nw) = CMapVecf(lv.D[k].data(), N).dot(e);
  *H = lv.H[k];
  if (out.empty()) return;
  VecN Ji(n);
  for (int i : out) {
    for (int j = 0; j < nw; ++j) Ji(j) = lv.SD[k][static_cast<size_t>(j) * N + i];
    if (defocus) Ji(nw) = lv.D[k][i];
    H->noalias() -= Ji * Ji.transpose();
  }
}

}  // namespace

Tracker::Refinement Tracker::Refine(Warp* warp_io, double* sigma_io) {
  const Template& t = *tmpl_;
  Warp warp = *warp_io;
  double sigma = *sigma_io;
  Refinement run;
  for (int L = static_cast<int>(t.levels_.size()) - 1; L >= 0; --L) {
    const double scale = t.levels_[L]->scale;
    Warp w_level = warp.Rescaled(scale);
    run.converged = RefineLevel(L, &w_level, &sigma, &run.iterations);
    warp = w_level.Rescaled(1.0 / scale);
  }
  Assess(warp, sigma, &run);
  *warp_io = warp;
  *sigma_io = sigma;
  return run;
}

bool Tracker::RefineLevel(int L, Warp* w_io, double* sigma_io, int* iterations) {
  const Template& t = *tmpl_;
  const TrackerOptions& opt = t.options_;
  const Template::Level& lv = *t.levels_[L];
  Workspace& ws = *ws_;
  const bool defocus = opt.method == Method::kDefocus;
  const int K = static_cast<int>(t.sigma_grid_px_.size());
  const double tol = L == 0 ? opt.convergence_px : kCoarseTolerancePx;
  Warp w = *w_io;
  double sigma = *sigma_io;
  // The lowest cost seen and its estimate: a step that no longer lowers the
  // cost (model misfit makes Gauss-Newton circle around the minimum) ends the level.
  double best_cost = std::numeric_limits<double>::infinity();
  Warp best_w = w;
  double best_sigma = sigma;
  int best = -1, cur = 0;  // sampling buffers of the best and of the current evaluation
  int stalled = 0;
  bool converged = false, last_is_estimate = false;
  VecN b;
  MatN H;
  for (int it = 0; it < opt.max_iterations; ++it) {
    ++*iterations;
    cur = best == 0 ? 1 : 0;
    float* warped = ws.warped[cur].data();
    std::vector<int>& out = ws.out[cur];
    const SigmaCell c = CellOf(defocus, sigma, opt.sigma_step_px, K);
    WarpImage(ws.pyramid[L], InRegion(w.Matrix(), ws.origin, L), lv, warped, &out);
    if (lv.n_px - static_cast<double>(out.size()) < lv.n_unknowns + 2) break;
    const double cost = Residual(lv, opt.method, c, warped, out, ws.residual.data());
    if (cost < best_cost) {
      stalled = cost < best_cost * (1 - kMinCostDecrease) ? 0 : stalled + 1;
      best_cost = cost;
      best_w = w;
      best_sigma = sigma;
      best = cur;
    } else if (++stalled >= kMaxStalledSteps) {
      converged = true;
      break;
    }
    NormalEquations(lv, defocus, c.k, ws.residual.data(), out, &b, &H);
    double moved_px = 0, dsigma = 0;
    if (!UpdateEstimate(lv, opt, t.sigma_grid_px_.back(), b, H, warped, &w, &sigma, &moved_px, &dsigma)) break;
    if (moved_px < tol && std::abs(dsigma) < 0.005) {
      // The last step is the estimate; its sample (taken before this
      // sub-tolerance step) stands for it.
      converged = last_is_estimate = true;
      break;
    }
  }
  if (!last_is_estimate && best >= 0) {
    w = best_w;
    sigma = best_sigma;
    cur = best;
  }
  if (L == 0) {
    ws.final = cur;
    ws.final_valid = last_is_estimate || best >= 0;
  }
  *w_io = w;
  *sigma_io = sigma;
  return converged;
}

void Tracker::Assess(const Warp& warp, double sigma, Refinement* run) {
  // The judged figures at the final estimate (full resolution).
  const Template& t = *tmpl_;
  const Template::Level& l0 = *t.levels_.front();
  Workspace& ws = *ws_;
  const int N = l0.n_px;
  if (!ws.final_valid) {
    ws.final = 0;
    WarpImage(ws.pyramid[0], InRegion(warp.Matrix(), ws.origin, 0), l0, ws.warped[0].data(), &ws.out[0]);
  }
  const float* warped = ws.warped[ws.final].data();
  const std::vector<int>& out = ws.out[ws.final];
  run->interp_var_px2 = ResamplingVariance(warp.Matrix(), l0);
  const bool defocus = t.options_.method == Method::kDefocus;
  const SigmaCell c = CellOf(defocus, sigma, t.options_.sigma_step_px, static_cast<int>(t.sigma_grid_px_.size()));
  MapVecf model(ws.model.data(), N);
  model = CMapVecf(l0.T[c.k].data(), N);
  if (defocus) model += c.a * CMapVecf(l0.D[c.k].data(), N);
  run->visible = (N - static_cast<double>(out.size())) / N;
  run->quality = MaskedZncc(warped, ws.model.data(), N, out);
  run->gradient = MeanGradient(warped, l0.w, l0.h);
}

cv::Mat Tracker::WarpedPatch() const {
  const Template::Level& l0 = *tmpl_->levels_.front();
  return cv::Mat(l0.h, l0.w, CV_32F, ws_->warped[ws_->final].data());
}

double Zncc(const float* a, const float* b, int n) {
  static const std::vector<int> kNone;
  return MaskedZncc(a, b, n, kNone);
}

}  // namespace semvs::tracker
