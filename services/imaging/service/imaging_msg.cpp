#include "imaging_msg.h"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "semvs/dds/convert.h"

namespace semvs::imaging {

msg::ColumnState ToMsg(const sim::ColumnState& c, double pixel_size_um, bool streaming,
                       const std::string& backend, uint64_t seq) {
  msg::ColumnState m;
  m.header().stamp(dds::NowTime());
  m.header().frame_id("sem_camera");
  m.header().seq(seq);
  m.magnification(c.magnification);
  m.working_distance_mm(c.working_distance_mm);
  m.dwell_time_us(c.dwell_time_us);
  m.probe_current_pa(c.probe_current_pa);
  m.frame_averaging(static_cast<uint32_t>(c.frame_averaging));
  m.width(static_cast<uint32_t>(c.width));
  m.height(static_cast<uint32_t>(c.height));
  m.pixel_size_um(pixel_size_um);
  m.projection(c.projection == sim::Projection::kParallel ? msg::PROJECTION_PARALLEL : msg::PROJECTION_PERSPECTIVE);
  m.streaming(streaming);
  m.frame_time_s(c.FrameTimeS());
  m.backend(backend);
  return m;
}

Result<sim::ColumnSetting> SettingOf(msg::ColumnCommandKind kind) {
  switch (kind) {
    case msg::COLUMN_SET_WORKING_DISTANCE: return sim::ColumnSetting::kWorkingDistance;
    case msg::COLUMN_SET_MAGNIFICATION: return sim::ColumnSetting::kMagnification;
    case msg::COLUMN_SET_DWELL_TIME: return sim::ColumnSetting::kDwellTime;
    case msg::COLUMN_SET_AVERAGING: return sim::ColumnSetting::kAveraging;
    default: break;
  }
  return InvalidInput("column command kind " + std::to_string(static_cast<int>(kind)) + " has no column setting");
}

std::string StateToText(const msg::ColumnState& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "backend %s  M=%.1fx  WD=%.4f mm  dwell=%.3f us  I=%.1f pA  avg=%u  %ux%u  pixel=%.5f um  "
                "%s  frame=%.3f s  %s",
                s.backend().c_str(), s.magnification(), s.working_distance_mm(), s.dwell_time_us(),
                s.probe_current_pa(), s.frame_averaging(), s.width(), s.height(), s.pixel_size_um(),
                s.projection() == msg::PROJECTION_PARALLEL ? "parallel" : "perspective", s.frame_time_s(),
                s.streaming() ? "streaming" : "step mode");
  return buf;
}

std::string StateToJson(const msg::ColumnState& s) {
  nlohmann::json j = {{"backend", s.backend()},
                      {"magnification", s.magnification()},
                      {"working_distance_mm", s.working_distance_mm()},
                      {"dwell_time_us", s.dwell_time_us()},
                      {"probe_current_pa", s.probe_current_pa()},
                      {"frame_averaging", s.frame_averaging()},
                      {"width", s.width()},
                      {"height", s.height()},
                      {"pixel_size_um", s.pixel_size_um()},
                      {"projection", s.projection() == msg::PROJECTION_PARALLEL ? "parallel" : "perspective"},
                      {"streaming", s.streaming()},
                      {"frame_time_s", s.frame_time_s()},
                      {"seq", s.header().seq()}};
  return j.dump(2);
}

}  // namespace semvs::imaging
