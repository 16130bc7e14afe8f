#include "depth_map_input.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace semvs::servo {

std::string DesiredDepth::Describe() const {
  std::ostringstream oss;
  oss << "rt/semvs/dfd/depth_map (frame " << frame_seq << ", coverage " << coverage << ")";
  return oss.str();
}

Result<DesiredDepth> DesiredDepthFromMsg(const msg::DepthMap& m) {
  const size_t n = static_cast<size_t>(m.width()) * m.height();
  if (n == 0 || m.height_um().size() != n || m.mask().size() != n)
    return InvalidInput("depth map: " + std::to_string(m.width()) + "x" + std::to_string(m.height()) + " with " +
                        std::to_string(m.height_um().size()) + " heights and " + std::to_string(m.mask().size()) +
                        " mask values");
  if (!(m.working_distance_mm() > 0) || !std::isfinite(m.best_focus_z_um()))
    return InvalidInput("depth map: working_distance_mm must be > 0 and best_focus_z_um finite");
  DesiredDepth d;
  d.frame_seq = m.frame_seq();
  d.coverage = m.coverage();
  d.depth_um = cv::Mat(static_cast<int>(m.height()), static_cast<int>(m.width()), CV_32F);
  d.mask = cv::Mat(d.depth_um.size(), CV_8U, cv::Scalar(0));
  const double base_um = m.working_distance_mm() * 1000.0 + m.best_focus_z_um();
  std::vector<float> measured;
  for (size_t i = 0; i < n; ++i) {
    const float z = static_cast<float>(base_um - m.height_um()[i]);
    const bool on = m.mask()[i] != 0;
    if (on && !(std::isfinite(z) && z > 0)) return InvalidInput("depth map: a measured pixel has no valid depth");
    d.depth_um.at<float>(static_cast<int>(i / m.width()), static_cast<int>(i % m.width())) = on ? z : 0.f;
    if (on) {
      d.mask.at<uint8_t>(static_cast<int>(i / m.width()), static_cast<int>(i % m.width())) = 255;
      measured.push_back(z);
    }
  }
  if (measured.empty()) return InvalidInput("depth map: no pixel is measured");
  auto mid = measured.begin() + measured.size() / 2;
  std::nth_element(measured.begin(), mid, measured.end());
  d.depth_um.setTo(cv::Scalar(*mid), d.mask == 0);
  return d;
}

}  // namespace semvs::servo
