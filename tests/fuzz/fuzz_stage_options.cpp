// Fuzz target: the stage's YAML option table (ReadStageOptions + IsValid) on
// arbitrary text. A clear refusal (InputError, a YAML parse error) is the
// expected answer to bad input; any other exception, crash or sanitizer
// report is a bug.
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "semvs/common/check.h"
#include "semvs/common/yaml_options.h"
#include "semvs/stage/types.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return -1;
  const std::string text(reinterpret_cast<const char*>(data), size);
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception&) {
    return 0;  // not YAML: the loader refuses it
  }
  try {
    semvs::RejectUnknownKeys(node, {"sim"}, "fuzz");  // the service's top level
    const semvs::stage::StageOptions o = semvs::stage::ReadStageOptions(node["sim"]);
    std::string why;
    (void)o.IsValid(&why);
  } catch (const semvs::InputError&) {
  }
  return 0;
}
