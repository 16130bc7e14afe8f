// Shape from focus on simulator sweeps (PHYSICS.md, "a relief sample is
// blurred unevenly"): the stage moves the goal view in z, the map is
// estimated from the frames alone, and only then compared with the
// simulator's true camera depth Z_c (the yardstick, never an input).
#include <cmath>

#include <gtest/gtest.h>

#include "semvs/dfd/depth_map.h"
#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::dfd {
namespace {

// Frames at the goal pose + z for z in [-80, 80] µm, steps of 4 (41 frames).
std::vector<FocusSweepFrame> Sweep(const sim::Scenario& sc) {
  const sim::Microscope scope(sc);
  std::vector<FocusSweepFrame> sweep;
  for (int i = 0; i <= 40; ++i) {
    Pose6 pose = sc.goal_pose;
    pose.z_um += -80.0 + 4.0 * i;
    sweep.push_back({-80.0 + 4.0 * i, scope.Render(pose, sc.column, 500 + i).frame.image});
  }
  return sweep;
}

struct Errors {
  double offset_um = 0, rmse_um = 0;
  long count = 0;
};

// Estimated Z_c = W + z_peak against the truth over the valid pixels (and `region`), mean removed.
Errors Compare(const DepthMap& map, const sim::Scenario& sc, const cv::Mat& region = {}) {
  const cv::Mat truth = sim::Microscope(sc).RenderNoiseFree(sc.goal_pose, sc.column).depth_um;
  const double w_um = sc.column.working_distance_mm * 1000.0;
  double sum = 0, sum_sq = 0;
  Errors e;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      if (!map.mask.at<uint8_t>(y, x) || (!region.empty() && !region.at<uint8_t>(y, x))) continue;
      const double d = w_um + map.peak_z_um.at<float>(y, x) - truth.at<float>(y, x);
      sum += d;
      sum_sq += d * d;
      ++e.count;
    }
  if (e.count == 0) return e;
  e.offset_um = sum / e.count;
  e.rmse_um = std::sqrt(std::max(0.0, sum_sq / e.count - e.offset_um * e.offset_um));
  return e;
}

TEST(DepthMapSim, ReliefWithinOneMicrometre) {
  const sim::Scenario sc = sim::LoadScenario("thesis-sem-1000x");
  auto map = EstimateDepthMap(Sweep(sc), {});
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_GE(map->coverage, 0.9);
  const Errors e = Compare(*map, sc);
  EXPECT_LE(e.rmse_um, 1.0) << "offset " << e.offset_um;
  // The height map is the peak map seen from the best focus, + towards the column.
  const int x = 100, y = 300;
  ASSERT_TRUE(map->mask.at<uint8_t>(y, x));
  EXPECT_FLOAT_EQ(map->height_um.at<float>(y, x),
                  static_cast<float>(map->best_focus_z_um - map->peak_z_um.at<float>(y, x)));
  // A 9.4 µm relief is seen as one: the map is not flat.
  cv::Scalar mean, sd;
  cv::meanStdDev(map->height_um, mean, sd, map->mask);
  EXPECT_GT(sd[0], 1.0);
}

TEST(DepthMapSim, PlanarSampleIsFlatWithinNoise) {
  const sim::Scenario sc = sim::LoadScenario("thesis-sem-1000x-planar");
  auto map = EstimateDepthMap(Sweep(sc), {});
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_GE(map->coverage, 0.9);
  cv::Scalar mean, sd;
  cv::meanStdDev(map->height_um, mean, sd, map->mask);
  EXPECT_LT(std::abs(mean[0]), 1.0);  // the plane is the best focus
  EXPECT_LT(sd[0], 1.0);
}

// A textured sample with a uniform square (no texture) in the middle, on a
// tilted plane: the square's pixels are masked (NaN), not filled in.
TEST(DepthMapSim, TexturelessPatchIsMaskedNotInvented) {
  sim::Scenario sc = sim::LoadScenario("thesis-sem-1000x");
  const int n = 1600;
  const double size_um = 200, patch_um = 40;
  cv::Mat albedo(n, n, CV_32F), height(n, n, CV_32F);
  cv::RNG rng(5);
  rng.fill(albedo, cv::RNG::UNIFORM, 0.2, 0.8);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double x = (c + 0.5) * size_um / n - size_um / 2, y = (r + 0.5) * size_um / n - size_um / 2;
      height.at<float>(r, c) = static_cast<float>(0.05 * x);
      if (std::abs(x) < patch_um / 2 && std::abs(y) < patch_um / 2) albedo.at<float>(r, c) = 0.5f;
    }
  sc.sample = sim::Sample::FromRasters("patch", size_um, size_um, albedo, height, 0.5f);
  auto map = EstimateDepthMap(Sweep(sc), {});
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  // The patch is 40 µm ≈ 179 px wide at 0.223 µm/px; its inner 100 px square
  // lies more than a window (41 px) away from any texture.
  const int w = map->mask.cols, h = map->mask.rows;
  const cv::Rect inner(w / 2 - 50, h / 2 - 50, 100, 100);
  const cv::Mat inner_mask = map->mask(inner);
  EXPECT_EQ(cv::countNonZero(inner_mask), 0);
  for (int y = inner.y; y < inner.y + inner.height; ++y)
    for (int x = inner.x; x < inner.x + inner.width; ++x) {
      ASSERT_TRUE(std::isnan(map->height_um.at<float>(y, x))) << x << "," << y;
      ASSERT_EQ(map->confidence.at<float>(y, x), 0.f);
    }
  // Outside the patch (and its window's reach), the tilted plane is measured.
  cv::Mat outside(h, w, CV_8U, cv::Scalar(255));
  outside(cv::Rect(w / 2 - 120, h / 2 - 120, 240, 240)).setTo(0);
  EXPECT_GT(cv::countNonZero(map->mask & outside), 0.9 * cv::countNonZero(outside));
  const Errors e = Compare(*map, sc, outside);
  EXPECT_LE(e.rmse_um, 1.0) << "offset " << e.offset_um << " over " << e.count;
}

}  // namespace
}  // namespace semvs::dfd
