#include "semvs/autofocus/device_model.h"

#include <cmath>
#include <sstream>

#include "semvs/common/check.h"

namespace semvs::autofocus {

LinearFocusModel::LinearFocusModel(double step_um) : step_um_(step_um) {
  SEMVS_THROW_UNLESS(step_um > 0 && std::isfinite(step_um),
                     "focus step must be a positive length, got " << step_um << " um");
}

std::string LinearFocusModel::Name() const {
  std::ostringstream os;
  os << "linear-" << step_um_ << "um";
  return os.str();
}

PolynomialFocusModel::PolynomialFocusModel(const std::array<double, 6>& p, double wd_min_mm,
                                           double wd_max_mm)
    : p_(p), wd_min_mm_(wd_min_mm), wd_max_mm_(wd_max_mm) {}

Result<std::shared_ptr<const PolynomialFocusModel>> PolynomialFocusModel::Create(
    const std::array<double, 6>& p, double wd_min_mm, double wd_max_mm) {
  if (!(wd_min_mm > 0 && wd_max_mm > wd_min_mm))
    return InvalidInput("polynomial focus model needs 0 < wd_min < wd_max");
  std::shared_ptr<const PolynomialFocusModel> model(
      new PolynomialFocusModel(p, wd_min_mm, wd_max_mm));
  // Monotonic on the range (sampled finely), else the inverse is ambiguous.
  const int n = 400;
  double prev = model->Eval(wd_min_mm);
  int sign = 0;
  for (int i = 1; i <= n; ++i) {
    const double f = model->Eval(wd_min_mm + (wd_max_mm - wd_min_mm) * i / n);
    const int s = f > prev ? 1 : (f < prev ? -1 : 0);
    if (s == 0 || (sign != 0 && s != sign))
      return InvalidInput("polynomial focus model is not monotonic on the working-distance range");
    sign = s;
    prev = f;
  }
  return model;
}

std::shared_ptr<const PolynomialFocusModel> PolynomialFocusModel::Jeol5kV() {
  return Create({-5.0964e-06, 0.00080911, -0.052185, 1.8515, -45.185, 1259.7}, 9.0, 50.0).value();
}
std::shared_ptr<const PolynomialFocusModel> PolynomialFocusModel::Jeol10kV() {
  return Create({-2.0953e-05, 0.0022916, -0.10777, 3.0379, -65.817, 1783.4}, 9.0, 50.0).value();
}

double PolynomialFocusModel::Eval(double w) const {
  double f = 0;
  for (double c : p_) f = f * w + c;  // Horner: p1 W^5 + ... + p6
  return f;
}

double PolynomialFocusModel::StepsFromWdMm(double wd_mm) const {
  // eq. 6.12: saturates at the ends of the range.
  if (wd_mm >= wd_max_mm_) return Eval(wd_max_mm_);
  if (wd_mm <= wd_min_mm_) return Eval(wd_min_mm_);
  return Eval(wd_mm);
}

double PolynomialFocusModel::WdMmFromSteps(double steps) const {
  double lo = wd_min_mm_, hi = wd_max_mm_;
  const double f_lo = Eval(lo), f_hi = Eval(hi);
  const bool increasing = f_hi > f_lo;
  if (increasing ? steps <= f_lo : steps >= f_lo) return lo;
  if (increasing ? steps >= f_hi : steps <= f_hi) return hi;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    if ((Eval(mid) < steps) == increasing) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

LensHysteresis LensHysteresis::After(double command_mm) const {
  LensHysteresis next = *this;
  const double h_mm = half_width_um * 1e-3;
  if (command_mm > effective_mm + h_mm) {
    next.effective_mm = command_mm - h_mm;
    next.direction = 1;
  } else if (command_mm < effective_mm - h_mm) {
    next.effective_mm = command_mm + h_mm;
    next.direction = -1;
  }
  return next;
}

double LensHysteresis::CommandFor(double target_mm) const {
  const double h_mm = half_width_um * 1e-3;
  if (target_mm > effective_mm) return target_mm + h_mm;
  if (target_mm < effective_mm) return target_mm - h_mm;
  return target_mm;
}

}  // namespace semvs::autofocus
