#pragma once
// Device mapping and lens behaviour of the column, for the autofocus core and
// for bridges to real microscopes.
//
//  - FocusStepModel: the working distance W (mm) <-> the column's focus steps F.
//    A real column exposes its objective-lens current as integer steps; thesis
//    eq. 6.12 (Table 6.1, a Jeol JSM 820 through DISS5) is one such model, a
//    5th-order polynomial F(W). The three-fold search of §6.4.3 steps in these
//    units (50, 5, 1).
//  - LensHysteresis: the focal plane lags the command when the lens current
//    reverses (magnetic hysteresis of the objective lens). Modelled as a play
//    (backlash) operator of half-width h: the effective focus W_e follows the
//    command c only once |c − W_e| exceeds h, then W_e = c ∓ h.
#include <array>
#include <memory>
#include <string>

#include "semvs/common/status.h"

namespace semvs::autofocus {

class FocusStepModel {
 public:
  virtual ~FocusStepModel() = default;
  virtual double StepsFromWdMm(double wd_mm) const = 0;
  virtual double WdMmFromSteps(double steps) const = 0;
  virtual std::string Name() const = 0;
};

// F = W / step: the simulator's and a generic bridge's mapping.
class LinearFocusModel final : public FocusStepModel {
 public:
  explicit LinearFocusModel(double step_um);  // throws InputError unless step_um > 0
  double StepsFromWdMm(double wd_mm) const override { return wd_mm * 1000.0 / step_um_; }
  double WdMmFromSteps(double steps) const override { return steps * step_um_ / 1000.0; }
  std::string Name() const override;
  double step_um() const { return step_um_; }

 private:
  double step_um_;
};

// Thesis eq. 6.12: F = Σ_{j=1..6} p_j W^{6−j} for W_min < W < W_max, F(W_max)
// above, F(W_min) below (the Jeol's F = 586 at 50 mm and 973 at 9 mm). The
// inverse is found by bisection; the polynomial must be monotonic on the range
// (checked by Create).
class PolynomialFocusModel final : public FocusStepModel {
 public:
  static Result<std::shared_ptr<const PolynomialFocusModel>> Create(
      const std::array<double, 6>& p, double wd_min_mm, double wd_max_mm);
  // Table 6.1 coefficients at 5 kV and 10 kV, W in [9, 50] mm.
  static std::shared_ptr<const PolynomialFocusModel> Jeol5kV();
  static std::shared_ptr<const PolynomialFocusModel> Jeol10kV();

  double StepsFromWdMm(double wd_mm) const override;
  double WdMmFromSteps(double steps) const override;
  std::string Name() const override { return "polynomial-6.12"; }

 private:
  PolynomialFocusModel(const std::array<double, 6>& p, double wd_min_mm, double wd_max_mm);
  double Eval(double wd_mm) const;
  std::array<double, 6> p_;
  double wd_min_mm_, wd_max_mm_;
};

// Play operator state: the effective focus for a history of commands.
struct LensHysteresis {
  double half_width_um = 0;  // h
  double effective_mm = 0;   // W_e
  int direction = 0;         // +1 last effective motion increased W, −1 decreased, 0 none yet

  // The effective focus after commanding `command_mm`.
  LensHysteresis After(double command_mm) const;
  // The command that brings the effective focus to `target_mm` (one move).
  double CommandFor(double target_mm) const;
};

}  // namespace semvs::autofocus
