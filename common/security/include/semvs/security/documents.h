#pragma once
// The DDS-Security XML documents (OMG DDS-Security 1.1, §9.4.1.2–3) as Fast
// DDS 2.9's builtin Access-Permissions plugin parses them. Both are signed by
// the permissions CA (S/MIME) before use; see pki.h.
//
// Governance (one per rig): unauthenticated participants refused, join access
// control on, discovery and liveliness encrypted, and on every topic read and
// write access control with the payload encrypted (AES-GCM).
#include <string>
#include <vector>

#include "semvs/security/roles.h"

namespace semvs::security {

// Validity of a grant, UTC, "YYYY-MM-DDTHH:MM:SS" (the certificate's dates).
struct Validity {
  std::string not_before;
  std::string not_after;
};

std::string GovernanceXml();
// One grant: `subject` (the certificate's subject, e.g. "CN=semvs-stage") may
// publish and subscribe exactly `grants` on every domain; everything else denied.
std::string PermissionsXml(const std::string& grant_name, const std::string& subject, const Grants& grants,
                           const Validity& validity);
// The topics a permissions document (as PermissionsXml writes it) allows to
// publish (`publish` true) or subscribe.
std::vector<std::string> PermittedTopics(const std::string& permissions_xml, bool publish);

}  // namespace semvs::security
