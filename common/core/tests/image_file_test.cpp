#include "semvs/common/image_file.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace semvs {
namespace {
namespace fs = std::filesystem;

class ImageFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("semvs-image-file-test-" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& bytes) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return p;
  }
  std::string Encode(const std::string& name, const cv::Mat& m) {
    std::vector<uint8_t> b;
    EXPECT_TRUE(cv::imencode(fs::path(name).extension().string(), m, b));
    return Write(name, std::string(b.begin(), b.end()));
  }
  fs::path dir_;
};

TEST_F(ImageFileTest, EachSupportedFormatIsReadBackPixelForPixel) {
  cv::Mat grey(7, 9, CV_8UC1);
  cv::randu(grey, 0, 255);
  for (const char* name : {"a.png", "a.tif", "a.pgm", "a.bmp"}) {
    Result<cv::Mat> m = ReadImageFile(Encode(name, grey), cv::IMREAD_GRAYSCALE);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status().ToString();
    EXPECT_EQ(cv::norm(*m, grey, cv::NORM_INF), 0) << name;
  }
  Result<cv::Mat> jpeg = ReadImageFile(Encode("a.jpg", grey), cv::IMREAD_GRAYSCALE);
  ASSERT_TRUE(jpeg.ok()) << jpeg.status().ToString();
  EXPECT_EQ(jpeg->size(), grey.size());
  cv::Mat deep(5, 6, CV_16UC1);
  cv::randu(deep, 0, 65535);
  Result<cv::Mat> d = ReadImageFile(Encode("d.png", deep), cv::IMREAD_UNCHANGED);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->type(), CV_16UC1);
  EXPECT_EQ(cv::norm(*d, deep, cv::NORM_INF), 0);
}

// A DICOM file (its "DICM" at byte 128) went to GDCM, whose reader asserts on
// a malformed one and took the process down (fuzz target image_readers); the
// format is refused before any decoder sees it, whatever the file's name.
TEST_F(ImageFileTest, OtherFormatsAreRefusedBeforeAnyDecoderRuns) {
  std::string dicom(132, '\0');
  dicom.replace(128, 4, "DICM");
  dicom += std::string("\x02\x00\x10\x00UI\xff\xff", 8);
  for (const char* name : {"x.pgm", "x.png", "x.dcm"}) {
    Result<cv::Mat> m = ReadImageFile(Write(name, dicom), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(m.ok()) << name;
    EXPECT_NE(m.status().message().find("not a PNG, TIFF, PNM, BMP or JPEG file"), std::string::npos)
        << m.status().message();
  }
  EXPECT_FALSE(ReadImageFile(Write("t.png", "just some text\n"), cv::IMREAD_UNCHANGED).ok());
  EXPECT_FALSE(ReadImageFile(Write("empty.png", ""), cv::IMREAD_UNCHANGED).ok());
  Result<cv::Mat> missing = ReadImageFile((dir_ / "none.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("none.png: cannot open"), std::string::npos);
}

// A header that claims more pixels than any real image is refused before
// OpenCV allocates for it (a 60-byte BMP claimed 2.1 GB: fuzz target image_readers).
TEST_F(ImageFileTest, AHeaderClaimingAHugeImageIsRefusedBeforeDecoding) {
  std::string bmp(60, '\0');
  bmp[0] = 'B';
  bmp[1] = 'M';
  const auto le32 = [&](size_t at, uint32_t v) {
    for (int i = 0; i < 4; ++i) bmp[at + i] = char((v >> (8 * i)) & 0xff);
  };
  le32(14, 40);     // info header size
  le32(18, 27701);  // width
  le32(22, 25860);  // height
  bmp[28] = 24;     // bits per pixel
  Result<cv::Mat> m = ReadImageFile(Write("huge.bmp", bmp), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("claims 716347860 pixels"), std::string::npos) << m.status().message();
  std::string png("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
  png += std::string("\0\1\0\0\0\1\0\0", 8);  // 65536 x 65536
  Result<cv::Mat> p = ReadImageFile(Write("huge.png", png), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("8192 x 8192"), std::string::npos) << p.status().message();
}

// The right signature with a broken body is OpenCV's to refuse, with the path.
TEST_F(ImageFileTest, ATruncatedFileOfASupportedFormatIsRefusedWithItsPath) {
  const std::string p = Write("cut.png", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  Result<cv::Mat> m = ReadImageFile(p, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find(p), std::string::npos);
  EXPECT_EQ(ImageFormatOf("P5\n3 2\n255\n"), "pnm");
  EXPECT_EQ(ImageFormatOf("P7\nWIDTH 3"), "");
  EXPECT_EQ(ImageFormatOf(std::string_view("MM\0*", 4)), "tiff");
}

}  // namespace
}  // namespace semvs
