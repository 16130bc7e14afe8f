// Fuzz target: the calibration-file readers (CalibrationResultFromJson, and
// HandEyeFromJson on the file and on its `hand_eye` member as the service
// reads its result store) on arbitrary bytes. A malformed or inconsistent
// file must come back as an error status, never an exception, a crash or a
// sanitizer report.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>

#include "semvs/calibration/hand_eye_json.h"
#include "semvs/calibration/json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return -1;
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  (void)semvs::calibration::CalibrationResultFromJson(j);
  (void)semvs::calibration::HandEyeFromJson(j);
  if (j.is_object() && j.contains("hand_eye")) (void)semvs::calibration::HandEyeFromJson(j["hand_eye"]);
  return 0;
}
