// Hand-eye fit (H.1) on synthetic moves with known truth, its refusals, and
// the translation registration on synthetic textures with known shifts.
#include <gtest/gtest.h>

#include <random>

#include <opencv2/imgproc.hpp>

#include "semvs/calibration/hand_eye.h"
#include "semvs/calibration/hand_eye_json.h"

namespace semvs::calibration {
namespace {

// The simulator's convention: c_R_F = Default · error, Default = diag(1, -1, -1).
Eigen::Matrix3d TruthRotation(double rx_deg, double ry_deg, double rz_deg) {
  Pose6 e;
  e.rx_rad = rx_deg * kDegToRad;
  e.ry_rad = ry_deg * kDegToRad;
  e.rz_rad = rz_deg * kDegToRad;
  return Eigen::Vector3d(1, -1, -1).asDiagonal() * e.ToIsometry().linear();
}

std::vector<HandEyeMove> Synthetic(const Eigen::Matrix3d& r, const Eigen::Vector2d& p, double noise_px,
                                   const std::vector<Eigen::Vector3d>& set, uint32_t seed = 3) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise_px);
  std::vector<HandEyeMove> out;
  for (size_t i = 0; i < set.size(); ++i) {
    const Eigen::Vector3d c = r * set[i];
    out.push_back({set[i], Eigen::Vector2d(p.x() * c.x() + n(rng), p.y() * c.y() + n(rng)), "m" + std::to_string(i)});
  }
  return out;
}

TEST(HandEye, RecoversKnownRotationAndScaleWithinItsUncertainty) {
  const Eigen::Matrix3d r = TruthRotation(0.6, -0.4, 2.5);
  const Eigen::Vector2d p(4.62, 4.60);
  auto res = EstimateHandEye(Synthetic(r, p, 0.03, HandEyeMoveSet(17, 17)));
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_LT(RotationAngleDeg(res->camera_R_stage, r), 0.05);
  EXPECT_NEAR(res->px_per_um.x(), p.x(), 2e-3);
  EXPECT_NEAR(res->px_per_um.y(), p.y(), 2e-3);
  EXPECT_EQ(res->moves_used, 10);
  EXPECT_TRUE(res->rejected.empty());
  EXPECT_NEAR(res->rms_px, 0.03 * std::sqrt(2.0), 0.03);
  // The error per axis is within 4 sigma of the reported uncertainty.
  const Pose6 d = RotationErrorVsNominal(r, res->camera_R_stage);
  const Eigen::Vector3d sigma = res->RotationSigmaDeg();
  EXPECT_GT(sigma.minCoeff(), 0);
  EXPECT_LT(std::abs(d.rx_rad * kRadToDeg), 4 * sigma.x());
  EXPECT_LT(std::abs(d.ry_rad * kRadToDeg), 4 * sigma.y());
  EXPECT_LT(std::abs(d.rz_rad * kRadToDeg), 4 * sigma.z());
  // The error against the nominal reads back the simulator's error angles.
  const Pose6 e = RotationErrorVsNominal(Eigen::Vector3d(1, -1, -1).asDiagonal(), res->camera_R_stage);
  EXPECT_NEAR(e.rz_rad * kRadToDeg, 2.5, 0.05);
  EXPECT_NEAR(e.rx_rad * kRadToDeg, 0.6, 0.05);
  EXPECT_NEAR(e.ry_rad * kRadToDeg, -0.4, 0.05);
}

TEST(HandEye, NoiseFreeIsExact) {
  const Eigen::Matrix3d r = TruthRotation(-0.8, 0.8, -5);
  auto res = EstimateHandEye(Synthetic(r, {4.35, 4.35}, 0, HandEyeMoveSet(10, 25)));
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  EXPECT_LT(RotationAngleDeg(res->camera_R_stage, r), 1e-7);
  EXPECT_NEAR(res->px_per_um.x(), 4.35, 1e-9);
  EXPECT_LT(res->rms_px, 1e-9);
}

TEST(HandEye, AMisregisteredMoveIsDropped) {
  const Eigen::Matrix3d r = TruthRotation(0, 0, 3);
  auto moves = Synthetic(r, {4.5, 4.5}, 0.02, HandEyeMoveSet(17, 17));
  moves[2].image_shift_px += Eigen::Vector2d(22, -9);  // a wrong correlation peak
  auto res = EstimateHandEye(moves);
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  ASSERT_EQ(res->rejected.size(), 1u);
  EXPECT_NE(res->rejected[0].find("m2"), std::string::npos) << res->rejected[0];
  EXPECT_EQ(res->moves_used, 9);
  EXPECT_LT(RotationAngleDeg(res->camera_R_stage, r), 0.05);
}

TEST(HandEye, TooFewMovesRefused) {
  auto moves = Synthetic(TruthRotation(0, 0, 2), {4.5, 4.5}, 0.02, HandEyeMoveSet(17, 17));
  moves.resize(4);
  auto res = EstimateHandEye(moves);
  ASSERT_FALSE(res.ok());
  EXPECT_EQ(res.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(res.status().message().find("at least 6"), std::string::npos) << res.status().message();
}

TEST(HandEye, MovesWithoutZRefusedAsDegenerate) {
  std::vector<Eigen::Vector3d> planar;
  for (const auto& m : HandEyeMoveSet(17, 17))
    if (m.z() == 0) planar.push_back(m);
  auto res = EstimateHandEye(Synthetic(TruthRotation(0, 0, 2), {4.5, 4.5}, 0.02, planar));
  ASSERT_FALSE(res.ok());
  EXPECT_EQ(res.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(res.status().message().find("degenerate"), std::string::npos) << res.status().message();
  // Collinear moves (all along x) too.
  std::vector<Eigen::Vector3d> line;
  for (int i = 1; i <= 8; ++i) line.emplace_back(i * (i % 2 ? 1.0 : -1.0), 0, 0);
  res = EstimateHandEye(Synthetic(TruthRotation(0, 0, 2), {4.5, 4.5}, 0.02, line));
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.status().message().find("degenerate"), std::string::npos) << res.status().message();
}

TEST(HandEye, NonFiniteOrZeroMovesRefused) {
  auto moves = Synthetic(TruthRotation(0, 0, 2), {4.5, 4.5}, 0.02, HandEyeMoveSet(17, 17));
  auto bad = moves;
  bad[0].image_shift_px.x() = std::nan("");
  auto res = EstimateHandEye(bad);
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.status().message().find("not finite"), std::string::npos) << res.status().message();
  bad = moves;
  bad[3].stage_move_um.setZero();
  res = EstimateHandEye(bad);
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.status().message().find("no direction"), std::string::npos) << res.status().message();
  HandEyeOptions o;
  o.min_moves = 2;
  EXPECT_EQ(EstimateHandEye(moves, o).status().code(), StatusCode::kInvalidInput);
}

cv::Mat Texture(int size, uint32_t seed) {
  cv::Mat n(size, size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(n, n, cv::Size(0, 0), 2.0);
  cv::normalize(n, n, 20, 235, cv::NORM_MINMAX);
  return n;
}

// content moved by (dx, dy): out(x + d) = in(x).
cv::Mat Shifted(const cv::Mat& in, double dx, double dy) {
  cv::Mat out;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(in, out, m, in.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  return out;
}

TEST(Registration, RecoversSubPixelShiftWithItsSign) {
  const cv::Mat big = Texture(400, 5);
  const cv::Mat ref = big(cv::Rect(50, 50, 256, 256)).clone();
  for (const auto& d : {Eigen::Vector2d(37.3, -12.6), Eigen::Vector2d(-61.8, 44.25), Eigen::Vector2d(0.4, 0.1)}) {
    const cv::Mat mov = Shifted(big, d.x(), d.y())(cv::Rect(50, 50, 256, 256)).clone();
    cv::Mat noisy = mov.clone();
    cv::RNG rng(9);
    cv::Mat n(mov.size(), CV_32F);
    rng.fill(n, cv::RNG::NORMAL, 0, 3.0);
    noisy += n;
    auto r = RegisterTranslation(ref, noisy);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_NEAR(r->shift_px.x(), d.x(), 0.08);  // ECC's bilinear interpolation: a few 0.01 px
    EXPECT_NEAR(r->shift_px.y(), d.y(), 0.08);
    EXPECT_GT(r->correlation, 0.9);
  }
}

TEST(Registration, FlatOrMismatchedFramesRefused) {
  const cv::Mat flat(128, 128, CV_8UC1, cv::Scalar(120));
  const cv::Mat tex = Texture(128, 2);
  auto r = RegisterTranslation(flat, flat);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no texture"), std::string::npos) << r.status().message();
  r = RegisterTranslation(tex, Texture(64, 2));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  // Two unrelated textures: refused (correlation too low or no convergence).
  r = RegisterTranslation(tex, Texture(128, 77));
  ASSERT_FALSE(r.ok()) << "unrelated frames registered with rho " << r->correlation;
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
}

TEST(HandEyeJson, RoundTripsAndRefusesBadFiles) {
  const Eigen::Matrix3d r = TruthRotation(0.6, -0.4, 2.5);
  auto res = EstimateHandEye(Synthetic(r, {4.62, 4.6}, 0.03, HandEyeMoveSet(17, 17)));
  ASSERT_TRUE(res.ok());
  const nlohmann::json j = HandEyeToJson(*res, Eigen::Vector3d(1, -1, -1).asDiagonal());
  EXPECT_NEAR(j["error_vs_nominal"]["rz_deg"].get<double>(), 2.5, 0.05);
  auto back = HandEyeFromJson(j);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_LT(RotationAngleDeg(back->camera_R_stage, res->camera_R_stage), 1e-9);
  EXPECT_DOUBLE_EQ(back->px_per_um.x(), res->px_per_um.x());
  EXPECT_DOUBLE_EQ(back->covariance(4, 4), res->covariance(4, 4));
  nlohmann::json bad = j;
  bad["camera_R_stage"][0][0] = 2.0;  // not a rotation
  EXPECT_FALSE(HandEyeFromJson(bad).ok());
  bad = j;
  bad["moves_used"] = 4e30;  // a float where an integer belongs
  EXPECT_FALSE(HandEyeFromJson(bad).ok());
  bad = j;
  bad.erase("px_per_um");
  EXPECT_FALSE(HandEyeFromJson(bad).ok());
}

}  // namespace
}  // namespace semvs::calibration
