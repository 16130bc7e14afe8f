#include "result_store.h"

#include <filesystem>
#include <fstream>

namespace semvs::calibration {

Status StoreJson(const std::string& path, const nlohmann::json& j) {
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(2) << "\n";
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Failed(ec.message());
  return Status::Ok();
}

Result<std::optional<nlohmann::json>> LoadStoredJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::optional<nlohmann::json>();
  try {
    return std::optional<nlohmann::json>(nlohmann::json::parse(in));
  } catch (const std::exception& e) {
    return Failed(std::string("unreadable: ") + e.what());
  }
}

}  // namespace semvs::calibration
