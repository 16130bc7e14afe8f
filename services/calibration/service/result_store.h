#pragma once
// The calibration's on-disk results (`store`, `hand_eye_store`): JSON files,
// replaced atomically so a crash never leaves half a file.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "semvs/common/status.h"

namespace semvs::calibration {

// Writes `j` to `path` through `path`.tmp and a rename; creates the folder.
Status StoreJson(const std::string& path, const nlohmann::json& j);
// The stored document, nullopt when there is no file; an error when it does not parse.
Result<std::optional<nlohmann::json>> LoadStoredJson(const std::string& path);

}  // namespace semvs::calibration
