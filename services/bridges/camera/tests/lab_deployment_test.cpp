// The lab deployment files parse as the launcher reads them, name the
// bridges, and their bridge configs are valid options (what `semvs up
// --deployment deploy/lab-optical.yaml` would start on a rig).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "semvs/bridges/camera/options.h"
#include "semvs/common/yaml_options.h"
#include "semvs/launcher/launcher.h"
#include "semvs/testing/harness.h"

namespace semvs::testing {
namespace {
namespace fs = std::filesystem;

const launcher::ServiceSpec* Find(const launcher::Deployment& d, const std::string& name) {
  for (const auto& s : d.services)
    if (s.name == name) return &s;
  return nullptr;
}

std::string ArgAfter(const launcher::ServiceSpec& s, const std::string& flag) {
  auto it = std::find(s.args.begin(), s.args.end(), flag);
  return it != s.args.end() && it + 1 != s.args.end() ? *(it + 1) : "";
}

TEST(LabDeployments, OpticalRigRunsBothBridgesAndTheComputeServices) {
  const launcher::Deployment d = launcher::LoadDeployment(SourceRoot() + "/deploy/lab-optical.yaml", BinDir());
  EXPECT_EQ(d.profile, "semvs_lab");
  const auto* imaging = Find(d, "imaging");
  const auto* stage = Find(d, "stage");
  ASSERT_TRUE(imaging && stage);
  EXPECT_EQ(fs::path(imaging->executable).filename(), "semvs-bridge-camera");
  EXPECT_EQ(fs::path(stage->executable).filename(), "semvs-bridge-hexapod");
  for (const char* compute : {"dfd", "servo", "autofocus", "calibration", "tracker", "supervisor"})
    EXPECT_NE(Find(d, compute), nullptr) << compute;
  // The camera config is valid bridge options (the adapter's keys included).
  YAML::Node cam = LoadYamlFile(SourceRoot() + "/" + ArgAfter(*imaging, "--config"));
  const bridges::camera::BridgeOptions o = bridges::camera::ReadBridgeOptions(cam);
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  EXPECT_TRUE(fs::exists(SourceRoot() + "/" + ArgAfter(*stage, "--config")));
}

TEST(LabDeployments, RecordedSemReplaysAnExistingRecording) {
  const launcher::Deployment d = launcher::LoadDeployment(SourceRoot() + "/deploy/lab-sem-recorded.yaml", BinDir());
  const auto* imaging = Find(d, "imaging");
  ASSERT_NE(imaging, nullptr);
  EXPECT_EQ(ArgAfter(*imaging, "--backend"), "files");
  EXPECT_TRUE(fs::exists(SourceRoot() + "/" + ArgAfter(*imaging, "--files") + "/frames.csv"));
}

}  // namespace
}  // namespace semvs::testing
