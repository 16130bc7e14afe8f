#include "semvs/common/option_table.h"

#include <gtest/gtest.h>

namespace semvs {
namespace {

struct Opts {
  int levels = 3;
  double timeout_s = 2.5;
  bool fuse = true;
  std::string mode = "step";
  std::string dir = "/tmp";
  double lo = 0, hi = 1;
};

const OptionTable<Opts>& Table() {
  static const auto t = OptionTable<Opts>("test config")
                            .Add("levels", &Opts::levels, InRange(1, 5), "pyramid levels")
                            .Add("timeout_s", &Opts::timeout_s, Seconds(), "reply timeout")
                            .Add("fuse", &Opts::fuse, "fuse depth")
                            .Add("mode", &Opts::mode, OneOf{{"step", "continuous"}}, "how the stage moves")
                            .Add("dir", &Opts::dir, "an absolute path",
                                 [](const std::string& d) {
                                   return !d.empty() && d[0] == '/' ? "" : "dir must be absolute, not '" + d + "'";
                                 },
                                 "where reports go")
                            .Add("lo", &Opts::lo, AnyNumber(), "low end")
                            .Add("hi", &Opts::hi, AnyNumber(), "high end")
                            .Rule([](const Opts& o) { return o.lo < o.hi ? "" : std::string("lo must be < hi"); });
  return t;
}

std::string ParseError(const std::string& yaml) {
  try {
    Table().Parse(YAML::Load(yaml));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// AddVia into an integral field: a value beyond the field's range is refused
// before the (undefined) cast, naming the key (fuzz target option_tables).
TEST(OptionTable, AnIntegralFieldReadThroughAScaleRefusesValuesBeyondItsRange) {
  struct Sized {
    size_t bytes = 1024;
  };
  const auto t = OptionTable<Sized>("sized").AddVia<size_t>(
      "kib", [](Sized& o) -> size_t& { return o.bytes; }, InRange(1, 1e12), "a size in KiB", 1024.0);
  EXPECT_EQ(t.Parse(YAML::Load("{kib: 2}")).bytes, 2048u);
  for (const char* bad : {"{kib: 6.55e38}", "{kib: -1e30}", "{kib: .inf}"}) {
    try {
      t.Parse(YAML::Load(bad));
      ADD_FAILURE() << bad << " was taken";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("kib"), std::string::npos) << e.what();
    }
  }
}

TEST(OptionTable, ReadsOverTheDefaults) {
  const Opts o = Table().Parse(YAML::Load("{levels: 5, mode: continuous, fuse: false}"));
  EXPECT_EQ(o.levels, 5);
  EXPECT_EQ(o.mode, "continuous");
  EXPECT_FALSE(o.fuse);
  EXPECT_DOUBLE_EQ(o.timeout_s, 2.5);
  EXPECT_EQ(Table().Parse(YAML::Node()).levels, 3);  // absent: all defaults
}

TEST(OptionTable, RefusesWithTheKeyNamed) {
  EXPECT_NE(ParseError("{levls: 2}").find("unknown option 'levls'"), std::string::npos);
  EXPECT_NE(ParseError("{levels: 2, levels: 3}").find("given twice"), std::string::npos);
  EXPECT_NE(ParseError("[1, 2]").find("mapping"), std::string::npos);
  EXPECT_NE(ParseError("{levels: 9}").find("levels must be 1 .. 5, not 9"), std::string::npos);
  EXPECT_NE(ParseError("{levels: 2.5}").find("'levels'"), std::string::npos);
  EXPECT_NE(ParseError("{timeout_s: 1e300}").find("timeout_s must be"), std::string::npos);
  EXPECT_NE(ParseError("{timeout_s: .nan}").find("timeout_s must be"), std::string::npos);
  EXPECT_NE(ParseError("{mode: sideways}").find("one of step, continuous"), std::string::npos);
  EXPECT_NE(ParseError("{dir: rel}").find("dir must be absolute"), std::string::npos);
  EXPECT_NE(ParseError("{lo: 2, hi: 1}").find("lo must be < hi"), std::string::npos);
  EXPECT_NE(ParseError("{fuse: maybe}").find("'fuse'"), std::string::npos);
}

TEST(OptionTable, ValidateCoversEveryFieldOfAStructMadeInCode) {
  Opts o;
  std::string why;
  EXPECT_TRUE(Table().Validate(o, &why)) << why;
  o.levels = 0;
  EXPECT_FALSE(Table().Validate(o, &why));
  EXPECT_NE(why.find("levels"), std::string::npos);
}

TEST(OptionTable, HelpAndMarkdownListEveryKeyWithItsDefault) {
  const std::string md = Table().Markdown();
  EXPECT_NE(md.find("| `levels` | `3` | 1 .. 5 | pyramid levels |"), std::string::npos) << md;
  EXPECT_NE(md.find("| `mode` | `step` | step \\| continuous"), std::string::npos) << md;
  const std::string help = Table().Help();
  for (const auto& k : Table().Keys()) EXPECT_NE(help.find("  " + k + " = "), std::string::npos) << k;
}

// A custom reader's YAML error (a scalar where it converts a list) is an
// InputError naming the key, not a YAML::Exception (fuzz target option_tables).
TEST(OptionTable, CustomReaderYamlErrorIsAnInputErrorNamingTheKey) {
  struct Names {
    std::vector<std::string> names;
  };
  const auto table = OptionTable<Names>("names config")
                         .AddCustom("names", "a list of names", "the names",
                                    [](const YAML::Node& n, Names* o) { o->names = n.as<std::vector<std::string>>(); },
                                    [](const Names&) { return std::string("[]"); });
  EXPECT_EQ(table.Parse(YAML::Load("{names: [a, b]}")).names, (std::vector<std::string>{"a", "b"}));
  try {
    table.Parse(YAML::Load("{names: ggg}"));
    ADD_FAILURE() << "a scalar was read as a list";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("option 'names'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace semvs
