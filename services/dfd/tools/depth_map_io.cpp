#include "depth_map_io.h"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

namespace semvs::dfd::tools {

std::string ConfidencePathFor(const std::string& height_path) {
  const std::filesystem::path p(height_path);
  return (p.parent_path() / (p.stem().string() + "_confidence" + p.extension().string())).string();
}

Status SaveDepthMapTiff(const DepthMap& map, const std::string& height_path) {
  const std::string ext = std::filesystem::path(height_path).extension().string();
  if (ext != ".tif" && ext != ".tiff") return InvalidInput("depth map file '" + height_path + "' must end in .tif or .tiff");
  if (map.height_um.type() != CV_32F || map.confidence.type() != CV_32F)
    return InvalidInput("depth map is not 32-bit float");
  try {
    if (!cv::imwrite(height_path, map.height_um)) return Failed("cannot write '" + height_path + "'");
    const std::string conf = ConfidencePathFor(height_path);
    if (!cv::imwrite(conf, map.confidence)) return Failed("cannot write '" + conf + "'");
  } catch (const cv::Exception& e) {
    return Failed("writing '" + height_path + "': " + e.what());
  }
  return Status::Ok();
}

}  // namespace semvs::dfd::tools
