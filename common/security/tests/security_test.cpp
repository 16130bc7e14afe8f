// The security material without DDS: the PKI (init, idempotence, key modes,
// check), the refusals VerifyIdentity gives, and the one-source property:
// docs/security.md's tables and every permissions document come from the
// access table, which covers every topic of docs/topics.md.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "semvs/security/documents.h"
#include "semvs/security/pki.h"
#include "semvs/security/roles.h"

namespace semvs::security {
namespace {
namespace fs = std::filesystem;

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory per test, removed afterwards.
struct TempDir {
  std::string path;
  TempDir() {
    static int n = 0;
    path = (fs::temp_directory_path() /
            ("semvs-security-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "-" +
             std::to_string(::getpid()) + "-" + std::to_string(n++)))
               .string();
    fs::remove_all(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

InitReport InitSome(const std::string& dir, std::vector<std::string> ids = {"stage", "cli", "tracker"}) {
  InitOptions o;
  o.dir = dir;
  o.identities = std::move(ids);
  return Init(o);
}

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const SecurityError& e) {
    return e.what();
  }
  return "";
}

TEST(SecurityPki, InitIsIdempotentWithPrivateKeys) {
  TempDir t;
  const auto first = InitSome(t.path);
  EXPECT_EQ(first.identities.size(), 3u);
  for (const char* key : {"identity_ca.key", "permissions_ca.key", "identities/stage/key.pem"}) {
    struct stat st {};
    ASSERT_EQ(::stat((fs::path(t.path) / key).c_str(), &st), 0) << key;
    EXPECT_EQ(st.st_mode & 0777, 0600u) << key;
  }
  const std::string cert_before = Read(t.path + "/identities/stage/cert.pem");
  const auto second = InitSome(t.path);
  EXPECT_TRUE(second.created.empty()) << "second init wrote " << second.created.front();
  EXPECT_EQ(Read(t.path + "/identities/stage/cert.pem"), cert_before);
  const auto check = Check(t.path);
  EXPECT_TRUE(check.ok);
  ASSERT_EQ(check.entries.size(), 5u);  // two CAs + three identities
  for (const auto& e : check.entries) EXPECT_GT(e.days_left, 300) << e.what;
  EXPECT_EQ(VerifyIdentity(t.path, "stage").certificate, fs::absolute(t.path + "/identities/stage/cert.pem").string());
}

TEST(SecurityPki, TamperedPermissionsAreRefusedNamingTheFile) {
  TempDir t;
  InitSome(t.path);
  const std::string p7s = t.path + "/identities/tracker/permissions.p7s";
  std::string text = Read(p7s);
  const size_t at = text.find("rt/semvs/tracker/state");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 22, "rt/semvs/stage/command");  // a tracker that grants itself stage commands
  std::ofstream(p7s, std::ios::trunc) << text;
  const std::string why = ErrorOf([&] { VerifyIdentity(t.path, "tracker"); });
  EXPECT_NE(why.find(fs::absolute(p7s).string()), std::string::npos) << why;
  EXPECT_NE(why.find("tampered"), std::string::npos) << why;
  EXPECT_FALSE(Check(t.path).ok);
}

TEST(SecurityPki, ExpiredAndForeignCertificatesAreRefused) {
  TempDir t, other;
  InitSome(t.path);
  IssueOptions past;
  past.not_before_days = -10;
  past.days = 2;
  AddIdentity(t.path, "old-stage", "stage", past);
  std::string why = ErrorOf([&] { VerifyIdentity(t.path, "old-stage"); });
  EXPECT_NE(why.find("old-stage/cert.pem expired on"), std::string::npos) << why;

  InitSome(other.path, {"stage"});
  fs::copy_file(other.path + "/identities/stage/cert.pem", t.path + "/identities/stage/cert.pem",
                fs::copy_options::overwrite_existing);
  fs::copy_file(other.path + "/identities/stage/key.pem", t.path + "/identities/stage/key.pem",
                fs::copy_options::overwrite_existing);
  why = ErrorOf([&] { VerifyIdentity(t.path, "stage"); });
  EXPECT_NE(why.find("foreign"), std::string::npos) << why;
  EXPECT_NE(why.find("identities/stage/cert.pem"), std::string::npos) << why;
  why = ErrorOf([&] { VerifyIdentity(t.path, "console"); });
  EXPECT_NE(why.find("console/cert.pem is missing"), std::string::npos) << why;
}

TEST(SecurityPki, HostBundleHasNoCaKeysAndVerifies) {
  TempDir t;
  InitSome(t.path);
  const auto r = AddHost(t.path, "lab2", {"stage", "imaging"}, IssueOptions{});
  EXPECT_FALSE(fs::exists(r.dir + "/identity_ca.key"));
  EXPECT_FALSE(fs::exists(r.dir + "/permissions_ca.key"));
  VerifyIdentity(r.dir, "stage");
  EXPECT_NE(Read(r.dir + "/identities/imaging/permissions.xml").find("CN=semvs-imaging.lab2"), std::string::npos);
  EXPECT_TRUE(Check(r.dir).ok);
}

TEST(SecurityRoles, PermissionsDocumentsAreTheTable) {
  TempDir t;
  InitSome(t.path, {});
  for (const auto& role : Roles()) {
    const std::string xml = Read(t.path + "/identities/" + role.name + "/permissions.xml");
    const Grants g = GrantsOf(role.name);
    EXPECT_EQ(PermittedTopics(xml, true), g.publish) << role.name;
    EXPECT_EQ(PermittedTopics(xml, false), g.subscribe) << role.name;
  }
}

TEST(SecurityRoles, LeastPrivilegeOnTheStageAndFrames) {
  std::set<std::string> stage_command_readers, stage_state_writers, frame_readers, stop_writers;
  for (const auto& role : Roles()) {
    const Grants g = GrantsOf(role.name);
    auto has = [](const std::vector<std::string>& v, const std::string& t) {
      return std::find(v.begin(), v.end(), t) != v.end();
    };
    if (has(g.subscribe, "rt/semvs/stage/command_request")) stage_command_readers.insert(role.name);
    if (has(g.publish, "rt/semvs/stage/state")) stage_state_writers.insert(role.name);
    if (has(g.subscribe, "rt/semvs/imaging/frame")) frame_readers.insert(role.name);
    if (has(g.publish, "rt/semvs/stage/stop")) stop_writers.insert(role.name);
  }
  const std::set<std::string> stage_side{"stage", "bridge-hexapod"};
  EXPECT_EQ(stage_command_readers, stage_side);
  EXPECT_EQ(stage_state_writers, stage_side);
  EXPECT_EQ(stop_writers, (std::set<std::string>{"supervisor", "calibration", "cli", "console"}));
  EXPECT_FALSE(frame_readers.count("stage"));
  EXPECT_TRUE(frame_readers.count("servo") && frame_readers.count("console"));
}

TEST(SecurityRoles, CoversEveryTopicOfDocsTopics) {
  const std::string md = Read(std::string(SEMVS_SOURCE_ROOT) + "/docs/topics.md");
  const auto covered = CoveredTopics();
  const std::regex row(R"(^\| (rt/semvs/[a-z_/]+?)( / _reply)? \|)");
  int rows = 0;
  std::istringstream in(md);
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, row)) continue;
    ++rows;
    // "x/grab_request / _reply" is the pair of base x/grab; "x/dfd/request / _reply"
    // the pair of base x/dfd/request (the topics dfd/request_request and _reply).
    const std::string name = m[1];
    const bool suffixed = name.size() > 8 && name.compare(name.size() - 8, 8, "_request") == 0;
    const std::string base = suffixed ? name.substr(0, name.size() - 8) : name;
    std::vector<std::string> names{name};
    if (m[2].matched) names = {base + "_request", base + "_reply"};
    for (const auto& n : names)
      EXPECT_TRUE(std::binary_search(covered.begin(), covered.end(), n)) << n << " has no row in the access table";
  }
  EXPECT_GE(rows, 23);
}

TEST(SecurityRoles, DocsSecurityTableIsGenerated) {
  const std::string md = Read(std::string(SEMVS_SOURCE_ROOT) + "/docs/security.md");
  const std::string begin = "<!-- BEGIN generated by `semvs security table` -->\n";
  const std::string end = "<!-- END generated -->";
  const size_t a = md.find(begin), b = md.find(end);
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(md.substr(a + begin.size(), b - a - begin.size()), RolesMarkdown() + "\n" + AccessTableMarkdown())
      << "regenerate with: ./semvs security table";
}

}  // namespace
}  // namespace semvs::security
