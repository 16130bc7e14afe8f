// Fuzz target: every service's YAML option table, as each service reads its
// config (Parse, or Read then IsValid after the command-line overrides). The
// first byte picks the table, the rest is the YAML text. A clear refusal
// (InputError, a YAML parse error) is the expected answer to bad input;
// options that come back must pass their own IsValid, and their help and
// Markdown (which show every value) must render. Any other exception, crash
// or sanitizer report is a bug.
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "autofocus_options.h"
#include "calibration_options.h"
#include "dfd_options.h"
#include "imaging_options.h"
#include "semvs/bridges/camera/options.h"
#include "semvs/bridges/gcs_hexapod.h"
#include "semvs/common/check.h"
#include "semvs/console/options.h"
#include "semvs/imaging/recording.h"
#include "semvs/stage/types.h"
#include "servo_options.h"
#include "stage_options.h"
#include "supervisor_options.h"
#include "tracker_options.h"

namespace {
using namespace semvs;

void Require(bool ok) {
  if (!ok) std::abort();
}

// `o` came back from the table: it is valid and renders.
template <typename T>
void Accepted(const OptionTable<T>& table, const T& o) {
  std::string why;
  Require(table.Validate(o, &why));
  (void)table.Markdown(o);
  (void)table.Help(o);
}

// The service parses (Parse validates).
template <typename T>
std::function<void(const YAML::Node&)> Parsed(const OptionTable<T>& (*table)()) {
  return [table](const YAML::Node& n) { Accepted(table(), table().Parse(n)); };
}

// The service reads, then validates after its overrides: a refusal is a
// false IsValid with a reason.
template <typename T>
void ReadThenValidate(const OptionTable<T>& table, const T& o) {
  std::string why;
  if (o.IsValid(&why)) Accepted(table, o);
  else Require(!why.empty());
}

// The YAML of a table's defaults (dotted keys nested): a seed input.
template <typename T>
std::string DefaultsYaml(const OptionTable<T>& table, const T& defaults = T{}) {
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& row : table.Rows(defaults)) {
    std::vector<std::string> parts;
    for (size_t from = 0;;) {
      const size_t dot = row.key.find('.', from);
      parts.push_back(row.key.substr(from, dot - from));
      if (dot == std::string::npos) break;
      from = dot + 1;
    }
    std::vector<YAML::Node> chain{root};
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      if (!chain.back()[parts[i]].IsMap()) chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      chain.push_back(chain.back()[parts[i]]);
    }
    YAML::Node value;
    try {
      value = YAML::Load(row.value);
    } catch (const YAML::Exception&) {
      value = row.value;
    }
    chain.back()[parts.back()] = value;
  }
  return YAML::Dump(root) + "\n";
}

struct Entry {
  const char* name;
  std::function<void(const YAML::Node&)> read;
  std::function<std::string()> seed;
};

const std::vector<Entry>& Tables() {
  static const std::vector<Entry> t = {
      {"autofocus", Parsed(&autofocus::ServiceOptionTable),
       [] { return DefaultsYaml(autofocus::ServiceOptionTable()); }},
      {"calibration",
       [](const YAML::Node& n) {
         ReadThenValidate(calibration::ServiceOptionTable(), calibration::ServiceOptionTable().Read(n));
       },
       [] { return DefaultsYaml(calibration::ServiceOptionTable()); }},
      {"dfd", Parsed(&dfd::ServiceOptionTable), [] { return DefaultsYaml(dfd::ServiceOptionTable()); }},
      {"imaging",
       [](const YAML::Node& n) {
         const imaging::ServiceOptions o = imaging::ServiceOptionTable().Read(n);
         std::string why;
         if (imaging::ServiceOptionTable().Validate(o, &why)) Accepted(imaging::ServiceOptionTable(), o);
         else Require(!why.empty());
       },
       [] { return DefaultsYaml(imaging::ServiceOptionTable()); }},
      {"servo", Parsed(&servo::ServiceOptionTable), [] { return DefaultsYaml(servo::ServiceOptionTable()); }},
      {"tracker", Parsed(&tracker::ServiceOptionTable), [] { return DefaultsYaml(tracker::ServiceOptionTable()); }},
      {"supervisor",
       [](const YAML::Node& n) {
         const supervisor::Options o = supervisor::ReadOptions(n);
         std::string why;
         Require(o.IsValid(&why));
         Accepted(supervisor::OptionsTable(), o);
       },
       [] { return DefaultsYaml(supervisor::OptionsTable()); }},
      {"stage",
       [](const YAML::Node& n) {
         const auto table = stage::AdapterOptionTable("sim", "sim", "semvs-stage");
         Accepted(table, table.Parse(n));
       },
       [] { return DefaultsYaml(stage::AdapterOptionTable("sim", "sim", "semvs-stage"), {.backend = "sim"}); }},
      {"console",
       [](const YAML::Node& n) { ReadThenValidate(console::ConsoleOptionTable(), console::ReadConsoleOptions(n)); },
       [] { return DefaultsYaml(console::ConsoleOptionTable()); }},
      {"bridge_camera",
       [](const YAML::Node& n) {
         ReadThenValidate(bridges::camera::BridgeOptionTable(), bridges::camera::ReadBridgeOptions(n));
       },
       [] { return DefaultsYaml(bridges::camera::BridgeOptionTable()); }},
      {"bridge_hexapod",
       [](const YAML::Node& n) {
         const bridges::GcsHexapodOptions o = bridges::ReadGcsHexapodOptions(n);
         std::string why;
         Require(o.IsValid(&why));
       },
       [] { return DefaultsYaml(bridges::GcsHexapodOptionTable()); }},
      {"imaging_files",
       [](const YAML::Node& n) {
         ReadThenValidate(imaging::RecordingOptionTable(), imaging::ReadRecordingOptions(n));
       },
       [] { return DefaultsYaml(imaging::RecordingOptionTable()); }},
  };
  return t;
}

}  // namespace

// `SEMVS_FUZZ_WRITE_SEEDS=DIR`: writes each table's defaults as a seed and exits.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("SEMVS_FUZZ_WRITE_SEEDS");
  if (!dir) return 0;
  const auto& tables = Tables();
  for (size_t i = 0; i < tables.size(); ++i) {
    std::ofstream out(std::string(dir) + "/" + tables[i].name + ".yaml", std::ios::binary);
    out.put(char(i));
    out << tables[i].seed();
  }
  std::exit(0);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 16) return -1;
  const auto& tables = Tables();
  const auto& read = tables[data[0] % tables.size()].read;
  YAML::Node node;
  try {
    node = YAML::Load(std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  } catch (const YAML::Exception&) {
    return 0;  // not YAML: the loader refuses it
  }
  try {
    read(node);
  } catch (const InputError&) {
  }
  return 0;
}
