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

const std::vector<std::function<void(const YAML::Node&)>>& Tables() {
  static const std::vector<std::function<void(const YAML::Node&)>> t = {
      Parsed(&autofocus::ServiceOptionTable),
      [](const YAML::Node& n) {
        ReadThenValidate(calibration::ServiceOptionTable(), calibration::ServiceOptionTable().Read(n));
      },
      Parsed(&dfd::ServiceOptionTable),
      [](const YAML::Node& n) {
        const imaging::ServiceOptions o = imaging::ServiceOptionTable().Read(n);
        std::string why;
        if (imaging::ServiceOptionTable().Validate(o, &why)) Accepted(imaging::ServiceOptionTable(), o);
      },
      Parsed(&servo::ServiceOptionTable),
      Parsed(&tracker::ServiceOptionTable),
      [](const YAML::Node& n) {
        const supervisor::Options o = supervisor::ReadOptions(n);
        std::string why;
        Require(o.IsValid(&why));
        Accepted(supervisor::OptionsTable(), o);
      },
      [](const YAML::Node& n) {
        const auto table = stage::AdapterOptionTable("sim", "sim", "semvs-stage");
        Accepted(table, table.Parse(n));
      },
      [](const YAML::Node& n) { ReadThenValidate(console::ConsoleOptionTable(), console::ReadConsoleOptions(n)); },
      [](const YAML::Node& n) {
        ReadThenValidate(bridges::camera::BridgeOptionTable(), bridges::camera::ReadBridgeOptions(n));
      },
      [](const YAML::Node& n) {
        const bridges::GcsHexapodOptions o = bridges::ReadGcsHexapodOptions(n);
        std::string why;
        Require(o.IsValid(&why));
      },
      [](const YAML::Node& n) {
        ReadThenValidate(imaging::RecordingOptionTable(), imaging::ReadRecordingOptions(n));
      },
  };
  return t;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 16) return -1;
  const auto& tables = Tables();
  const auto& read = tables[data[0] % tables.size()];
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
