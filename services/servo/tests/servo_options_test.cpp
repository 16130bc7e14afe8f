// The servo's height_map option: a depth map read from a file is refused at
// configure time unless every pixel is a finite depth > 0 (um).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "semvs/common/check.h"
#include "servo_options.h"

namespace semvs::servo {
namespace {
namespace fs = std::filesystem;

struct MapFile {
  explicit MapFile(const cv::Mat& m, const char* ext = ".tiff")
      : path((fs::temp_directory_path() / ("semvs-servo-map-" + std::to_string(getpid()) + ext)).string()) {
    EXPECT_TRUE(cv::imwrite(path, m));
  }
  ~MapFile() { fs::remove(path); }
  std::string path;
};

std::string RefusalOf(const std::string& path) {
  YAML::Node c;
  c["height_map"] = path;
  try {
    LoadServiceOptions(c);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ServoOptions, AHeightMapFileOfFiniteDepthsIsTaken) {
  cv::Mat m(4, 5, CV_32FC1, cv::Scalar(9500.f));
  m.at<float>(1, 2) = 9480.5f;
  MapFile f(m);
  YAML::Node c;
  c["height_map"] = f.path;
  const ServiceOptions o = LoadServiceOptions(c);
  ASSERT_EQ(o.height_map_um.size(), m.size());
  EXPECT_EQ(o.height_map_um.at<float>(1, 2), 9480.5f);
}

// minMaxLoc skips NaN, so a NaN pixel among good ones passed (fuzz target image_readers).
TEST(ServoOptions, AHeightMapWithANanOrInfinitePixelIsRefusedNamingThePixel) {
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    cv::Mat m(4, 5, CV_32FC1, cv::Scalar(9500.f));
    m.at<float>(3, 1) = bad;
    MapFile f(m);
    const std::string why = RefusalOf(f.path);
    EXPECT_NE(why.find("pixel (1, 3) is not"), std::string::npos) << bad << ": " << why;
  }
  cv::Mat zero(4, 5, CV_32FC1, cv::Scalar(0.f));
  MapFile z(zero);
  EXPECT_NE(RefusalOf(z.path).find("finite and > 0"), std::string::npos);
}

TEST(ServoOptions, AHeightMapThatIsNoImageOrNotFloatIsRefused) {
  const std::string text = (fs::temp_directory_path() / ("semvs-servo-map-text-" + std::to_string(getpid()))).string();
  std::ofstream(text) << "not an image\n";
  EXPECT_NE(RefusalOf(text).find("not a PNG, TIFF"), std::string::npos) << RefusalOf(text);
  fs::remove(text);
  MapFile grey(cv::Mat(3, 3, CV_8UC1, cv::Scalar(7)), ".png");
  EXPECT_NE(RefusalOf(grey.path).find("32-bit float"), std::string::npos) << RefusalOf(grey.path);
  EXPECT_NE(RefusalOf("/nonexistent/map.tiff").find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace semvs::servo
