// Unit tests of the recording behind `semvs-imaging --backend files`, on real
// images Debian ships: ViSP's Klimt focus series (visp-images-data,
// Gaussian-filter/), its Castle sequence with a camera pose per frame
// (mbt-depth/Castle-simu), its cube sequence, and OpenCV's sample data
// (opencv-doc).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "semvs/imaging/recording.h"

namespace semvs::imaging {
namespace {
namespace fs = std::filesystem;

const std::string kVisp = "/usr/share/visp-images-data/ViSP-images";
const std::string kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";

std::string Blur(const char* sigma) { return kVisp + "/Gaussian-filter/Klimt_gray_Gaussian_blur_sigma=" + sigma + ".png"; }

// A fresh directory per test under /tmp.
class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("semvs-recording-" + std::to_string(getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string path() const { return path_.string(); }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return (path_ / name).string();
  }

 private:
  fs::path path_;
};

bool SameImage(const cv::Mat& a, const std::string& file) {
  cv::Mat b = cv::imread(file, cv::IMREAD_GRAYSCALE);
  return !b.empty() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

RecordingOptions In(const std::string& dir) {
  RecordingOptions o;
  o.dir = dir;
  return o;
}

TEST(Recording, WithoutSidecarServesTheImagesInNameOrderAndLoops) {
  TempDir d;
  for (int i : {3, 0, 4, 1, 2}) {
    char name[64];
    std::snprintf(name, sizeof name, "image.%04d.pgm", i);
    fs::copy_file(kVisp + "/cube/" + name, d.path() + "/" + name);
  }
  Result<Recording> r = Recording::Load(In(d.path()));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  Recording rec = *r;
  ASSERT_EQ(rec.size(), 5u);
  for (int round = 0; round < 2; ++round)
    for (size_t i = 0; i < 5; ++i) {
      const Result<size_t> k = rec.Pick({}, 0);
      ASSERT_TRUE(k.ok());
      EXPECT_EQ(*k, i);
      char name[64];
      std::snprintf(name, sizeof name, "/cube/image.%04zu.pgm", i);
      EXPECT_TRUE(SameImage(rec.ToFrame(*k).image, kVisp + name)) << "frame " << i;
    }
  RecordingOptions once = In(d.path());
  once.loop = false;
  Recording no_loop = *Recording::Load(once);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(no_loop.Pick({}, 0).ok());
  const Result<size_t> end = no_loop.Pick({}, 0);
  ASSERT_FALSE(end.ok());
  EXPECT_NE(end.status().message().find("exhausted after 5 frames"), std::string::npos);
}

TEST(Recording, SidecarOrderAndMetadataOfAFocusSeries) {
  TempDir d;
  const std::string csv = d.Write("frames.csv",
                                  "# Klimt focus series: WD per blur level\n"
                                  "file,wd_mm,magnification\n" +
                                      Blur("7.0") + ",9.3,800\n" + Blur("2.0") + ",9.8,800\n" + Blur("0.5") +
                                      ",10.0,800\n" + Blur("5.0") + ",10.5,800\n");
  RecordingOptions o = In(d.path());
  Recording seq = *Recording::Load(o);
  ASSERT_EQ(seq.size(), 4u);
  EXPECT_TRUE(SameImage(seq.ToFrame(*seq.Pick({}, 0)).image, Blur("7.0"))) << "sidecar order, not name order";
  const Frame f = seq.ToFrame(*seq.Pick({}, 0));
  EXPECT_DOUBLE_EQ(f.working_distance_mm, 9.8);
  EXPECT_DOUBLE_EQ(f.magnification, 800);
  EXPECT_FALSE(f.stage_pose.has_value());

  o.order = "nearest_wd";
  Recording wd = *Recording::Load(o);
  EXPECT_TRUE(SameImage(wd.ToFrame(*wd.Pick({}, 10.02)).image, Blur("0.5")));
  EXPECT_TRUE(SameImage(wd.ToFrame(*wd.Pick({}, 10.4)).image, Blur("5.0")));
  EXPECT_TRUE(SameImage(wd.ToFrame(*wd.Pick({}, 0.0)).image, Blur("7.0")));
  // The series really is a focus series: sharpness falls with sigma.
  auto sharpness = [](const cv::Mat& m) {
    cv::Mat lap;
    cv::Laplacian(m, lap, CV_64F);
    cv::Scalar mean, sd;
    cv::meanStdDev(lap, mean, sd);
    return sd[0];
  };
  EXPECT_GT(sharpness(wd.ToFrame(*wd.Pick({}, 10.0)).image), sharpness(wd.ToFrame(*wd.Pick({}, 10.5)).image));
}

// Castle sequence: 4x4 camera poses (metres) per frame → a CSV sidecar.
std::string CastleSidecar(const TempDir& d, int n) {
  std::string csv = "file,x_um,y_um,z_um,rx_rad,ry_rad,rz_rad\n";
  for (int i = 1; i <= n; ++i) {
    char img[128], pose[128];
    std::snprintf(img, sizeof img, "%s/mbt-depth/Castle-simu/Images/Image_%04d.pgm", kVisp.c_str(), i);
    std::snprintf(pose, sizeof pose, "%s/mbt-depth/Castle-simu/CameraPose/Camera_%03d.txt", kVisp.c_str(), i);
    std::ifstream in(pose);
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) in >> m(r, c);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = m.block<3, 3>(0, 0);
    T.translation() = m.block<3, 1>(0, 3) * 1e6;  // m → um
    const Pose6 p = Pose6::FromIsometry(T);
    char row[512];
    std::snprintf(row, sizeof row, "%s,%.6f,%.6f,%.6f,%.9f,%.9f,%.9f\n", img, p.x_um, p.y_um, p.z_um, p.rx_rad,
                  p.ry_rad, p.rz_rad);
    csv += row;
  }
  return d.Write("frames.csv", csv);
}

TEST(Recording, NearestRecordedPoseOfARealSequence) {
  TempDir d;
  CastleSidecar(d, 40);
  RecordingOptions o = In(d.path());
  o.order = "nearest_pose";
  Result<Recording> r = Recording::Load(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  Recording rec = *r;
  ASSERT_EQ(rec.size(), 40u);
  for (size_t i : {0u, 16u, 39u}) {
    Pose6 near = *rec.at(i).pose;
    near.x_um += 1.0;  // a stage a micrometre off the recorded pose
    near.rz_rad += 1e-4;
    const Result<size_t> k = rec.Pick(near, 0);
    ASSERT_TRUE(k.ok());
    EXPECT_EQ(*k, i);
    const Frame f = rec.ToFrame(*k);
    ASSERT_TRUE(f.stage_pose.has_value()) << "the recorded pose goes on the frame";
    EXPECT_DOUBLE_EQ(f.stage_pose->x_um, rec.at(i).pose->x_um);
    char img[128];
    std::snprintf(img, sizeof img, "%s/mbt-depth/Castle-simu/Images/Image_%04zu.pgm", kVisp.c_str(), i + 1);
    EXPECT_TRUE(SameImage(f.image, img));
  }
}

TEST(Recording, SixteenBitTiffStaysSixteenBit) {
  TempDir d;
  cv::Mat m8 = cv::imread(kOpenCvData + "/chicky_512.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(m8.empty());
  cv::Mat m16;
  m8.convertTo(m16, CV_16U, 257.0);
  ASSERT_TRUE(cv::imwrite(d.path() + "/a.tif", m16));
  Recording rec = *Recording::Load(In(d.path()));
  const Frame f = rec.ToFrame(*rec.Pick({}, 0));
  EXPECT_EQ(f.image.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(f.image, m16, cv::NORM_INF), 0);
}

TEST(Recording, ColourImagesAreReadAsGrey) {
  TempDir d;
  fs::copy_file(kOpenCvData + "/graf1.png", d.path() + "/graf1.png");
  Recording rec = *Recording::Load(In(d.path()));
  EXPECT_EQ(rec.ToFrame(0).image.type(), CV_8UC1);
}

struct BadCase {
  std::string name, sidecar, says, order = "sequence";
};

TEST(Recording, BadSidecarsAreRefusedWithTheFileAndLine) {
  const std::string a = Blur("0.5"), b = Blur("2.0");
  const std::vector<BadCase> cases = {
      {"frames.csv", "file,wd\n" + a + ",10\n", "unknown column 'wd'"},
      {"frames.csv", "file,wd_mm\n" + a + ",10\n" + b + "\n", "frames.csv:3: 1 fields, the header has 2"},
      {"frames.csv", "file,wd_mm\n" + a + ",ten\n", "frames.csv:2, column wd_mm: 'ten' is not a number"},
      {"frames.csv", "file,wd_mm\n/nonexistent/x.png,10\n", "/nonexistent/x.png does not exist"},
      {"frames.csv", "file,x_um,y_um\n" + a + ",1,2\n", "a pose needs all six columns"},
      {"frames.csv", "wd_mm\n10\n", "no 'file' column"},
      {"frames.csv", "", "empty sidecar"},
      {"frames.csv", "file,wd_mm\n" + a + ",10\n", "has no recorded pose", "nearest_pose"},
      {"frames.csv", "file\n" + a + "\n", "has no wd_mm", "nearest_wd"},
      {"frames.csv", "file\n" + a + "\n" + kVisp + "/cube/image.0000.pgm\n", "one size and depth per recording"},
      {"frames.csv", "file\n" + std::string("/usr/share/doc/opencv-doc/copyright") + "\n",
       "not a PNG, TIFF, PNM, BMP or JPEG file"},
      {"frames.yaml", "frames:\n  - {file: " + a + ", wd: 10}\n", "wd"},
      {"frames.yaml", "frames:\n  - {file: " + a + ", pose: {x_um: 1}}\n", "pose lacks y_um"},
      {"frames.yaml", "pixel_size: 1\nframes: []\n", "unknown key 'pixel_size'"},
      {"frames.yaml", "frames: [\n", "frames.yaml"},
      // Found by the fuzz target recording: bad values reached the published frames, or threw out of Load.
      {"frames.csv", "file,wd_mm\n" + a + ",-1\n", "wd_mm must be finite and > 0"},
      {"frames.csv", "file,magnification\n" + a + ",0\n", "magnification must be finite and > 0"},
      {"frames.yaml", "frames:\n  - {file: " + a + ", wd_mm: .nan}\n", "wd_mm must be finite and > 0"},
      {"frames.yaml", "frames:\n  - {file: " + a + ", pose: {x_um: .inf, y_um: 0, z_um: 0, rx_rad: 0, ry_rad: 0, rz_rad: 0}}\n",
       "pose must be finite"},
      {"frames.yaml", "pixel_size_um: 0.y5\nframes: []\n", "pixel_size_um"},
      {"frames.yaml", "pixel_size_um: -2\nframes:\n  - {file: " + a + "}\n", "pixel_size_um must be finite and > 0"},
      {"frames.yaml", "{[1, 2]: 3, frames: []}\n", "unknown key"},
  };
  for (const BadCase& c : cases) {
    TempDir d;
    d.Write(c.name, c.sidecar);
    RecordingOptions o = In(d.path());
    o.order = c.order;
    const Result<Recording> r = Recording::Load(o);
    ASSERT_FALSE(r.ok()) << c.sidecar;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(r.status().message().find(c.says), std::string::npos) << "got: " << r.status().message();
  }
}

// An image header OpenCV refuses by exception (a width over its limit) is a
// refusal of the recording, not a cv::Exception out of Load (fuzz target image_readers).
TEST(Recording, ImageWithAnAbsurdHeaderIsRefused) {
  TempDir d;
  d.Write("huge.pgm", "P5\n4000000 1\n255\nx");
  const Result<Recording> r = Recording::Load(In(d.path()));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("not a readable image"), std::string::npos) << r.status().message();
}

TEST(Recording, YamlSidecarWithPixelSizeAndPoses) {
  TempDir d;
  d.Write("frames.yaml", "pixel_size_um: 0.25\nframes:\n  - {file: " + Blur("0.5") +
                             ", wd_mm: 10, pose: {x_um: 0, y_um: 0, z_um: 0, rx_rad: 0, ry_rad: 0, rz_rad: 0}}\n"
                             "  - {file: " + Blur("5.0") +
                             ", wd_mm: 10.5, pose: {x_um: 100, y_um: 0, z_um: 0, rx_rad: 0, ry_rad: 0, rz_rad: 0}}\n");
  RecordingOptions o = In(d.path());
  o.order = "nearest_pose";
  Result<Recording> r = Recording::Load(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  Recording rec = *r;
  Pose6 p;
  p.x_um = 80;
  const Frame f = rec.ToFrame(*rec.Pick(p, 0));
  EXPECT_DOUBLE_EQ(f.pixel_size_um, 0.25);
  EXPECT_DOUBLE_EQ(f.working_distance_mm, 10.5);
  EXPECT_TRUE(SameImage(f.image, Blur("5.0")));
}

TEST(Recording, OptionsAreChecked) {
  std::string why;
  RecordingOptions o;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("files.dir"), std::string::npos);
  o.dir = "/tmp";
  o.order = "random";
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(ReadRecordingOptions(YAML::Load("{dir: /tmp, oder: sequence}")), InputError);
  const Result<Recording> r = Recording::Load(In("/nonexistent-recording"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("is not a directory"), std::string::npos);
}

}  // namespace
}  // namespace semvs::imaging
