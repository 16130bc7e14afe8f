#include "semvs/tracker/warp.h"

#include <gtest/gtest.h>

#include <random>

namespace semvs::tracker {
namespace {

WarpParams SampleParams(WarpKind kind, std::mt19937* rng) {
  std::uniform_real_distribution<double> small(-0.1, 0.1), trans(-20, 20);
  WarpParams u(NumParams(kind));
  switch (kind) {
    case WarpKind::kTranslation: u << trans(*rng), trans(*rng); break;
    case WarpKind::kRigid: u << 3 * small(*rng), trans(*rng), trans(*rng); break;
    case WarpKind::kSimilarity: u << 1 + small(*rng), 3 * small(*rng), trans(*rng), trans(*rng); break;
    case WarpKind::kAffine:
      u << small(*rng), small(*rng), small(*rng), small(*rng), trans(*rng), trans(*rng);
      break;
    case WarpKind::kHomography:
      u << small(*rng), small(*rng), small(*rng), small(*rng), trans(*rng), trans(*rng),
          1e-3 * small(*rng), 1e-3 * small(*rng);
      break;
  }
  return u;
}

class WarpKindTest : public ::testing::TestWithParam<WarpKind> {};

// dw/du of every warp against central finite differences at a non-identity u.
TEST_P(WarpKindTest, JacobianMatchesFiniteDifferences) {
  const WarpKind kind = GetParam();
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const Warp w(kind, SampleParams(kind, &rng));
    for (const Eigen::Vector2d& x : {Eigen::Vector2d(13.5, -40.25), Eigen::Vector2d(-60, 25),
                                    Eigen::Vector2d(0, 0)}) {
      const WarpJacobian J = w.Jacobian(x);
      for (int j = 0; j < NumParams(kind); ++j) {
        const double h = 1e-6;
        WarpParams up = w.params(), um = w.params();
        up(j) += h;
        um(j) -= h;
        const Eigen::Vector2d fd = (Warp(kind, up).Apply(x) - Warp(kind, um).Apply(x)) / (2 * h);
        EXPECT_NEAR(J(0, j), fd.x(), 1e-6 * (1 + std::abs(fd.x()))) << ToString(kind) << " u" << j;
        EXPECT_NEAR(J(1, j), fd.y(), 1e-6 * (1 + std::abs(fd.y()))) << ToString(kind) << " u" << j;
      }
    }
  }
}

TEST_P(WarpKindTest, MatrixRoundTripComposeInverse) {
  const WarpKind kind = GetParam();
  std::mt19937 rng(11);
  const Warp a(kind, SampleParams(kind, &rng)), b(kind, SampleParams(kind, &rng));
  EXPECT_TRUE((Warp::FromMatrix(kind, a.Matrix()).params() - a.params()).norm() < 1e-12);
  const Eigen::Vector2d x(7, -3);
  EXPECT_TRUE((a.Compose(b).Apply(x) - a.Apply(b.Apply(x))).norm() < 1e-9);
  EXPECT_TRUE((a.Compose(a.Inverse()).Apply(x) - x).norm() < 1e-9);
  // A pyramid level sees the same warp with coordinates scaled by 1/2.
  EXPECT_TRUE((a.Rescaled(0.5).Apply(0.5 * x) - 0.5 * a.Apply(x)).norm() < 1e-9);
  EXPECT_TRUE(Warp(kind).Matrix().isIdentity(0));
}

INSTANTIATE_TEST_SUITE_P(AllWarps, WarpKindTest,
                         ::testing::Values(WarpKind::kTranslation, WarpKind::kRigid,
                                           WarpKind::kSimilarity, WarpKind::kAffine,
                                           WarpKind::kHomography),
                         [](const auto& info) { return std::string(ToString(info.param)); });

// Eq. 7.8 is the s = 1 case of the re-derived similarity Jacobian.
TEST(WarpTest, SimilarityJacobianAtUnitScaleIsEq78) {
  const double th = 0.3;
  const Warp sim(WarpKind::kSimilarity, (WarpParams(4) << 1.0, th, 5, 6).finished());
  const Warp rig(WarpKind::kRigid, (WarpParams(3) << th, 5, 6).finished());
  const Eigen::Vector2d x(10, -4);
  EXPECT_TRUE((sim.Jacobian(x).rightCols(3) - rig.Jacobian(x)).norm() < 1e-12);
  // With scale the theta column scales with s (the slip of eq. 7.8).
  const Warp sim2(WarpKind::kSimilarity, (WarpParams(4) << 2.0, th, 5, 6).finished());
  EXPECT_TRUE((sim2.Jacobian(x).col(1) - 2.0 * rig.Jacobian(x).col(0)).norm() < 1e-12);
}

TEST(WarpTest, ParseRejectsUnknownNames) {
  EXPECT_FALSE(ParseWarpKind("perspective").ok());
  EXPECT_EQ(ParseWarpKind("srt").value(), WarpKind::kRigid);
  EXPECT_EQ(ParseWarpKind("srt-scale").value(), WarpKind::kSimilarity);
  EXPECT_THROW(Warp(WarpKind::kAffine, WarpParams::Zero(3)), InputError);
}

}  // namespace
}  // namespace semvs::tracker
