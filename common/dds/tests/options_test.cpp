#include <gtest/gtest.h>

#include "semvs/common/check.h"
#include "semvs/dds/participant.h"
#include "semvs/dds/service.h"

namespace semvs::dds {
namespace {

TEST(Options, OverridesSetNestedKeys) {
  YAML::Node config = YAML::Load("rate_hz: 100\nlimits:\n  x_um: 6000\n");
  ApplyOverride(config, "rate_hz=50");
  ApplyOverride(config, "limits.x_um=100");
  ApplyOverride(config, "new.deep.key=true");
  EXPECT_EQ(config["rate_hz"].as<int>(), 50);
  EXPECT_EQ(config["limits"]["x_um"].as<int>(), 100);
  EXPECT_TRUE(config["new"]["deep"]["key"].as<bool>());
  EXPECT_THROW(ApplyOverride(config, "novalue"), InputError);
  EXPECT_THROW(ApplyOverride(config, "=3"), InputError);
}

TEST(Options, ParticipantOptionsValidation) {
  ParticipantOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.domain_id = 300;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("[0, 232]"), std::string::npos);
  o.domain_id = 1;
  o.profile = "";
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(Options, DomainFromEnvironment) {
  setenv("SEMVS_DOMAIN", "17", 1);
  EXPECT_EQ(DefaultDomainId(), 17u);
  setenv("SEMVS_DOMAIN", "banana", 1);
  EXPECT_THROW(DefaultDomainId(), InputError);
  unsetenv("SEMVS_DOMAIN");
  EXPECT_EQ(DefaultDomainId(), 0u);
}

TEST(Options, UnknownParticipantProfileIsAClearError) {
  ParticipantOptions o;
  o.profile = "no_such_profile";
  try {
    Participant p(o);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_profile"), std::string::npos);
  }
}

}  // namespace
}  // namespace semvs::dds
