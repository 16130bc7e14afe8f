#include "semvs/servo/photometric.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "semvs/common/check.h"

namespace semvs::servo {

using RowMajorJ = Eigen::Matrix<float, Eigen::Dynamic, 6>;

struct DesiredImage::Data {
  FeatureOptions options;
  int width = 0, height = 0;
  uint64_t seq = 0;
  cv::Rect roi;                  // pixels considered (border removed)
  int n_roi = 0;                 // roi.area()
  int n_used = 0;                // roi pixels with non-zero weight
  std::vector<float> desired;    // filtered desired intensity, roi row-major
  std::vector<float> weight;     // 0/1 per roi pixel; empty = all ones
  // Geometry per roi pixel: w = s (gu, gv, -(xn gu + yn gv)) (xn = yn = 0 for
  // the parallel model) and d = X - X_r (camera frame, um).
  std::vector<float> s, xn, yn, dx, dy, dz;
  RowMajorJ j_stage;             // J* (n_roi x 6), zero rows where masked
  // J is linear in the gradient: J_i = g_u A_i + g_v B_i (6 floats each per
  // roi pixel, mask applied), and the desired gradient, for the current and
  // mean interaction matrices without per-pixel geometry work.
  std::vector<float> jac_a, jac_b, des_gu, des_gv;
  Matrix6d hessian = Matrix6d::Zero();
  Eigen::Matrix3d c_R_F = Eigen::Matrix3d::Identity();
  double pixels_per_um = 0;      // at the reference depth
  double char_length_um = 0;
  Eigen::Vector3d ref_c = Eigen::Vector3d::Zero();
  cv::Mat filtered_full;         // CV_32F
  double desired_mean = 0, desired_std = 0;  // of the used pixels (normalize_intensity)
};

const char* ToString(ProjectionModel m) { return m == ProjectionModel::kParallel ? "parallel" : "perspective"; }
const char* ToString(ControlLaw l) { return l == ControlLaw::kGaussNewton ? "gn" : "lm"; }
const char* ToString(JacobianAt j) {
  switch (j) {
    case JacobianAt::kDesired: return "desired";
    case JacobianAt::kCurrent: return "current";
    case JacobianAt::kMean: return "mean";
  }
  return "?";
}
const char* ToString(ServoPhase p) { return p == ServoPhase::kFine ? "fine" : "coarse"; }

bool Parse(const std::string& s, ProjectionModel* out) {
  if (s == "parallel") *out = ProjectionModel::kParallel;
  else if (s == "perspective") *out = ProjectionModel::kPerspective;
  else return false;
  return true;
}
bool Parse(const std::string& s, ControlLaw* out) {
  if (s == "gn") *out = ControlLaw::kGaussNewton;
  else if (s == "lm") *out = ControlLaw::kLevenbergMarquardt;
  else return false;
  return true;
}
bool Parse(const std::string& s, JacobianAt* out) {
  if (s == "desired") *out = JacobianAt::kDesired;
  else if (s == "current") *out = JacobianAt::kCurrent;
  else if (s == "mean") *out = JacobianAt::kMean;
  else return false;
  return true;
}

std::string DofMaskToString(uint8_t mask) {
  static const char* kNames[6] = {"vx", "vy", "vz", "wx", "wy", "wz"};
  std::string out;
  for (int i = 0; i < 6; ++i)
    if (mask & (1u << i)) out += (out.empty() ? "" : ",") + std::string(kNames[i]);
  return out;
}

Eigen::Isometry3d DefaultCameraTStage(double nominal_wd_mm) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  T.translation() = Eigen::Vector3d(0, 0, nominal_wd_mm * 1000.0);
  return T;
}

namespace {
bool Fail(std::string* why, const std::string& msg) {
  if (why) *why = msg;
  return false;
}

// Converts to float and applies the feature's Gaussian pre-filter.
void Filter(const cv::Mat& image, double sigma_px, cv::Mat* converted, cv::Mat* out) {
  image.convertTo(*converted, CV_32F);
  if (sigma_px > 0) {
    cv::GaussianBlur(*converted, *out, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_REFLECT);
  } else {
    converted->copyTo(*out);
  }
}

// One pixel's row of the stage-frame Jacobian from its image gradient
// (grey/px) and geometry: J = -[w, d x w] B (see photometric.h).
inline void JacobianRow(const DesiredImage::Data& g, int i, float gu, float gv, float* row) {
  const float s = g.s[i];
  const float w1 = s * gu, w2 = s * gv;
  const float w3 = g.xn.empty() ? 0.f : -s * (g.xn[i] * gu + g.yn[i] * gv);
  const float dx = g.dx[i], dy = g.dy[i], dz = g.dz[i];
  const float c[6] = {-w1, -w2, -w3, -(dy * w3 - dz * w2), -(dz * w1 - dx * w3), -(dx * w2 - dy * w1)};
  const Eigen::Matrix3d& R = g.c_R_F;
  // Row vector times B = diag(R, R).
  for (int k = 0; k < 3; ++k) {
    row[k] = static_cast<float>(c[0] * R(0, k) + c[1] * R(1, k) + c[2] * R(2, k));
    row[3 + k] = static_cast<float>(c[3] * R(0, k) + c[4] * R(1, k) + c[5] * R(2, k));
  }
}

// Image gradient (grey/px) of a filtered full-frame image at roi pixel (x, y):
// the 5-tap central derivative (-1, 8, 0, -8, 1) / 12, exact to 4th order
// (the 3-tap one underestimates a 7 px wavelength by 14 %).
inline void Gradient(const cv::Mat& f, int x, int y, float* gu, float* gv) {
  constexpr float k1 = 8.f / 12.f, k2 = 1.f / 12.f;
  const float* r = f.ptr<float>(y);
  *gu = k1 * (r[x + 1] - r[x - 1]) - k2 * (r[x + 2] - r[x - 2]);
  *gv = k1 * (f.ptr<float>(y + 1)[x] - f.ptr<float>(y - 1)[x]) - k2 * (f.ptr<float>(y + 2)[x] - f.ptr<float>(y - 2)[x]);
}

// normalize_intensity: maps `filtered` (full frame) affinely so that its used
// pixels have the desired image's mean and standard deviation.
Status NormalizeToDesired(const DesiredImage::Data& g, cv::Mat* filtered) {
  double sum = 0, sq = 0, wsum = 0;
  int i = 0;
  for (int y = g.roi.y; y < g.roi.y + g.roi.height; ++y) {
    const float* r = filtered->ptr<float>(y) + g.roi.x;
    for (int x = 0; x < g.roi.width; ++x, ++i) {
      const double wk = g.weight.empty() ? 1.0 : g.weight[i];
      sum += wk * r[x];
      sq += wk * double(r[x]) * r[x];
      wsum += wk;
    }
  }
  const double mean = sum / wsum, sd = std::sqrt(std::max(0.0, sq / wsum - mean * mean));
  if (!(sd > 1e-3 * std::max(1.0, g.desired_std)))
    return Refused("normalize_intensity: the current image is flat (no contrast to normalise)");
  const double a = g.desired_std / sd;
  filtered->convertTo(*filtered, CV_32F, a, g.desired_mean - a * mean);
  return Status::Ok();
}

Status CheckFrame(const Frame& frame, const char* what) {
  if (frame.image.empty()) return InvalidInput(std::string(what) + " image is empty");
  if (frame.image.channels() != 1 || (frame.image.depth() != CV_8U && frame.image.depth() != CV_16U &&
                                      frame.image.depth() != CV_32F))
    return InvalidInput(std::string(what) + " image must be mono8, mono16 or 32F single channel");
  return Status::Ok();
}
}  // namespace

bool FeatureOptions::IsValid(std::string* why) const {
  if (projection != ProjectionModel::kParallel && projection != ProjectionModel::kPerspective)
    return Fail(why, "projection is unknown");
  if (border_px < 3) return Fail(why, "border_px must be >= 3 (5-tap derivative)");
  if (!(blur_sigma_px >= 0) || blur_sigma_px > 20) return Fail(why, "blur_sigma_px must be in [0, 20]");
  if (!(focal_px >= 0) || !std::isfinite(focal_px)) return Fail(why, "focal_px must be >= 0 and finite");
  if (!camera_T_stage.matrix().allFinite() || !reference_point_stage_um.allFinite())
    return Fail(why, "camera_T_stage and reference_point_stage_um must be finite");
  const Eigen::Matrix3d R = camera_T_stage.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    return Fail(why, "camera_T_stage rotation is not a proper rotation");
  return true;
}

bool CoarseOptions::IsValid(std::string* why) const {
  if (!(min_response >= 0 && min_response < 1)) return Fail(why, "coarse.min_response must be in [0, 1)");
  if (!(trigger_shift_px >= 0) || !(trigger_rotation_rad >= 0)) return Fail(why, "coarse triggers must be >= 0");
  if (max_steps < 0 || max_steps > 20) return Fail(why, "coarse.max_steps must be in [0, 20]");
  if (max_size_px < 32) return Fail(why, "coarse.max_size_px must be >= 32");
  if (!(min_confidence > -1 && min_confidence < 1)) return Fail(why, "coarse.min_confidence must be in (-1, 1)");
  if (!(min_overlap > 0 && min_overlap < 1)) return Fail(why, "coarse.min_overlap must be in (0, 1)");
  if (!(max_rotation_rad >= 0 && max_rotation_rad <= M_PI / 2)) return Fail(why, "coarse.max_rotation_rad must be in [0, pi/2]");
  if (!(rotation_step_rad > 1e-4 && rotation_step_rad <= 0.2)) return Fail(why, "coarse.rotation_step_rad must be in (1e-4, 0.2]");
  return true;
}

bool ServoOptions::IsValid(std::string* why) const {
  // Upper bounds: absurd values (a unit error, or the 1e9 a hostile client
  // sent over DDS, issue 19) are refused rather than obeyed.
  if (!(gain > 0 && gain <= kMaxGain)) return Fail(why, "gain must be in (0, 100] (1/s)");
  if (!(mu >= 0 && mu <= kMaxMu)) return Fail(why, "mu must be in [0, 1e6]");
  if (dof_mask & ~kDof6) return Fail(why, "dof_mask has bits beyond the 6 DoFs");
  if (!(tikhonov_relative >= 0 && tikhonov_relative < 1)) return Fail(why, "tikhonov_relative must be in [0, 1)");
  if (!(weak_dof_ratio >= 0 && weak_dof_ratio < 1)) return Fail(why, "weak_dof_ratio must be in [0, 1)");
  if (!(hold_dof_ratio >= 0 && hold_dof_ratio <= weak_dof_ratio))
    return Fail(why, "hold_dof_ratio must be in [0, weak_dof_ratio]");
  if (!(perspective_tikhonov_relative >= 0 && perspective_tikhonov_relative < 1))
    return Fail(why, "perspective_tikhonov_relative must be in [0, 1)");
  if (!(perspective_hold_dof_ratio >= 0 && perspective_hold_dof_ratio <= weak_dof_ratio))
    return Fail(why, "perspective_hold_dof_ratio must be in [0, weak_dof_ratio]");
  if (!(period_s > 0) || !std::isfinite(period_s)) return Fail(why, "period_s must be > 0");
  if (!(release_step_px >= 0)) return Fail(why, "release_step_px must be >= 0");
  if (!(release_error_fraction >= 0 && release_error_fraction <= 1))
    return Fail(why, "release_error_fraction must be in [0, 1]");
  if (!(weak_dof_share > 0 && weak_dof_share < 1)) return Fail(why, "weak_dof_share must be in (0, 1)");
  if (law != ControlLaw::kGaussNewton && law != ControlLaw::kLevenbergMarquardt) return Fail(why, "law is unknown");
  if (jacobian != JacobianAt::kDesired && jacobian != JacobianAt::kCurrent && jacobian != JacobianAt::kMean)
    return Fail(why, "jacobian is unknown");
  return coarse.IsValid(why);
}

Result<DesiredImage> DesiredImage::Make(const Frame& desired, const FeatureOptions& options, const cv::Mat& depth_um,
                                        const cv::Mat& mask) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidInput("feature options: " + why);
  if (Status s = CheckFrame(desired, "desired"); !s.ok()) return s;
  const int w = desired.image.cols, h = desired.image.rows;
  if (w <= 2 * options.border_px + 4 || h <= 2 * options.border_px + 4)
    return InvalidInput("desired image too small for border_px " + std::to_string(options.border_px));
  if (!(desired.pixel_size_um > 0) || !std::isfinite(desired.pixel_size_um))
    return InvalidInput("desired frame has no pixel size (pixel_size_um must be > 0)");
  if (!depth_um.empty() && (depth_um.type() != CV_32F || depth_um.size() != desired.image.size()))
    return InvalidInput("depth_um must be CV_32F of the frame size");
  if (!mask.empty() && (mask.type() != CV_8U || mask.size() != desired.image.size()))
    return InvalidInput("mask must be CV_8U of the frame size");

  auto d = std::make_shared<Data>();
  d->options = options;
  d->width = w;
  d->height = h;
  d->seq = desired.seq;
  const int b = options.border_px;
  d->roi = cv::Rect(b, b, w - 2 * b, h - 2 * b);
  d->n_roi = d->roi.area();
  d->c_R_F = options.camera_T_stage.linear();
  d->ref_c = options.camera_T_stage * options.reference_point_stage_um;
  const double z_ref = d->ref_c.z();
  const bool perspective = options.projection == ProjectionModel::kPerspective;
  if (perspective && !(z_ref > 0)) return InvalidInput("perspective model: the reference point must be in front of the camera");
  const double f_px = perspective ? (options.focal_px > 0 ? options.focal_px : z_ref / desired.pixel_size_um) : 0;
  d->pixels_per_um = perspective ? f_px / z_ref : 1.0 / desired.pixel_size_um;
  d->char_length_um = 0.5 * std::max(w, h) / d->pixels_per_um;

  cv::Mat converted;
  Filter(desired.image, options.blur_sigma_px, &converted, &d->filtered_full);

  const double u0 = 0.5 * (w - 1), v0 = 0.5 * (h - 1);
  const int n = d->n_roi;
  d->desired.resize(n);
  d->s.resize(n);
  d->dx.resize(n);
  d->dy.resize(n);
  d->dz.resize(n);
  if (perspective) {
    d->xn.resize(n);
    d->yn.resize(n);
  }
  if (!mask.empty()) d->weight.assign(n, 1.f);
  d->j_stage.resize(n, 6);
  d->jac_a.resize(size_t(n) * 6);
  d->jac_b.resize(size_t(n) * 6);
  d->des_gu.resize(n);
  d->des_gv.resize(n);
  int i = 0;
  int used = 0;
  double grad_sq = 0;
  for (int y = d->roi.y; y < d->roi.y + d->roi.height; ++y) {
    for (int x = d->roi.x; x < d->roi.x + d->roi.width; ++x, ++i) {
      d->desired[i] = d->filtered_full.at<float>(y, x);
      double Z = depth_um.empty() ? z_ref : depth_um.at<float>(y, x);
      if (!std::isfinite(Z) || (perspective && !(Z > 0))) Z = z_ref;
      double X, Y;
      if (perspective) {
        const double xn = (x - u0) / f_px, yn = (y - v0) / f_px;
        d->xn[i] = static_cast<float>(xn);
        d->yn[i] = static_cast<float>(yn);
        d->s[i] = static_cast<float>(f_px / Z);
        X = xn * Z;
        Y = yn * Z;
      } else {
        d->s[i] = static_cast<float>(d->pixels_per_um);
        X = (x - u0) / d->pixels_per_um;
        Y = (y - v0) / d->pixels_per_um;
      }
      d->dx[i] = static_cast<float>(X - d->ref_c.x());
      d->dy[i] = static_cast<float>(Y - d->ref_c.y());
      d->dz[i] = static_cast<float>(Z - z_ref);
      float gu, gv;
      Gradient(d->filtered_full, x, y, &gu, &gv);
      float tmp[6];
      JacobianRow(*d, i, gu, gv, tmp);
      const bool on = mask.empty() || mask.at<uint8_t>(y, x) != 0;
      if (!on) d->weight[i] = 0.f;
      for (int k = 0; k < 6; ++k) d->j_stage(i, k) = on ? tmp[k] : 0.f;
      float ra[6], rb[6];
      JacobianRow(*d, i, 1.f, 0.f, ra);
      JacobianRow(*d, i, 0.f, 1.f, rb);
      for (int k = 0; k < 6; ++k) {
        d->jac_a[size_t(i) * 6 + k] = on ? ra[k] : 0.f;
        d->jac_b[size_t(i) * 6 + k] = on ? rb[k] : 0.f;
      }
      d->des_gu[i] = gu;
      d->des_gv[i] = gv;
      if (on) {
        ++used;
        grad_sq += double(gu) * gu + double(gv) * gv;
      }
    }
  }
  d->n_used = used;
  {
    double sum = 0, sq = 0;
    for (int k = 0; k < n; ++k) {
      const double wk = d->weight.empty() ? 1.0 : d->weight[k];
      sum += wk * d->desired[k];
      sq += wk * double(d->desired[k]) * d->desired[k];
    }
    d->desired_mean = used > 0 ? sum / used : 0;
    d->desired_std = used > 0 ? std::sqrt(std::max(0.0, sq / used - d->desired_mean * d->desired_mean)) : 0;
  }
  if (used < 64) return InvalidInput("fewer than 64 usable pixels after border and mask");
  // A texture-less desired image has no interaction matrix to speak of.
  if (grad_sq / used < 1e-8) return Refused("desired image is texture-less (zero gradient): nothing to servo on");
  d->hessian = (d->j_stage.transpose().cast<double>() * d->j_stage.cast<double>());
  return DesiredImage(std::move(d));
}

int DesiredImage::width() const { return data_->width; }
int DesiredImage::height() const { return data_->height; }
uint64_t DesiredImage::frame_seq() const { return data_->seq; }
const FeatureOptions& DesiredImage::options() const { return data_->options; }
int DesiredImage::pixel_count() const { return data_->n_used; }
double DesiredImage::pixels_per_um() const { return data_->pixels_per_um; }
double DesiredImage::characteristic_length_um() const { return data_->char_length_um; }
Eigen::Vector3d DesiredImage::reference_point_camera_um() const { return data_->ref_c; }
Matrix6d DesiredImage::Hessian() const { return data_->hessian; }
cv::Mat DesiredImage::FilteredImage() const { return data_->filtered_full.clone(); }

Eigen::MatrixXd DesiredImage::InteractionMatrix() const { return data_->j_stage.cast<double>(); }

Eigen::MatrixXd InteractionMatrixOf(const cv::Mat& image, const DesiredImage& geometry) {
  const auto& g = geometry.data();
  SEMVS_THROW_UNLESS(image.cols == g.width && image.rows == g.height, "image size differs from the desired image");
  cv::Mat converted, filtered;
  Filter(image, g.options.blur_sigma_px, &converted, &filtered);
  Eigen::MatrixXd J(g.n_roi, 6);
  int i = 0;
  for (int y = g.roi.y; y < g.roi.y + g.roi.height; ++y)
    for (int x = g.roi.x; x < g.roi.x + g.roi.width; ++x, ++i) {
      float gu, gv, row[6];
      Gradient(filtered, x, y, &gu, &gv);
      JacobianRow(g, i, gu, gv, row);
      const float wgt = g.weight.empty() ? 1.f : g.weight[i];
      for (int k = 0; k < 6; ++k) J(i, k) = row[k] * wgt;
    }
  return J;
}

namespace {

// The controlled DoFs' system in scaled units: rotations times the
// characteristic length L, so a column is grey per um of motion at distance L
// and the eigenvalues are comparable. idx[r] is the DoF of row r.
struct ScaledSystem {
  int k = 0;
  int idx[6] = {};
  Eigen::MatrixXd H;
  Eigen::VectorXd b, scale;
};

ScaledSystem Scale(const Matrix6d& H, const Vector6d& b, uint8_t mask, double char_length_um) {
  ScaledSystem s;
  for (int j = 0; j < 6; ++j)
    if (mask & (1u << j)) s.idx[s.k++] = j;
  s.H.resize(s.k, s.k);
  s.b.resize(s.k);
  s.scale.resize(s.k);
  for (int r = 0; r < s.k; ++r) s.scale[r] = s.idx[r] >= 3 ? 1.0 / char_length_um : 1.0;
  for (int r = 0; r < s.k; ++r) {
    s.b[r] = s.scale[r] * b[s.idx[r]];
    for (int c = 0; c < s.k; ++c) s.H(r, c) = s.scale[r] * H(s.idx[r], s.idx[c]) * s.scale[c];
  }
  return s;
}

// Singular values, raw condition number, weak and held DoF masks (a DoF
// whose share of a weak eigenvector exceeds weak_dof_share). Returns lambda_max.
// The Tikhonov floor and the hold ratio of the projection model in use.
struct ObservabilityFloor {
  double tikhonov_relative = 0;
  double hold_dof_ratio = 0;
};

ObservabilityFloor FloorFor(ProjectionModel model, const ServoOptions& o) {
  if (model == ProjectionModel::kPerspective) return {o.perspective_tikhonov_relative, o.perspective_hold_dof_ratio};
  return {o.tikhonov_relative, o.hold_dof_ratio};
}

double Observability(const ScaledSystem& s, bool hold_weak, const ServoOptions& o, const ObservabilityFloor& floor,
                     ServoDiagnostics* diag) {
  const int k = s.k;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(s.H);
  const Eigen::VectorXd lambda = eig.eigenvalues();  // ascending
  const double lmax = std::max(lambda[k - 1], 0.0);
  diag->singular_value_count = k;
  for (int r = 0; r < k; ++r) diag->singular_values[r] = std::max(lambda[k - 1 - r], 0.0);
  diag->condition_number_raw = lambda[0] > 0 ? lmax / lambda[0] : std::numeric_limits<double>::infinity();
  diag->weak_dof_mask = 0;
  diag->held_dof_mask = 0;
  for (int r = 0; r < k; ++r) {
    const double ratio = lmax > 0 ? std::sqrt(std::max(lambda[r], 0.0) / lmax) : 0.0;
    if (ratio >= o.weak_dof_ratio) continue;
    for (int c = 0; c < k; ++c)
      if (eig.eigenvectors()(c, r) * eig.eigenvectors()(c, r) > o.weak_dof_share) {
        diag->weak_dof_mask |= uint8_t(1u << s.idx[c]);
        if (ratio < floor.hold_dof_ratio || hold_weak) diag->held_dof_mask |= uint8_t(1u << s.idx[c]);
      }
  }
  return lmax;
}

// The system without the held DoFs (they keep zero velocity).
ScaledSystem WithoutHeld(const ScaledSystem& s, uint8_t held_mask) {
  ScaledSystem out;
  int keep[6];
  for (int r = 0; r < s.k; ++r)
    if (!(held_mask & (1u << s.idx[r]))) keep[out.k++] = r;
  out.H.resize(out.k, out.k);
  out.b.resize(out.k);
  out.scale.resize(out.k);
  for (int r = 0; r < out.k; ++r) {
    out.b[r] = s.b[keep[r]];
    out.scale[r] = s.scale[keep[r]];
    out.idx[r] = s.idx[keep[r]];
    for (int c = 0; c < out.k; ++c) out.H(r, c) = s.H(keep[r], keep[c]);
  }
  return out;
}

// A = H + mu diag(H) (eq. 5.10) or H (Gauss-Newton), plus the Tikhonov floor;
// q_dot = -lambda A^-1 J^T e, back in unscaled units.
void SolveDamped(const ScaledSystem& s, double lmax, const ServoOptions& o, const ObservabilityFloor& floor,
                 ServoOutput* out) {
  Eigen::MatrixXd A = s.H;
  if (o.law == ControlLaw::kLevenbergMarquardt) A.diagonal() += o.mu * s.H.diagonal();
  A.diagonal().array() += floor.tikhonov_relative * lmax;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_a(A, Eigen::EigenvaluesOnly);
  out->diagnostics.condition_number = eig_a.eigenvalues()[0] > 0
                                          ? eig_a.eigenvalues()[s.k - 1] / eig_a.eigenvalues()[0]
                                          : std::numeric_limits<double>::infinity();
  const Eigen::VectorXd y = -o.gain * A.ldlt().solve(s.b);
  out->twist.setZero();
  for (int r = 0; r < s.k; ++r) out->twist[s.idx[r]] = s.scale[r] * y[r];
  if (!out->twist.allFinite()) {
    out->twist.setZero();
    out->status = Failed("control law produced a non-finite twist");
  }
}

// Control law on the selected DoFs (eq. 5.8 / 5.10) plus diagnostics.
void SolveLaw(const Matrix6d& H, const Vector6d& b, uint8_t mask, double char_length_um, bool hold_weak,
              ProjectionModel model, const ServoOptions& o, ServoOutput* out) {
  ScaledSystem s = Scale(H, b, mask, char_length_um);
  const ObservabilityFloor floor = FloorFor(model, o);
  const double lmax = Observability(s, hold_weak, o, floor, &out->diagnostics);
  if (!(lmax > 0)) {
    out->status = Refused("interaction matrix is zero on the controlled DoFs (no texture?)");
    return;
  }
  if (out->diagnostics.held_dof_mask) {
    s = WithoutHeld(s, out->diagnostics.held_dof_mask);
    if (s.k == 0) {
      out->twist.setZero();
      out->diagnostics.condition_number = std::numeric_limits<double>::infinity();
      return;
    }
  }
  SolveDamped(s, lmax, o, floor, out);
}

// The current frame is usable against `g`: type, and the desired image's size.
Status CheckCurrent(const Frame& current, const DesiredImage::Data& g) {
  if (Status s = CheckFrame(current, "current"); !s.ok()) return s;
  if (current.image.cols != g.width || current.image.rows != g.height) {
    std::ostringstream m;
    m << "frame size " << current.image.cols << "x" << current.image.rows << " differs from the desired image "
      << g.width << "x" << g.height;
    return InvalidInput(m.str());
  }
  return Status::Ok();
}

// The DoFs the law controls: the option's mask, or 5 DoF (parallel) / 6 DoF
// (perspective); never v_z under the parallel model (eq. 3.13: null column).
uint8_t ControlledDofs(const DesiredImage::Data& g, const ServoOptions& options) {
  const bool perspective = g.options.projection == ProjectionModel::kPerspective;
  uint8_t mask = options.dof_mask ? options.dof_mask : (perspective ? kDof6 : kDof5);
  if (!perspective) mask &= uint8_t(~kDofVz);
  return mask;
}

// Error e = I - I* (eq. 5.1) over the used pixels, weighted where the desired
// image has weights; its sums go to the diagnostics.
void ComputeError(const DesiredImage::Data& g, ServoWorkspace& ws, ServoDiagnostics* diag) {
  ws.error.resize(g.n_roi);
  float* e = ws.error.data();
  double abs_sum = 0, sq_sum = 0;
  int i = 0;
  for (int y = g.roi.y; y < g.roi.y + g.roi.height; ++y) {
    const float* r = ws.filtered.ptr<float>(y) + g.roi.x;
    const float* dd = g.desired.data() + i;
    const float* wt = g.weight.empty() ? nullptr : g.weight.data() + i;
    for (int x = 0; x < g.roi.width; ++x) {
      const float v = wt ? (r[x] - dd[x]) * wt[x] : r[x] - dd[x];
      e[i + x] = v;
      abs_sum += std::fabs(v);
      sq_sum += double(v) * v;
    }
    i += g.roi.width;
  }
  diag->n_pixels = g.n_used;
  diag->error_sq_sum = sq_sum;
  diag->error_mean_abs = abs_sum / g.n_used;
  diag->error_rms = std::sqrt(sq_sum / g.n_used);
}

// Coarse global alignment (§5.3.3), when asked and not done yet. True when
// this step is a coarse one (`out` then holds its twist); otherwise the fine
// servo runs, and next_state.coarse_done says whether coarse is over.
bool CoarseStep(const DesiredImage& desired, const ServoOptions& options, const ServoState& state, uint8_t mask,
                ServoWorkspace& ws, ServoOutput* out) {
  if (!options.coarse.enabled || state.coarse_done) return false;
  if (state.coarse_steps >= options.coarse.max_steps) {
    out->next_state.coarse_done = true;
    return false;
  }
  auto est = CoarseAlign(ws.filtered, desired.data().filtered_full, options.coarse);
  if (!est.ok() || (est->shift_px.norm() <= options.coarse.trigger_shift_px &&
                    std::fabs(est->rotation_rad) <= options.coarse.trigger_rotation_rad)) {
    out->next_state.coarse_done = true;  // aligned, or no estimate: the fine servo takes over
    return false;
  }
  out->phase = ServoPhase::kCoarse;
  out->coarse = *est;
  Twist6 t = CoarseTwist(*est, desired, options.period_s);
  for (int j = 0; j < 6; ++j)
    if (!(mask & (1u << j))) t[j] = 0;
  out->twist = t;
  out->next_state.coarse_steps = state.coarse_steps + 1;
  return true;
}

// J^T e and J^T J with J at the current image (or the mean of current and
// desired gradients: J is linear in the gradient), accumulated in blocks of
// rows in float and summed in double.
void CurrentJacobianSystem(const DesiredImage::Data& g, bool mean, ServoWorkspace& ws, Matrix6d* H, Vector6d* b) {
  constexpr int kBlock = 1024;
  const float* e = ws.error.data();
  ws.block.resize(kBlock, 6);
  Eigen::Matrix<float, 6, 6> Hb;
  Eigen::Matrix<float, 6, 1> bb;
  H->setZero();
  int fill = 0, start = 0;
  auto flush = [&]() {
    if (fill == 0) return;
    const auto blk = ws.block.topRows(fill);
    Hb.noalias() = blk.transpose() * blk;
    bb.noalias() = blk.transpose() * Eigen::Map<const Eigen::VectorXf>(e + start, fill);
    *H += Hb.cast<double>();
    *b += bb.cast<double>();
    start += fill;
    fill = 0;
  };
  constexpr float k1 = 8.f / 12.f, k2 = 1.f / 12.f;
  int i = 0;
  for (int y = g.roi.y; y < g.roi.y + g.roi.height; ++y) {
    const float* r = ws.filtered.ptr<float>(y);
    const float *rm1 = ws.filtered.ptr<float>(y - 1), *rp1 = ws.filtered.ptr<float>(y + 1);
    const float *rm2 = ws.filtered.ptr<float>(y - 2), *rp2 = ws.filtered.ptr<float>(y + 2);
    for (int x = g.roi.x; x < g.roi.x + g.roi.width; ++x, ++i) {
      // Same 5-tap derivative as Gradient().
      float gu = k1 * (r[x + 1] - r[x - 1]) - k2 * (r[x + 2] - r[x - 2]);
      float gv = k1 * (rp1[x] - rm1[x]) - k2 * (rp2[x] - rm2[x]);
      if (mean) {
        gu = 0.5f * (gu + g.des_gu[i]);
        gv = 0.5f * (gv + g.des_gv[i]);
      }
      const float* A = g.jac_a.data() + size_t(i) * 6;
      const float* B = g.jac_b.data() + size_t(i) * 6;
      for (int k = 0; k < 6; ++k) ws.block(fill, k) = gu * A[k] + gv * B[k];
      if (++fill == kBlock) flush();
    }
  }
  flush();
}

// J^T e and H for the selected evaluation point of the interaction matrix.
void GaussNewtonSystem(const DesiredImage::Data& g, JacobianAt at, ServoWorkspace& ws, Matrix6d* H, Vector6d* b) {
  b->setZero();
  if (at == JacobianAt::kDesired) {
    const Eigen::Map<const Eigen::VectorXf> ev(ws.error.data(), g.n_roi);
    *b = (g.j_stage.transpose() * ev).cast<double>();
    *H = g.hessian;
    return;
  }
  CurrentJacobianSystem(g, at == JacobianAt::kMean, ws, H, b);
}

// Staged schedule: release the held weak DoFs once the commanded motion is
// small and the error is inside the basin.
void UpdateWeakRelease(const DesiredImage::Data& g, const ServoOptions& options, const ServoState& state,
                       ServoOutput* out) {
  const double move_px = std::max(out->twist.head<3>().norm(), out->twist.tail<3>().norm() * g.char_length_um) *
                         options.period_s * g.pixels_per_um;
  const double first = out->next_state.first_fine_error;
  // After a coarse alignment the first fine step is already inside the
  // basin (its error is the noise floor, which never halves): release on
  // small steps alone.
  const bool in_basin =
      state.coarse_done || out->diagnostics.error_mean_abs < options.release_error_fraction * first;
  if (move_px < options.release_step_px && in_basin) out->next_state.weak_released = true;
}

}  // namespace

ServoOutput ServoStep(const Frame& current, const DesiredImage& desired, const ServoOptions& options,
                      const ServoState& state, ServoWorkspace* workspace) {
  ServoOutput out;
  out.next_state = state;
  std::string why;
  if (!options.IsValid(&why)) {
    out.status = InvalidInput("servo options: " + why);
    return out;
  }
  const auto& g = desired.data();
  if (Status s = CheckCurrent(current, g); !s.ok()) {
    out.status = s;
    return out;
  }
  ServoWorkspace local;
  ServoWorkspace& ws = workspace ? *workspace : local;
  Filter(current.image, g.options.blur_sigma_px, &ws.current_f, &ws.filtered);
  if (options.normalize_intensity) {
    if (Status s = NormalizeToDesired(g, &ws.filtered); !s.ok()) {
      out.status = s;
      return out;
    }
  }
  const uint8_t mask = ControlledDofs(g, options);
  out.dof_mask = mask;
  ComputeError(g, ws, &out.diagnostics);
  out.next_state.iteration = state.iteration + 1;
  if (CoarseStep(desired, options, state, mask, ws, &out)) return out;

  Vector6d b;
  Matrix6d H;
  GaussNewtonSystem(g, options.jacobian, ws, &H, &b);
  const bool hold_weak = options.staged_weak_dofs && !state.weak_released;
  SolveLaw(H, b, mask, g.char_length_um, hold_weak, g.options.projection, options, &out);
  if (state.first_fine_error == 0) out.next_state.first_fine_error = out.diagnostics.error_mean_abs;
  if (hold_weak && out.status.ok()) UpdateWeakRelease(g, options, state, &out);
  return out;
}

}  // namespace semvs::servo
