#pragma once
// Depth from defocus after a training sweep (thesis §7.4.2): σ(Z) by the
// inverse-quadratic rational (eq. 7.26) and G(Z) by the quadratic-over-
// quadratic rational (eq. 7.27–7.30), inverted on one side of focus only.
//
// Ambiguity (§7.4.2): blur is symmetric about the in-focus position Z0, so a
// model is trained and used on one side (Z < Z0 or Z > Z0) only. Training
// samples on the other side are dropped; estimates are restricted to the
// trained range and flagged `clamped` when the observation lies outside it.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "semvs/common/status.h"
#include "semvs/dfd/gradient.h"

namespace semvs::dfd {

enum class DefocusSide { kBelowFocus, kAboveFocus };  // Z < Z0 or Z > Z0
std::string_view ToString(DefocusSide side);

struct TrainingSample {
  double z_um = 0;           // position along the axis the stage moves
  double g = 0;              // G (per pixel recommended; the same unit at run time)
  double sigma_px = 0;       // Fourier σ against the in-focus reference
  bool sigma_valid = false;
};

// Form of the σ(Z) model. The thesis's eq. 7.26 is an empirical fit; the
// Gaussian-beam model of PHYSICS.md gives σ² quadratic in Z, which fits a
// cone-shaped beam exactly and is offered for comparison.
enum class SigmaForm {
  kInverseQuadratic,   // σ = 1/(q0 + q1 Z + q2 Z²)    eq. 7.26
  kQuadraticSigmaSq,   // σ² = c0 + c1 Z + c2 Z²       beam-cone model
};

struct DepthTrainingOptions {
  DefocusSide side = DefocusSide::kBelowFocus;
  SigmaForm sigma_form = SigmaForm::kInverseQuadratic;
  // Samples closer than this to the best focus are left out of the σ fit
  // (σ is noise-biased there, §4.3.3); 0 keeps all.
  double sigma_exclusion_um = 0;
  double tikhonov_lambda = 1e-6;
  int min_samples = 6;

  bool IsValid(std::string* why) const;
};

struct DepthModel {
  double best_focus_z_um = 0;        // argmax G, refined by a parabola through its neighbours
  DefocusSide side = DefocusSide::kBelowFocus;
  double z_min_um = 0, z_max_um = 0; // trained range on `side` (includes the focus)
  SigmaForm sigma_form = SigmaForm::kInverseQuadratic;
  std::optional<RationalModel> sigma_model;  // eq. 7.26 (kInverseQuadratic, when σ samples were valid)
  // kQuadraticSigmaSq: σ² = c0 + c1 z' + c2 z'², z' = (Z − center)/scale.
  std::optional<std::array<double, 5>> sigma_sq_quadratic;  // {center, scale, c0, c1, c2}
  RationalModel g_model;                     // eq. 7.27
  double g_residual_std = 0;         // σ_ε of eq. 7.27 on the training data
  double sigma_residual_std = 0;

  // G predicted at z, with z clamped to the trained range (observation model H
  // of eq. 7.33 for the particle filter).
  double PredictG(double z_um) const;
  // σ predicted at z (clamped to the trained range); NaN without a σ model.
  double PredictSigma(double z_um) const;
  bool has_sigma_model() const { return sigma_model.has_value() || sigma_sq_quadratic.has_value(); }
};

// Fits both models. InvalidInput on bad options or samples; Refused when fewer
// than min_samples lie on the requested side or the fit is degenerate.
Result<DepthModel> TrainDepthModel(const std::vector<TrainingSample>& samples,
                                   const DepthTrainingOptions& options = {});

struct DepthEstimate {
  double z_um = 0;
  double defocus_um = 0;   // z − best focus
  bool clamped = false;    // observation outside the trained range: z is at its edge
};

// Z from σ (eq. 7.26 inverted: 1/σ = q0 + q1 Z + q2 Z²). Refused without a σ model.
Result<DepthEstimate> DepthFromSigma(const DepthModel& model, double sigma_px);
// Z from G (eq. 7.27 inverted: (p2 − G)Z² + (p1 − G q1)Z + (p0 − G q0) = 0).
Result<DepthEstimate> DepthFromGradient(const DepthModel& model, double g);

}  // namespace semvs::dfd
