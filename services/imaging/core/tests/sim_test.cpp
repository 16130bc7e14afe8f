#include <gtest/gtest.h>

#include "semvs/imaging/samples.h"
#include "semvs/imaging/sim.h"

namespace semvs::sim {
namespace {

TEST(Sim, RendersThesisScenario) {
  const Scenario sc = LoadScenario("thesis-sem-1000x");
  const Microscope scope(sc);
  const SimImage img = scope.Render(sc.goal_pose, sc.column, 1);
  ASSERT_EQ(img.frame.image.type(), CV_8UC1);
  EXPECT_EQ(img.frame.image.cols, 512);
}

}  // namespace
}  // namespace semvs::sim
