#include "semvs/security/pki.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "openssl_util.h"
#include "semvs/security/documents.h"
#include "semvs/security/roles.h"

namespace semvs::security {
namespace fs = std::filesystem;
using ossl::Ptr;

namespace {

constexpr long kSkew_s = 3600;  // certificates start an hour early: clocks of lab hosts differ

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) throw SecurityError("cannot write " + path);
}

bool ValidName(const std::string& s) {
  return !s.empty() && s.size() <= 64 &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'; }) &&
         s[0] != '.';
}

struct Ca {
  Ptr<X509> cert;
  Ptr<EVP_PKEY> key;
};

std::string CaPath(const std::string& dir, const std::string& which, const char* ext) {
  return (fs::path(dir) / (which + ext)).string();
}

// Loads DIR/<which>.pem + .key, or creates them (self-signed, ECDSA P-256).
Ca EnsureCa(const std::string& dir, const std::string& which, const std::string& cn, double days, InitReport* r) {
  const std::string pem = CaPath(dir, which, ".pem"), key = CaPath(dir, which, ".key");
  if (fs::exists(pem) || fs::exists(key)) {
    Ca ca{ossl::LoadCertificate(pem), ossl::LoadPrivateKey(key)};
    if (X509_check_private_key(ca.cert.get(), ca.key.get()) != 1)
      throw SecurityError("CA key " + key + " does not belong to " + pem);
    r->kept.push_back(pem);
    return ca;
  }
  Ca ca{nullptr, ossl::NewP256Key()};
  ca.cert = ossl::IssueCertificate(cn, ca.key.get(), nullptr, ca.key.get(), -kSkew_s,
                                   static_cast<long>(days * 86400), true);
  ossl::WritePrivateKey(key, ca.key.get());
  ossl::WriteCertificate(pem, ca.cert.get());
  r->created.push_back(pem);
  r->created.push_back(key);
  return ca;
}

// Writes `xml` and its S/MIME signature unless both are already there and valid.
void EnsureSigned(const std::string& xml_path, const std::string& p7s_path, const std::string& xml, const Ca& pca,
                  InitReport* r) {
  std::string content, why;
  const bool signed_ok = fs::exists(xml_path) && ReadText(xml_path) == xml &&
                         ossl::VerifySmime(p7s_path, pca.cert.get(), &content, &why);
  // S/MIME text mode signs the canonical (CRLF) form: compare without CRs.
  content.erase(std::remove(content.begin(), content.end(), '\r'), content.end());
  if (signed_ok && content == xml) {
    r->kept.push_back(p7s_path);
    return;
  }
  WriteText(xml_path, xml);
  WriteText(p7s_path, ossl::SignSmime(xml, pca.cert.get(), pca.key.get()));
  r->created.push_back(p7s_path);
}

std::string Subject(const std::string& name) { return "semvs-" + name; }

IdentityInfo Info(const std::string& name, const std::string& role, X509* cert) {
  return {name, role, ossl::SubjectOf(cert), ossl::NotAfter(cert), ossl::DaysLeft(cert)};
}

// Issues (or keeps) identity `name` of `role` in `dir`, subject CN=<cn>.
IdentityInfo EnsureIdentity(const std::string& dir, const std::string& name, const std::string& role,
                            const std::string& cn, const Ca& ica, const Ca& pca, const IssueOptions& issue,
                            bool renew, InitReport* r) {
  const IdentityFiles f = FilesOf(dir, name);
  fs::create_directories(fs::path(f.certificate).parent_path());
  Ptr<X509> cert;
  if (!renew && fs::exists(f.certificate)) {
    cert = ossl::LoadCertificate(f.certificate);
    auto key = ossl::LoadPrivateKey(f.private_key);
    if (X509_check_private_key(cert.get(), key.get()) != 1)
      throw SecurityError("key " + f.private_key + " does not belong to " + f.certificate);
    if (const int err = ossl::VerifyAgainst(cert.get(), ica.cert.get()); err != 0)
      throw SecurityError(ossl::CertificateError(err, f.certificate, cert.get(), f.identity_ca) +
                          "; remove identities/" + name + " (or use add-identity --renew) to issue it again");
    r->kept.push_back(f.certificate);
  } else {
    auto key = ossl::NewP256Key();
    const long from_s = static_cast<long>(std::lround(issue.not_before_days * 86400)) - kSkew_s;
    cert = ossl::IssueCertificate(cn, key.get(), ica.cert.get(), ica.key.get(), from_s,
                                  from_s + kSkew_s + static_cast<long>(std::lround(issue.days * 86400)), false);
    ossl::WritePrivateKey(f.private_key, key.get());
    ossl::WriteCertificate(f.certificate, cert.get());
    r->created.push_back(f.certificate);
  }
  WriteText((fs::path(f.certificate).parent_path() / "role").string(), role + "\n");
  const Validity v{ossl::NotBefore(cert.get()), ossl::NotAfter(cert.get())};
  EnsureSigned(f.permissions_xml, f.permissions,
               PermissionsXml(Subject(name), ossl::SubjectOf(cert.get()), GrantsOf(role), v), pca, r);
  return Info(name, role, cert.get());
}

struct Pki {
  Ca identity, permissions;
};

Pki OpenPki(const std::string& dir, double ca_days, InitReport* r) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw SecurityError("cannot create " + dir + ": " + ec.message());
  ::chmod(dir.c_str(), 0700);
  Pki pki{EnsureCa(dir, "identity_ca", "semvs identity CA", ca_days, r),
          EnsureCa(dir, "permissions_ca", "semvs permissions CA", ca_days, r)};
  EnsureSigned((fs::path(dir) / "governance.xml").string(), (fs::path(dir) / "governance.p7s").string(),
               GovernanceXml(), pki.permissions, r);
  return pki;
}

Pki LoadPki(const std::string& dir) {
  const std::string ica = CaPath(dir, "identity_ca", ".key");
  if (!fs::exists(ica))
    throw SecurityError("no CA keys in " + dir + " (" + ica + " missing): run `semvs security init --out " + dir +
                        "` first, on the host that keeps the CAs");
  InitReport ignored;
  return OpenPki(dir, 3650, &ignored);
}

bool IsIssueValid(const IssueOptions& o, std::string* why) {
  if (!(o.days > 0 && o.days <= 36500) || !std::isfinite(o.not_before_days)) {
    if (why) *why = "certificate validity must be in (0, 36500] days";
    return false;
  }
  return true;
}

}  // namespace

bool IssueOptions::IsValid(std::string* why) const { return IsIssueValid(*this, why); }

bool InitOptions::IsValid(std::string* why) const {
  if (dir.empty()) {
    if (why) *why = "--out DIR is required";
    return false;
  }
  for (const auto& id : identities)
    if (!IsRole(id)) {
      if (why) *why = "unknown service/role '" + id + "' (roles: see docs/security.md)";
      return false;
    }
  if (!(ca_days > 0 && ca_days <= 36500)) {
    if (why) *why = "CA validity must be in (0, 36500] days";
    return false;
  }
  return issue.IsValid(why);
}

IdentityFiles FilesOf(const std::string& dir_in, const std::string& identity) {
  const fs::path dir = fs::absolute(dir_in);
  const fs::path id = dir / "identities" / identity;
  return {(dir / "identity_ca.pem").string(),   (dir / "permissions_ca.pem").string(),
          (dir / "governance.p7s").string(),    (id / "cert.pem").string(),
          (id / "key.pem").string(),            (id / "permissions.p7s").string(),
          (id / "permissions.xml").string()};
}

InitReport Init(const InitOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw SecurityError(why);
  InitReport r;
  r.dir = fs::absolute(o.dir).string();
  const Pki pki = OpenPki(r.dir, o.ca_days, &r);
  std::vector<std::string> names = o.identities;
  if (names.empty())
    for (const auto& role : Roles()) names.push_back(role.name);
  for (const auto& n : names)
    r.identities.push_back(EnsureIdentity(r.dir, n, n, Subject(n), pki.identity, pki.permissions, o.issue, false, &r));
  return r;
}

InitReport AddIdentity(const std::string& dir, const std::string& name, const std::string& role,
                       const IssueOptions& issue, bool renew) {
  std::string why;
  if (!issue.IsValid(&why)) throw SecurityError(why);
  if (!ValidName(name)) throw SecurityError("identity name '" + name + "' must be [A-Za-z0-9._-], at most 64");
  if (!IsRole(role)) throw SecurityError("unknown role '" + role + "' (roles: see docs/security.md)");
  if (!renew && fs::exists(FilesOf(dir, name).certificate))
    throw SecurityError("identity '" + name + "' exists in " + dir + " (use --renew to issue it again)");
  const Pki pki = LoadPki(dir);
  InitReport r;
  r.dir = fs::absolute(dir).string();
  r.identities.push_back(EnsureIdentity(r.dir, name, role, Subject(name), pki.identity, pki.permissions, issue, renew, &r));
  return r;
}

InitReport AddHost(const std::string& dir, const std::string& host, const std::vector<std::string>& roles,
                   const IssueOptions& issue) {
  std::string why;
  if (!issue.IsValid(&why)) throw SecurityError(why);
  if (!ValidName(host)) throw SecurityError("host name '" + host + "' must be [A-Za-z0-9._-], at most 64");
  if (roles.empty()) throw SecurityError("add-host needs the roles (services) that run on " + host);
  for (const auto& role : roles)
    if (!IsRole(role)) throw SecurityError("unknown role '" + role + "' (roles: see docs/security.md)");
  const Pki pki = LoadPki(dir);
  InitReport r;
  const fs::path bundle = fs::absolute(dir) / "hosts" / host;
  r.dir = bundle.string();
  fs::create_directories(bundle);
  ::chmod(bundle.c_str(), 0700);
  for (const char* f : {"identity_ca.pem", "permissions_ca.pem", "governance.xml", "governance.p7s"}) {
    fs::copy_file(fs::absolute(dir) / f, bundle / f, fs::copy_options::overwrite_existing);
    r.created.push_back((bundle / f).string());
  }
  for (const auto& role : roles)
    r.identities.push_back(EnsureIdentity(r.dir, role, role, Subject(role + "." + host), pki.identity,
                                          pki.permissions, issue, false, &r));
  return r;
}

std::string EnsureDemoSecurity(const std::string& out_dir) {
  const char* env = std::getenv("SEMVS_SECURITY");
  std::string dir = env && *env ? env : "";
  if (dir.empty()) {
    InitOptions o;
    o.dir = (fs::path(out_dir) / "security").string();
    dir = Init(o).dir;
  }
  ::setenv("SEMVS_SECURITY", dir.c_str(), 1);
  return dir;
}

}  // namespace semvs::security
