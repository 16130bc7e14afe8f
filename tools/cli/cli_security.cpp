// `semvs security init|check|add-identity|add-host|table`: the rig's
// DDS-Security material (docs/security.md). Everything is generated from the
// access table in common/security/src/roles.cpp.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>

#include "semvs/cli/command.h"
#include "semvs/security/pki.h"
#include "semvs/security/roles.h"

namespace semvs::cli {
namespace {

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start < s.size()) {
    const size_t comma = s.find(',', start);
    const std::string item = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

void AddIssueOptions(CLI::App& app, security::IssueOptions* o) {
  app.add_option("--days", o->days, "validity of each identity certificate, days")->capture_default_str();
}

nlohmann::json ReportJson(const security::InitReport& r) {
  nlohmann::json j{{"dir", r.dir}, {"created", r.created}, {"kept", r.kept}};
  j["identities"] = nlohmann::json::array();
  for (const auto& i : r.identities)
    j["identities"].push_back({{"name", i.name},
                               {"role", i.role},
                               {"subject", i.subject},
                               {"not_after", i.not_after},
                               {"days_left", i.days_left}});
  return j;
}

int PrintReport(const security::InitReport& r, bool json) {
  if (json) {
    std::printf("%s\n", ReportJson(r).dump(2).c_str());
    return 0;
  }
  std::printf("%s: %zu file(s) written, %zu kept\n", r.dir.c_str(), r.created.size(), r.kept.size());
  for (const auto& i : r.identities)
    std::printf("  %-16s role %-15s %-28s valid until %s UTC\n", i.name.c_str(), i.role.c_str(), i.subject.c_str(),
                i.not_after.c_str());
  return 0;
}

int RunInit(int argc, char** argv) {
  CLI::App app{"create (or complete) a DDS-Security directory: CAs, identities, signed governance and permissions",
               "semvs security init"};
  security::InitOptions o;
  std::string services;
  bool json = false;
  app.add_option("--out", o.dir, "security directory (created 0700; keys 0600)")->required();
  app.add_option("--services", services,
                 "comma-separated identities to issue (default: every role, see `semvs security table`)");
  app.add_option("--ca-days", o.ca_days, "validity of the two CAs, days")->capture_default_str();
  AddIssueOptions(app, &o.issue);
  app.add_flag("--json", json, "print JSON only");
  CLI11_PARSE(app, argc, argv);
  o.identities = SplitList(services);
  std::string why;
  if (!o.IsValid(&why)) {
    std::fprintf(stderr, "semvs security init: %s\n", why.c_str());
    return 2;
  }
  return PrintReport(security::Init(o), json);
}

int RunCheck(int argc, char** argv) {
  CLI::App app{"validate a security directory (signatures, issuers, keys) and report expiry dates",
               "semvs security check"};
  std::string dir;
  bool json = false;
  double warn_days = 30;
  app.add_option("dir", dir, "security directory")->required();
  app.add_option("--warn-days", warn_days, "flag certificates that expire sooner")->capture_default_str();
  app.add_flag("--json", json, "print JSON only");
  CLI11_PARSE(app, argc, argv);
  const auto r = security::Check(dir);
  if (json) {
    nlohmann::json j{{"dir", dir}, {"ok", r.ok}, {"entries", nlohmann::json::array()}};
    for (const auto& e : r.entries)
      j["entries"].push_back({{"what", e.what},
                              {"file", e.file},
                              {"ok", e.ok},
                              {"message", e.message},
                              {"not_after", e.not_after},
                              {"days_left", e.days_left},
                              {"expires_soon", e.ok && e.days_left < warn_days}});
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    for (const auto& e : r.entries) {
      const char* mark = !e.ok ? "FAIL" : e.days_left < warn_days ? "SOON" : "ok";
      std::printf("  %-4s %-26s until %-19s (%6.0f d)  %s\n", mark, e.what.c_str(),
                  e.not_after.empty() ? "-" : e.not_after.c_str(), e.days_left, e.message.c_str());
    }
    std::printf("%s: %s\n", dir.c_str(), r.ok ? "valid" : "INVALID");
  }
  return r.ok ? 0 : 1;
}

int RunAddIdentity(int argc, char** argv) {
  CLI::App app{"issue one more identity with a role (e.g. a second operator with role cli)",
               "semvs security add-identity"};
  std::string dir, name, role;
  security::IssueOptions issue;
  bool json = false, renew = false;
  app.add_option("--out", dir, "security directory (with the CA keys)")->required();
  app.add_option("name", name, "identity name (subject CN=semvs-<name>)")->required();
  app.add_option("--role", role, "role from `semvs security table` (default: the name)");
  AddIssueOptions(app, &issue);
  app.add_flag("--renew", renew, "issue a new certificate and key even if the identity exists");
  app.add_flag("--json", json, "print JSON only");
  CLI11_PARSE(app, argc, argv);
  return PrintReport(security::AddIdentity(dir, name, role.empty() ? name : role, issue, renew), json);
}

int RunAddHost(int argc, char** argv) {
  CLI::App app{"make a bundle for another host (no CA keys): DIR/hosts/<host>, one identity per service there",
               "semvs security add-host"};
  std::string dir, host, services;
  security::IssueOptions issue;
  bool json = false;
  app.add_option("--out", dir, "security directory (with the CA keys)")->required();
  app.add_option("host", host, "host name (subjects CN=semvs-<role>.<host>)")->required();
  app.add_option("--services", services, "comma-separated roles that run on that host")->required();
  AddIssueOptions(app, &issue);
  app.add_flag("--json", json, "print JSON only");
  CLI11_PARSE(app, argc, argv);
  return PrintReport(security::AddHost(dir, host, SplitList(services), issue), json);
}

int RunTable(int argc, char** argv) {
  CLI::App app{"print the roles and the access table (Markdown, as in docs/security.md)", "semvs security table"};
  CLI11_PARSE(app, argc, argv);
  std::printf("%s\n%s", security::RolesMarkdown().c_str(), security::AccessTableMarkdown().c_str());
  return 0;
}

int Guard(int (*fn)(int, char**), int argc, char** argv, const char* name) {
  try {
    return fn(argc, argv);
  } catch (const security::SecurityError& e) {
    std::fprintf(stderr, "semvs security %s: %s\n", name, e.what());
    return 1;
  }
}

int RunHelp(int, char**) {
  std::printf(
      "semvs security: DDS-Security for the rig (docs/security.md)\n"
      "  semvs security init --out DIR [--services LIST] [--days N] [--json]\n"
      "  semvs security check DIR [--json]\n"
      "  semvs security add-identity --out DIR NAME [--role ROLE] [--renew]\n"
      "  semvs security add-host --out DIR HOST --services LIST\n"
      "  semvs security table\n"
      "then run anything with --security DIR (or SEMVS_SECURITY=DIR).\n");
  return 0;
}

SEMVS_CLI_COMMAND("security", "DDS-Security: init, check, add-identity, add-host, table", RunHelp);
SEMVS_CLI_COMMAND("security init", "create a DDS-Security directory (CAs, identities, signed documents)",
                  [](int c, char** v) { return Guard(RunInit, c, v, "init"); });
SEMVS_CLI_COMMAND("security check", "validate a security directory and report expiry",
                  [](int c, char** v) { return Guard(RunCheck, c, v, "check"); });
SEMVS_CLI_COMMAND("security add-identity", "issue one more identity with a role",
                  [](int c, char** v) { return Guard(RunAddIdentity, c, v, "add-identity"); });
SEMVS_CLI_COMMAND("security add-host", "a bundle of identities for another host",
                  [](int c, char** v) { return Guard(RunAddHost, c, v, "add-host"); });
SEMVS_CLI_COMMAND("security table", "print the roles and access table (docs/security.md)", RunTable);

}  // namespace
}  // namespace semvs::cli
