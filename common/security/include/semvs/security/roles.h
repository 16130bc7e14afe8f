#pragma once
// The access table of the rig: for every topic, which roles may write it and
// which may read it. It is the ONE source of the DDS-Security permissions
// documents (`semvs security init`) and of the table in docs/security.md
// (`semvs security table`; a test keeps the two equal).
//
// A role is what an identity is allowed to do; an identity (a certificate +
// its permissions document) has exactly one role. Services run as the role of
// their name (semvs-stage as `stage`), operator tools as `cli` or `console`,
// hardware bridges as `bridge-camera` / `bridge-hexapod`.
//
// Request/reply pairs (common/dds/request_reply.h) are one row: servers read
// `<base>_request` and write `<base>_reply`; clients write the request and
// read the reply.
#include <string>
#include <vector>

namespace semvs::security {

enum class RoleKind { kService, kOperator, kBridge, kTool };

struct Role {
  std::string name;     // also the default identity name and the CN suffix
  RoleKind kind;
  std::string summary;  // one line for docs/security.md
};

enum class TopicKind { kPubSub, kRequestReply };

struct TopicAccess {
  std::string topic;                 // DDS topic name; base name of a request/reply pair
  TopicKind kind;
  std::vector<std::string> writers;  // publishers; for a pair: the servers
  std::vector<std::string> readers;  // subscribers; for a pair: the clients
  std::string note;                  // why, for the docs table (may be empty)
};

// What one role may publish and subscribe: full DDS topic names, sorted.
struct Grants {
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};

const std::vector<Role>& Roles();
const std::vector<TopicAccess>& AccessTable();
bool IsRole(const std::string& name);
// Throws InputError for an unknown role.
Grants GrantsOf(const std::string& role);
// Every DDS topic name the table covers (pairs expanded), sorted.
std::vector<std::string> CoveredTopics();

// The docs/security.md tables (roles, then topics), Markdown, newline-terminated.
std::string RolesMarkdown();
std::string AccessTableMarkdown();

}  // namespace semvs::security
