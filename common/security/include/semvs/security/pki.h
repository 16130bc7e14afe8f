#pragma once
// The rig's PKI for DDS-Security, with OpenSSL (ECDSA P-256, SHA-256):
// an identity CA (signs every participant's certificate), a permissions CA
// (signs, S/MIME, the governance and every permissions document), and one
// identity per service / operator tool / bridge.
//
// A security directory DIR holds
//   identity_ca.pem  identity_ca.key     (key 0600; absent from host bundles)
//   permissions_ca.pem  permissions_ca.key
//   governance.xml  governance.p7s
//   identities/<name>/{cert.pem, key.pem (0600), permissions.xml, permissions.p7s, role}
//   hosts/<host>/   a bundle for another host: the same layout without CA keys
// The subject of identity <name> is "CN=semvs-<name>".
//
// Everything here throws SecurityError with a message that names the file.
#include <stdexcept>
#include <string>
#include <vector>

namespace semvs::security {

class SecurityError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct IssueOptions {
  double days = 365;             // validity of an identity certificate
  double not_before_days = 0;    // start of validity relative to now (negative: in the past)
  bool IsValid(std::string* why) const;
};

struct InitOptions {
  std::string dir;
  std::vector<std::string> identities;  // empty: one per role (security::Roles())
  double ca_days = 3650;
  IssueOptions issue;
  bool IsValid(std::string* why) const;
};

struct IdentityInfo {
  std::string name;
  std::string role;
  std::string subject;
  std::string not_after;  // UTC, YYYY-MM-DDTHH:MM:SS
  double days_left = 0;
};

struct InitReport {
  std::string dir;
  std::vector<std::string> created;  // files written (new or re-signed)
  std::vector<std::string> kept;     // files already valid, left as they were
  std::vector<IdentityInfo> identities;
};

// Creates what is missing, re-signs documents whose content changed, keeps the
// rest (idempotent). Refuses to overwrite an existing invalid certificate.
InitReport Init(const InitOptions& options);
// One more identity `name` with `role` (name may differ from the role, e.g. a
// second operator "alice" with role cli). Refuses an existing name unless `renew`.
InitReport AddIdentity(const std::string& dir, const std::string& name, const std::string& role,
                       const IssueOptions& issue, bool renew = false);
// A bundle for host `host` at DIR/hosts/<host>: CA certificates, governance,
// and one identity per role in `roles` (subject "CN=semvs-<role>.<host>"), no
// CA keys. Copy that folder to the host and run with --security it.
InitReport AddHost(const std::string& dir, const std::string& host, const std::vector<std::string>& roles,
                   const IssueOptions& issue);

// The files one participant uses (absolute paths).
struct IdentityFiles {
  std::string identity_ca, permissions_ca, governance;
  std::string certificate, private_key, permissions, permissions_xml;
};
IdentityFiles FilesOf(const std::string& dir, const std::string& identity);

// Everything a participant of `identity` needs, checked before the middleware
// sees it: files present, key matches certificate, certificate issued by the
// identity CA and within its validity, governance and permissions signed by
// the permissions CA and the permissions' subject that of the certificate.
IdentityFiles VerifyIdentity(const std::string& dir, const std::string& identity);

struct CheckEntry {
  std::string what;  // "identity CA", "governance", "identity stage", ...
  std::string file;
  bool ok = false;
  std::string message;
  std::string not_after;  // certificates only
  double days_left = 0;
};
struct CheckReport {
  bool ok = true;
  std::vector<CheckEntry> entries;
};
CheckReport Check(const std::string& dir);

// For `semvs demo --secure`: $SEMVS_SECURITY when set (checked), else
// <out_dir>/security, initialised for every role (idempotent). Sets
// $SEMVS_SECURITY so every participant and service started next is secured.
std::string EnsureDemoSecurity(const std::string& out_dir);

}  // namespace semvs::security
