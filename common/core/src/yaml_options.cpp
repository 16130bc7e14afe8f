#include "semvs/common/yaml_options.h"

#include <cstdlib>
#include <filesystem>

namespace semvs {

void RejectUnknownKeys(const YAML::Node& node, std::initializer_list<const char*> known,
                       const std::string& where) {
  if (!node || !node.IsMap()) return;
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    bool found = false;
    for (const char* k : known) found = found || key == k;
    SEMVS_THROW_UNLESS(found, "unknown option '" << key << "' in " << where);
  }
}

YAML::Node LoadYamlFile(const std::string& path) {
  SEMVS_THROW_UNLESS(std::filesystem::exists(path), "file not found: " << path);
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    SEMVS_THROW_UNLESS(false, "cannot parse " << path << ": " << e.what());
  }
  return {};
}

std::string SourceRoot() {
  if (const char* env = std::getenv("SEMVS_ROOT"); env && *env) return env;
  return SEMVS_SOURCE_ROOT;
}

}  // namespace semvs
