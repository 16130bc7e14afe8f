#pragma once
// The gradient feature G (thesis eq. 4.20–4.21, Sobel gradients of eq. 4.7)
// and its z Jacobian L_G = ∂G/∂Z (eq. 4.23–4.30 analytic; eq. 4.32–4.42
// dynamic rational approximation with Tikhonov-regularised least squares).
//
// Analytic Jacobian. With the Gaussian defocus model (eq. 4.16–4.17) the
// kernel derivative of eq. 4.28 is ∂f/∂σ = σ ∇²f, i.e. the blurred image obeys
// the heat equation ∂I/∂(σ²) = ½ ∇²I. Eq. 4.29–4.30 therefore need only the
// *current* image (not the unknown sharp I*):
//   ∂∇I/∂σ = σ ∇(∇²I),   ∂G/∂σ = 2σ Σ ∇I·∇(∇²I)         (eq. 4.26)
//   ∂G/∂(σ²) = Σ (Ix ∂x∇²I + Iy ∂y∇²I)
// and L_G = ∂G/∂(σ²) · ∂(σ²)/∂Z (eq. 4.24; eq. 4.25 with the constant
// k = ∂σ/∂Z of eq. 4.19 is the special case ∂(σ²)/∂Z = 2σk). The discrete
// operators are the 3×3 Sobel (for ∇) and the 5-point Laplacian (for ∇²).
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs/dfd/sharpness.h"

namespace semvs::dfd {

struct GradientOptions {
  PreFilterOptions prefilter;   // the thesis uses a 3×3 median in §4.2.3
  // Texture-less / saturated refusal ("no focus information"):
  bool refuse_textureless = true;
  double min_contrast_std = 1.0;       // grey levels: below → refused
  // G per pixel must exceed this multiple of what pure white noise of the
  // image's noise level gives (24 σn² for the Sobel pair).
  double min_texture_ratio = 2.0;
  double max_saturated_fraction = 0.5; // pixels at the type's min or max code
  // Noise level used by the texture test (grey levels); < 0: estimated from the
  // ROI (semvs/common/noise_level.h: robust to real texture).
  double noise_level = -1;

  bool IsValid(std::string* why) const;
};

struct GradientFeature {
  double g = 0;                 // G of eq. 4.21 on the ROI (grey levels²)
  double g_per_pixel = 0;
  double dg_dsigma_sq_px2 = 0;  // ∂G/∂(σ²), grey levels² per px² (≤ 0 for a blurred image)
  double noise_level = 0;       // the σn used by the texture test
  double texture_ratio = 0;     // g_per_pixel / (24 σn²)
  int pixel_count = 0;
  cv::Rect roi;

  // ∂G/∂σ at blur σ (eq. 4.26).
  double DgDsigma(double sigma_px) const { return 2.0 * sigma_px * dg_dsigma_sq_px2; }
};

// Reusable scratch buffers (no influence on results; avoids per-frame allocation).
class GradientWorkspace {
 public:
  GradientWorkspace() = default;

 private:
  friend Result<GradientFeature> ComputeGradientFeature(const cv::Mat&, const cv::Rect&,
                                                        const GradientOptions&, GradientWorkspace*);
  cv::Mat f32_, gx_, gy_, lap_;
};

// G and ∂G/∂(σ²) on image(roi) (empty roi: whole image). Refused with a
// message starting "no focus information" for texture-less or saturated ROIs
// (when options.refuse_textureless); InvalidInput on bad images/ROIs.
Result<GradientFeature> ComputeGradientFeature(const cv::Mat& image, const cv::Rect& roi = {},
                                               const GradientOptions& options = {},
                                               GradientWorkspace* workspace = nullptr);

// Blur model of the column: σ(Z)² = σ0² + (slope·(Z − Z_focus))², in pixels,
// with Z along any axis parallel to the beam (µm) in which the caller moves.
// For the SEM of PHYSICS.md, slope = ½ α p with α = R_a/W and p the px/µm.
struct BlurModel {
  double focus_z_um = 0;
  double sigma0_px = 0;          // in-focus probe σ
  double slope_px_per_um = 0;    // > 0

  bool IsValid(std::string* why) const;
  double SigmaPx(double z_um) const;
  double DsigmaSqDz(double z_um) const;  // 2 slope² (Z − Z_focus), px²/µm
  // Builds the model from optics: α = aperture_radius_um / (working_distance_mm·1000).
  static BlurModel FromOptics(double aperture_radius_um, double working_distance_mm,
                              double pixels_per_um, double probe_sigma_um, double focus_z_um);
};

// Analytic L_G (eq. 4.24) = ∂G/∂(σ²) · ∂(σ²)/∂Z.
inline double AnalyticJacobian(const GradientFeature& f, double dsigma_sq_dz_px2_per_um) {
  return f.dg_dsigma_sq_px2 * dsigma_sq_dz_px2_per_um;
}
// Eq. 4.25: L_G = k ∂G/∂σ with k = ∂σ/∂Z (eq. 4.19) at the current blur σ.
inline double AnalyticJacobianFromSigma(const GradientFeature& f, double sigma_px,
                                        double dsigma_dz_px_per_um) {
  return dsigma_dz_px_per_um * f.DgDsigma(sigma_px);
}
// Analytic L_G from the blur model at the (estimated) position z.
inline double AnalyticJacobian(const GradientFeature& f, const BlurModel& model, double z_um) {
  return AnalyticJacobian(f, model.DsigmaSqDz(z_um));
}

// ---- Rational-function models (eq. 4.32–4.42, 7.26–7.30) ----

enum class RationalForm {
  kQuadraticOverQuadratic,  // y = (p0 + p1 z + p2 z²)/(q0 + q1 z + z²)   eq. 4.33 / 7.27
  kInverseQuadratic,        // y = 1/(q0 + q1 z + q2 z²)                   eq. 4.40 / 7.26
};

struct RationalFitOptions {
  RationalForm form = RationalForm::kInverseQuadratic;
  // λ of eq. 4.38–4.39, applied to the coefficients of the normalised problem
  // (z and y are centred/scaled internally so λ is dimensionless).
  double tikhonov_lambda = 1e-6;
  int min_samples = 0;   // 0: number of coefficients + 1

  bool IsValid(std::string* why) const;
};

// A fitted rational model. Internally z' = (z − z_center)/z_scale and
// y' = y/y_scale; coefficients are those of the normalised problem.
struct RationalModel {
  RationalForm form = RationalForm::kInverseQuadratic;
  double z_center_um = 0, z_scale_um = 1, y_scale = 1;
  std::vector<double> coeffs;   // (p2,p1,p0,q1,q0) or (q2,q1,q0) as in eq. 4.35 / 4.41
  double rms_residual = 0;      // of y, in y's units, over the fitted samples
  int num_samples = 0;

  double Evaluate(double z_um) const;
  double Derivative(double z_um) const;   // eq. 4.34 / 4.42 (chain rule through the normalisation)
  // Real z with Evaluate(z) = y (0, 1 or 2 roots), ascending.
  std::vector<double> Solve(double y) const;
  // Flat form for messages: {form, z_center, z_scale, y_scale, coeffs...}.
  std::vector<double> Serialize() const;
  static Result<RationalModel> Deserialize(std::span<const double> flat);
};

// Linear least squares on eq. 4.35 (5 coefficients) or 4.41 (3), with Tikhonov
// regularisation (4.39). InvalidInput on too few samples, sizes that differ,
// non-finite values, or (inverse form) y ≤ 0.
Result<RationalModel> FitRational(std::span<const double> z_um, std::span<const double> y,
                                  const RationalFitOptions& options = {});

// Dynamic approximation (§4.2.4.3): fit the model to the (Z, G) history seen so
// far (the last `max_samples`, 0 = all) and return L_app at z_um (eq. 4.34/4.42).
struct ZGSample {
  double z_um = 0;
  double g = 0;
};
Result<double> RationalJacobian(std::span<const ZGSample> history, double z_um,
                                const RationalFitOptions& options = {}, int max_samples = 0);

}  // namespace semvs::dfd
