// The calibration rig must give chessboards OpenCV detects from 300x to
// 10000x (thesis §2.5: 300x-10kx), with corners where the geometry says.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {
namespace {

TEST(SimRig, ChessboardsAreDetectableFrom300xTo10000x) {
  const Scenario sc = LoadScenario("calibration-rig");
  const Microscope scope(sc);
  for (double m : {300.0, 1000.0, 3000.0, 10000.0}) {
    ColumnState col = sc.column;
    col.magnification = m;
    const double p = scope.PixelsPerUm(col);
    const double fov_um = col.width / p;
    // The largest field whose board and margin fit in 95 % of the view.
    const RigField* field = nullptr;
    for (const RigField& f : sc.sample->rig_fields())
      if ((f.squares_x + 2) * f.square_um <= 0.97 * fov_um && (!field || f.square_um > field->square_um)) field = &f;
    ASSERT_NE(field, nullptr) << "M=" << m;
    // A calibration-like pose (thesis: 0-40 deg about z), the field centre c
    // brought onto the optical axis: stage_T_plate c = R c + t = 0.
    Pose6 pose;
    pose.rz_rad = 10 * kDegToRad;
    const Eigen::Vector3d c(field->centre_x_um, field->centre_y_um, 0);
    const Eigen::Vector3d t = -(pose.ToIsometry().linear() * c);
    pose.x_um = t.x();
    pose.y_um = t.y();
    const cv::Mat img = scope.Render(pose, col, 11).frame.image;
    std::vector<cv::Point2f> corners;
    const cv::Size pattern(field->squares_x - 1, field->squares_y - 1);
    ASSERT_TRUE(cv::findChessboardCorners(img, pattern, corners)) << "M=" << m << " field " << field->square_um << " um";
    ASSERT_EQ(corners.size(), static_cast<size_t>(pattern.area()));
    // Neighbouring corners one square apart: a * p pixels.
    const double d = cv::norm(corners[1] - corners[0]);
    EXPECT_NEAR(d, field->square_um * p, 0.02 * field->square_um * p) << "M=" << m;
  }
}

}  // namespace
}  // namespace semvs::sim
