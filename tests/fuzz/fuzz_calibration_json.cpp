// Fuzz target: the calibration-file reader (CalibrationResultFromJson) on
// arbitrary bytes. A malformed or inconsistent file must come back as an
// error status, never an exception, a crash or a sanitizer report.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>

#include "semvs/calibration/json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return -1;
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  (void)semvs::calibration::CalibrationResultFromJson(j);
  return 0;
}
