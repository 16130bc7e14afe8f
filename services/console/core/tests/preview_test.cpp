#include "semvs/console/preview.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "semvs/console/options.h"

namespace semvs::console {
namespace {

TEST(Preview, DownsamplesAndEncodesJpegAndPng) {
  cv::Mat img(1024, 1024, CV_8UC1);
  cv::randu(img, 0, 255);
  PreviewOptions o;
  o.max_width_px = 256;
  auto jpeg = EncodePreview(img, o);
  ASSERT_TRUE(jpeg.ok());
  cv::Mat back = cv::imdecode(*jpeg, cv::IMREAD_UNCHANGED);
  EXPECT_EQ(back.cols, 256);
  EXPECT_EQ(back.rows, 256);
  o.format = "png";
  auto png = EncodePreview(img, o);
  ASSERT_TRUE(png.ok());
  EXPECT_EQ((*png)[1], 'P');
}

TEST(Preview, RefusesEmptyAndColourImages) {
  EXPECT_FALSE(EncodePreview(cv::Mat(), PreviewOptions()).ok());
  EXPECT_FALSE(EncodePreview(cv::Mat(4, 4, CV_8UC3), PreviewOptions()).ok());
}

TEST(Preview, AbsoluteErrorIsZeroForEqualImagesAndRefusesSizeMismatch) {
  cv::Mat a(8, 8, CV_8UC1, cv::Scalar(10)), b(8, 8, CV_8UC1, cv::Scalar(30));
  auto d = AbsoluteError(a, b);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->at<uint8_t>(3, 3), 20);
  EXPECT_EQ(cv::countNonZero(*AbsoluteError(a, a)), 0);
  EXPECT_FALSE(AbsoluteError(a, cv::Mat(4, 8, CV_8UC1)).ok());
}

TEST(Preview, Base64MatchesRfc4648) {
  auto b = [](const std::string& s) { return Base64(reinterpret_cast<const uint8_t*>(s.data()), s.size()); };
  EXPECT_EQ(b(""), "");
  EXPECT_EQ(b("f"), "Zg==");
  EXPECT_EQ(b("fo"), "Zm8=");
  EXPECT_EQ(b("foo"), "Zm9v");
  EXPECT_EQ(b("foobar"), "Zm9vYmFy");
}

TEST(ConsoleOptions, DefaultsAreValidAndLoopback) {
  ConsoleOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  EXPECT_TRUE(IsLoopback(o.bind));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
  o.bind = "localhost";  // a name, not an address: refused
  EXPECT_FALSE(o.IsValid(&why));
  o = ConsoleOptions();
  o.token = "short";
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(ReadConsoleOptions(YAML::Load("{prot: 1}")), InputError);
  EXPECT_EQ(ReadConsoleOptions(YAML::Load("{port: 0, preview: {format: png}}")).preview.format, "png");
}

}  // namespace
}  // namespace semvs::console
