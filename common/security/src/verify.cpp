// VerifyIdentity and Check: what a participant and `semvs security check`
// verify before the middleware sees the files, with messages naming them.
#include <algorithm>
#include <filesystem>

#include "openssl_util.h"
#include "semvs/security/pki.h"

namespace semvs::security {
namespace fs = std::filesystem;
using ossl::Ptr;

namespace {

void RequireFile(const std::string& path, const std::string& what, const std::string& identity) {
  if (!fs::exists(path))
    throw SecurityError(what + " " + path + " is missing (identity '" + identity +
                        "'; `semvs security init` or `add-identity` issues it)");
}

std::string Between(const std::string& s, const std::string& open, const std::string& close) {
  const size_t a = s.find(open);
  if (a == std::string::npos) return "";
  const size_t b = s.find(close, a + open.size());
  return b == std::string::npos ? "" : s.substr(a + open.size(), b - a - open.size());
}

// Signed document `path` must verify against the permissions CA; returns its content.
std::string VerifiedDocument(const std::string& path, const std::string& what, X509* pca, const std::string& pca_path) {
  std::string content, why;
  if (!ossl::VerifySmime(path, pca, &content, &why))
    throw SecurityError(what + " " + path + ": " + why + " against the permissions CA " + pca_path +
                        " (tampered, or signed by another CA)");
  return content;
}

CheckEntry CaEntry(const std::string& what, const std::string& path) {
  CheckEntry e{what, path, false, "", "", 0};
  try {
    auto cert = ossl::LoadCertificate(path);
    e.not_after = ossl::NotAfter(cert.get());
    e.days_left = ossl::DaysLeft(cert.get());
    e.ok = ossl::VerifyAgainst(cert.get(), cert.get()) == 0;
    e.message = e.ok ? "valid" : ossl::CertificateError(ossl::VerifyAgainst(cert.get(), cert.get()), path, cert.get(), path);
  } catch (const SecurityError& ex) {
    e.message = ex.what();
  }
  return e;
}

}  // namespace

IdentityFiles VerifyIdentity(const std::string& dir, const std::string& identity) {
  if (!fs::is_directory(dir)) throw SecurityError("security directory " + dir + " does not exist");
  const IdentityFiles f = FilesOf(dir, identity);
  RequireFile(f.identity_ca, "identity CA", identity);
  RequireFile(f.permissions_ca, "permissions CA", identity);
  RequireFile(f.governance, "governance", identity);
  RequireFile(f.certificate, "certificate", identity);
  RequireFile(f.private_key, "private key", identity);
  RequireFile(f.permissions, "permissions", identity);
  auto ica = ossl::LoadCertificate(f.identity_ca);
  auto cert = ossl::LoadCertificate(f.certificate);
  auto key = ossl::LoadPrivateKey(f.private_key);
  if (X509_check_private_key(cert.get(), key.get()) != 1)
    throw SecurityError("private key " + f.private_key + " does not belong to certificate " + f.certificate);
  if (const int err = ossl::VerifyAgainst(cert.get(), ica.get()); err != 0)
    throw SecurityError(ossl::CertificateError(err, f.certificate, cert.get(), f.identity_ca));
  auto pca = ossl::LoadCertificate(f.permissions_ca);
  VerifiedDocument(f.governance, "governance", pca.get(), f.permissions_ca);
  const std::string perms = VerifiedDocument(f.permissions, "permissions", pca.get(), f.permissions_ca);
  const std::string subject = Between(perms, "<subject_name>", "</subject_name>");
  if (subject != ossl::SubjectOf(cert.get()))
    throw SecurityError("permissions " + f.permissions + " are for '" + subject + "' but certificate " +
                        f.certificate + " is '" + ossl::SubjectOf(cert.get()) + "'");
  return f;
}

CheckReport Check(const std::string& dir) {
  CheckReport r;
  if (!fs::is_directory(dir)) {
    r.ok = false;
    r.entries.push_back({"directory", dir, false, "does not exist", "", 0});
    return r;
  }
  const IdentityFiles f = FilesOf(dir, "-");
  r.entries.push_back(CaEntry("identity CA", f.identity_ca));
  r.entries.push_back(CaEntry("permissions CA", f.permissions_ca));
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& d : fs::directory_iterator(fs::path(dir) / "identities", ec))
    if (d.is_directory()) names.push_back(d.path().filename().string());
  std::sort(names.begin(), names.end());
  if (names.empty()) r.entries.push_back({"identities", (fs::path(dir) / "identities").string(), false, "none", "", 0});
  for (const auto& n : names) {
    const IdentityFiles fi = FilesOf(dir, n);
    CheckEntry e{"identity " + n, fi.certificate, false, "", "", 0};
    try {
      VerifyIdentity(dir, n);
      auto cert = ossl::LoadCertificate(fi.certificate);
      e.not_after = ossl::NotAfter(cert.get());
      e.days_left = ossl::DaysLeft(cert.get());
      e.ok = true;
      e.message = "valid (" + ossl::SubjectOf(cert.get()) + "; certificate, key, permissions and governance)";
    } catch (const SecurityError& ex) {
      e.message = ex.what();
    }
    r.entries.push_back(e);
  }
  for (const auto& e : r.entries) r.ok = r.ok && e.ok;
  return r;
}

}  // namespace semvs::security
