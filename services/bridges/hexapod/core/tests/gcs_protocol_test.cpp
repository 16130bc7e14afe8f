// The pure GCS protocol functions (no sockets).
#include <gtest/gtest.h>

#include <cmath>

#include "semvs/bridges/gcs_protocol.h"
#include "semvs/common/pose.h"

namespace semvs::bridges {
namespace {

TEST(GcsProtocol, FormatsAxisCommands) {
  EXPECT_EQ(AxisCommand("MOV", {"X", "U"}, {1.5, -0.25}), "MOV X 1.5000000 U -0.2500000");
  EXPECT_EQ(AxisList("POS?", {"X", "Y"}), "POS? X Y");
  EXPECT_EQ(AxisList("HLT", {}), "HLT");
  EXPECT_EQ(AxisFlags("SVO", {"X", "Y"}, 1), "SVO X 1 Y 1");
}

TEST(GcsProtocol, ReplyIsCompleteOnlyAtALineFeedWithoutSpace) {
  EXPECT_FALSE(ReplyComplete(""));
  EXPECT_FALSE(ReplyComplete("X=1 \n"));  // more lines follow
  EXPECT_FALSE(ReplyComplete("X=1 \nY=2"));
  EXPECT_TRUE(ReplyComplete("X=1 \nY=2\n"));
  EXPECT_TRUE(ReplyComplete("0\n"));
  EXPECT_TRUE(ReplyComplete("\n"));
}

TEST(GcsProtocol, ParsesMultiLineAxisValues) {
  auto v = ParseAxisValues("X=1.5 \nY=-2.25 \nW=0\n");
  ASSERT_TRUE(v.ok());
  EXPECT_DOUBLE_EQ(v->at("X"), 1.5);
  EXPECT_DOUBLE_EQ(v->at("Y"), -2.25);
  EXPECT_DOUBLE_EQ(v->at("W"), 0);
  auto ordered = ValuesOf("Y=2 \nX=1\n", {"X", "Y"});
  ASSERT_TRUE(ordered.ok());
  EXPECT_EQ(*ordered, (std::vector<double>{1, 2}));
}

TEST(GcsProtocol, RefusesMalformedReplies) {
  EXPECT_FALSE(ParseAxisValues("X1.5\n").ok());
  EXPECT_FALSE(ParseAxisValues("X=abc\n").ok());
  EXPECT_FALSE(ParseAxisValues("X=nan\n").ok());
  EXPECT_FALSE(ParseAxisValues("=1\n").ok());
  EXPECT_FALSE(ValuesOf("X=1\n", {"X", "Y"}).ok());  // an axis missing
}

TEST(GcsProtocol, ParsesMotionMaskAndIntegers) {
  EXPECT_EQ(*ParseHexMask("0\n"), 0u);
  EXPECT_EQ(*ParseHexMask("3F\n"), 63u);
  EXPECT_EQ(*ParseHexMask("0x21\n"), 33u);
  EXPECT_FALSE(ParseHexMask("G\n").ok());
  EXPECT_FALSE(ParseHexMask("\n").ok());
  EXPECT_EQ(*ParseInt("10\n"), 10);
  EXPECT_EQ(*ParseInt(" -7 \n"), -7);
  EXPECT_FALSE(ParseInt("1.5\n").ok());
  EXPECT_FALSE(ParseInt("\n").ok());
}

TEST(GcsProtocol, ErrorTextsCarryTheCode) {
  EXPECT_EQ(DescribeGcsError(7), "controller error 7 (position out of limits)");
  EXPECT_NE(DescribeGcsError(504).find("following error"), std::string::npos);
  EXPECT_EQ(GcsErrorText(12345), "controller error");
}

TEST(GcsProtocol, ConvertsUnitsBothWays) {
  stage::Coords q;
  q << 1500, -250, 3, 0.01, -0.02, 0.2;
  const std::vector<double> c = ToControllerUnits(q);
  EXPECT_DOUBLE_EQ(c[0], 1.5);
  EXPECT_DOUBLE_EQ(c[1], -0.25);
  EXPECT_NEAR(c[3], 0.01 * kRadToDeg, 1e-12);
  const stage::Coords back = FromControllerUnits(c);
  EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace semvs::bridges
