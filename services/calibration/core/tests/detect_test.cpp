// Corner detection on rendered chessboards (anti-aliased, known geometry).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "semvs/calibration/detect.h"

namespace semvs::calibration {
namespace {

// A chessboard of (cols+1) x (rows+1) squares of `square_px`, rotated by
// `angle_rad` about its centre placed at the image centre, white around it;
// 4x4 supersampled. Inner corner (c, r) lands at Corner(c, r).
struct Board {
  int cols, rows;
  double square_px, angle_rad;
  int size;
  Eigen::Vector2d Corner(int c, int r) const {
    const Eigen::Vector2d b((c + 1 - (cols + 1) / 2.0) * square_px, (r + 1 - (rows + 1) / 2.0) * square_px);
    const Eigen::Rotation2Dd R(angle_rad);
    return Eigen::Vector2d((size - 1) / 2.0, (size - 1) / 2.0) + R * b;
  }
  cv::Mat Render(double noise = 0, uint64_t seed = 1) const {
    cv::Mat img(size, size, CV_8UC1);
    const Eigen::Rotation2Dd Rinv(-angle_rad);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0, 1);
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        double acc = 0;
        for (int sy = 0; sy < 4; ++sy)
          for (int sx = 0; sx < 4; ++sx) {
            const Eigen::Vector2d p(x + (sx + 0.5) / 4 - 0.5 - (size - 1) / 2.0,
                                    y + (sy + 0.5) / 4 - 0.5 - (size - 1) / 2.0);
            const Eigen::Vector2d b = Rinv * p / square_px + Eigen::Vector2d((cols + 1) / 2.0, (rows + 1) / 2.0);
            const bool inside = b.x() >= 0 && b.y() >= 0 && b.x() < cols + 1 && b.y() < rows + 1;
            const bool black = inside && ((int(std::floor(b.x())) + int(std::floor(b.y()))) % 2 == 0);
            acc += black ? 30 : 220;
          }
        img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(acc / 16 + noise * n(rng));
      }
    return img;
  }
};

TEST(DetectTest, FindsCornersToSubPixel) {
  const Board board{9, 7, 22.0, 0.35, 320};
  auto r = DetectChessboard(board.Render(2.0), {PatternSpec{9, 7, 10.0}}, DetectOptions{}, 0, "rendered");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->image_px.size(), 63u);
  EXPECT_NEAR(r->quality.square_px, 22.0, 0.5);
  EXPECT_LT(r->quality.homography_rms_px, 0.2);
  // Match each detection to the nearest true corner (the detector picks its
  // own ordering); the error must be sub-pixel.
  double worst = 0;
  for (const auto& p : r->image_px) {
    double best = 1e9;
    for (int rr = 0; rr < 7; ++rr)
      for (int c = 0; c < 9; ++c) best = std::min(best, (board.Corner(c, rr) - p).norm());
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.25);
  // Object points follow the grid: neighbours are one square apart.
  EXPECT_NEAR((r->object_um[1] - r->object_um[0]).norm(), 10.0, 1e-12);
}

TEST(DetectTest, BlankImageIsNotFound) {
  cv::Mat blank(256, 256, CV_8UC1, cv::Scalar(128));
  auto r = DetectChessboard(blank, {PatternSpec{9, 7, 10.0}}, DetectOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
}

TEST(DetectTest, EmptyImageRefused) {
  EXPECT_FALSE(DetectChessboard(cv::Mat(), {PatternSpec{9, 7, 10.0}}, DetectOptions{}).ok());
}

TEST(DetectTest, MultiScaleNeedsNominalScaleAndPicksTheVisibleOne) {
  const Board board{9, 7, 22.0, 0.2, 320};
  const cv::Mat img = board.Render(1.0);
  const auto rig = MultiScaleRig(9, 7);
  EXPECT_FALSE(DetectChessboard(img, rig, DetectOptions{}).ok());  // ambiguous without a scale
  // 22 px squares at a nominal 4.0 px/µm: the 5 µm level (20 px) is closest.
  auto r = DetectChessboard(img, rig, DetectOptions{}, 4.0);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_DOUBLE_EQ(r->pattern.square_um, 5.0);
}

TEST(DetectTest, TooSmallSquaresRefused) {
  const Board board{9, 7, 12.0, 0.3, 200};
  DetectOptions opt;
  opt.min_square_px = 20;
  auto r = DetectChessboard(board.Render(), {PatternSpec{9, 7, 10.0}}, opt);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kRefused);
}

TEST(DetectTest, LowContrastRefused) {
  const Board board{9, 7, 22.0, 0.3, 320};
  cv::Mat faint;
  board.Render().convertTo(faint, CV_8U, 0.05, 120);  // 30..220 -> ~121..131
  DetectOptions opt;
  opt.min_contrast = 30;
  auto r = DetectChessboard(faint, {PatternSpec{9, 7, 10.0}}, opt);
  EXPECT_FALSE(r.ok());
}

TEST(DetectTest, PatternSpecParsing) {
  auto p = PatternSpec::Parse("chessboard:9x7:2.5");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->cols, 9);
  EXPECT_EQ(p->rows, 7);
  EXPECT_DOUBLE_EQ(p->square_um, 2.5);
  EXPECT_EQ(p->ToString(), "chessboard:9x7:2.5");
  EXPECT_FALSE(PatternSpec::Parse("chessboard:9x7").ok());
  EXPECT_FALSE(PatternSpec::Parse("circles:9x7:2").ok());
  EXPECT_FALSE(PatternSpec::Parse("chessboard:1x7:2").ok());
  EXPECT_FALSE(PatternSpec::Parse("chessboard:9x7:-2").ok());
  EXPECT_FALSE(PatternSpec::Parse("chessboard:9x7:2junk").ok());
}

}  // namespace
}  // namespace semvs::calibration
