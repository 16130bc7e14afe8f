#include "semvs/autofocus/device_model.h"

#include <gtest/gtest.h>

namespace semvs::autofocus {
namespace {

TEST(DeviceModel, JeolPolynomialMatchesTable61Range) {
  const auto m = PolynomialFocusModel::Jeol5kV();
  // eq. 6.12 with Table 6.1 (5 kV): F decreases with W, ~973 at 9 mm, ~586 at 50 mm
  // (the fitted polynomial gives 970 and 570: the thesis rounds to its end steps).
  EXPECT_NEAR(m->StepsFromWdMm(9.0), 970.0, 5.0);
  EXPECT_NEAR(m->StepsFromWdMm(50.0), 570.4, 5.0);
  EXPECT_GT(m->StepsFromWdMm(15.0), m->StepsFromWdMm(25.0));
  EXPECT_EQ(m->StepsFromWdMm(60.0), m->StepsFromWdMm(50.0));  // saturates
  EXPECT_EQ(m->StepsFromWdMm(2.0), m->StepsFromWdMm(9.0));
  for (double w : {9.5, 21.0, 33.3, 49.0}) EXPECT_NEAR(m->WdMmFromSteps(m->StepsFromWdMm(w)), w, 1e-6);
}

TEST(DeviceModel, NonMonotonicPolynomialIsRefused) {
  EXPECT_FALSE(PolynomialFocusModel::Create({0, 0, 0, 1, -20, 0}, 1, 30).ok());  // W² − 20W: min at 10
  EXPECT_FALSE(PolynomialFocusModel::Create({0, 0, 0, 0, 1, 0}, 5, 2).ok());
}

TEST(DeviceModel, LinearModelRoundTrips) {
  const LinearFocusModel m(10.0);
  EXPECT_DOUBLE_EQ(m.StepsFromWdMm(10.0), 1000.0);
  EXPECT_DOUBLE_EQ(m.WdMmFromSteps(1005.0), 10.05);
  EXPECT_THROW(LinearFocusModel(0.0), InputError);
}

TEST(DeviceModel, HysteresisLagsOnReversalAndCommandForCompensates) {
  LensHysteresis lens{5.0, 10.0, 0};
  lens = lens.After(10.1);                      // up: effective lags 5 um behind
  EXPECT_NEAR(lens.effective_mm, 10.095, 1e-12);
  EXPECT_EQ(lens.direction, 1);
  lens = lens.After(10.092);                    // small reversal inside the play: no motion
  EXPECT_NEAR(lens.effective_mm, 10.095, 1e-12);
  lens = lens.After(10.05);                     // down
  EXPECT_NEAR(lens.effective_mm, 10.055, 1e-12);
  EXPECT_EQ(lens.direction, -1);
  for (double target : {10.2, 10.0, 10.03}) {
    lens = lens.After(lens.CommandFor(target));
    EXPECT_NEAR(lens.effective_mm, target, 1e-12);
  }
}

}  // namespace
}  // namespace semvs::autofocus
