#pragma once
// Options from YAML with defaults and validation. Every Options struct of a
// core has defaults and `bool IsValid(std::string* why) const` (Ceres style);
// these helpers read fields when present and leave defaults otherwise, and
// reject unknown keys so a typo in a config file is an error, not a no-op.
#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <string>
#include <vector>

#include "semvs/common/check.h"

namespace semvs {

// Reads `node[key]` into `*out` if present; throws InputError with the key
// path when the value has the wrong type.
template <typename T>
void ReadOpt(const YAML::Node& node, const char* key, T* out) {
  if (!node || !node[key]) return;
  try {
    *out = node[key].as<T>();
  } catch (const YAML::Exception& e) {
    SEMVS_THROW_UNLESS(false, "option '" << key << "': " << e.what());
  }
}

// Throws InputError naming the first key of `node` not in `known`, a key
// given twice, or a `node` that is a list or a single value instead of a
// mapping (an absent or empty node is fine: all defaults).
void RejectUnknownKeys(const YAML::Node& node, std::initializer_list<const char*> known,
                       const std::string& where);
void RejectUnknownKeys(const YAML::Node& node, const std::vector<std::string>& known, const std::string& where);

// Throws InputError unless 0 < seconds ≤ max_s and finite (a duration that
// would overflow a millisecond cast, e.g. 1e300, is refused here, not later).
void CheckDuration(const std::string& name, double seconds, double max_s = 7 * 24 * 3600.0);

// Makes `path` if needed and checks a file can be written there (configure
// time, so an unwritable or absurd directory fails before the first run).
void CheckWritableDir(const std::string& name, const std::string& path);

YAML::Node LoadYamlFile(const std::string& path);

// Root of the source tree (QoS XML, scenarios, deployment files), from
// $SEMVS_ROOT or the configure-time source directory.
std::string SourceRoot();

}  // namespace semvs
