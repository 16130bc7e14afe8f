#include "semvs/common/yaml_options.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>

namespace semvs {

void RejectUnknownKeys(const YAML::Node& node, std::initializer_list<const char*> known,
                       const std::string& where) {
  RejectUnknownKeys(node, std::vector<std::string>(known.begin(), known.end()), where);
}

void RejectUnknownKeys(const YAML::Node& node, const std::vector<std::string>& known, const std::string& where) {
  if (!node || node.IsNull()) return;
  SEMVS_THROW_UNLESS(node.IsMap(), where << " must be a mapping of key: value, not a "
                                         << (node.IsSequence() ? "list" : "single value"));
  std::set<std::string> seen;
  for (const auto& kv : node) {
    SEMVS_THROW_UNLESS(kv.first.IsScalar(), "a key in " << where << " is not a plain name");
    const std::string key = kv.first.as<std::string>();
    bool found = false;
    for (const auto& k : known) found = found || key == k;
    SEMVS_THROW_UNLESS(found, "unknown option '" << key << "' in " << where);
    // yaml-cpp keeps both entries of a repeated key; which one wins would be
    // an accident of the reader, so a repeated key is an error.
    SEMVS_THROW_UNLESS(seen.insert(key).second, "option '" << key << "' given twice in " << where);
  }
}

void CheckDuration(const std::string& name, double seconds, double max_s) {
  SEMVS_THROW_UNLESS(std::isfinite(seconds) && seconds > 0 && seconds <= max_s,
                     name << " must be a duration in (0, " << max_s << "] s, not " << seconds);
}

void CheckWritableDir(const std::string& name, const std::string& path) {
  namespace fs = std::filesystem;
  SEMVS_THROW_UNLESS(!path.empty(), name << " is empty");
  SEMVS_THROW_UNLESS(path.size() < 4096, name << " is " << path.size() << " characters long (at most 4095)");
  std::error_code ec;
  fs::create_directories(path, ec);
  SEMVS_THROW_UNLESS(!ec && fs::is_directory(path), name << " '" << path << "' is not a directory that can be made: "
                                                         << (ec ? ec.message() : "exists and is not a directory"));
  const fs::path probe = fs::path(path) / (".semvs-write-probe-" + std::to_string(::getpid()));
  std::FILE* f = std::fopen(probe.c_str(), "w");
  SEMVS_THROW_UNLESS(f != nullptr, name << " '" << path << "' is not writable");
  std::fclose(f);
  fs::remove(probe, ec);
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
