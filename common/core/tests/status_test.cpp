#include <gtest/gtest.h>

#include "semvs/common/status.h"
#include "semvs/common/yaml_options.h"

namespace semvs {
namespace {

TEST(Result, CarriesValueOrError) {
  Result<int> good(3);
  EXPECT_TRUE(good.ok());
  EXPECT_EQ(*good, 3);
  Result<int> bad(Refused("outside travel"));
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().ToString(), "refused: outside travel");
  EXPECT_DEATH((void)bad.value(), "failed Result");
}

TEST(Check, ThrowUnlessThrowsInputError) {
  EXPECT_THROW(SEMVS_THROW_UNLESS(1 == 2, "one is " << 1), InputError);
  EXPECT_NO_THROW(SEMVS_THROW_UNLESS(1 == 1, "never"));
  EXPECT_DEATH(SEMVS_DEMAND(false, "invariant"), "invariant");
}

TEST(YamlOptions, ReadsRejectsUnknownAndBadTypes) {
  YAML::Node n = YAML::Load("rate_hz: 50\nname: stage\n");
  double rate = 100;
  std::string name;
  ReadOpt(n, "rate_hz", &rate);
  ReadOpt(n, "name", &name);
  EXPECT_DOUBLE_EQ(rate, 50);
  EXPECT_EQ(name, "stage");
  EXPECT_NO_THROW(RejectUnknownKeys(n, {"rate_hz", "name"}, "test"));
  EXPECT_THROW(RejectUnknownKeys(n, {"rate_hz"}, "test"), InputError);
  YAML::Node bad = YAML::Load("rate_hz: fast\n");
  EXPECT_THROW(ReadOpt(bad, "rate_hz", &rate), InputError);
}

}  // namespace
}  // namespace semvs
