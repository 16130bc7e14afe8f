#pragma once
// semvs-imaging's options (docs/imaging.md, generated from the table).
#include <cstdint>
#include <string>

#include "semvs/common/option_table.h"
#include "semvs/imaging/recording.h"

namespace semvs::imaging {

struct ServiceOptions {
  std::string backend = "sim";
  std::string scenario = "thesis-sem-1000x";
  std::string initial_pose = "goal";  // sample pose until a stage state arrives: goal | start
  bool follow_stage = true;
  uint32_t device_id = 0;
  bool streaming = false;          // start in stream mode
  std::string pacing = "fast";     // fast | realtime
  double stream_max_hz = 20;       // fast pacing: cap of the stream rate
  bool publish_image_raw = false;  // mirror frames on rt/semvs/imaging/image_raw
  uint32_t max_grab_count = 1000;
  uint64_t seed = 0;               // 0: the scenario's seed
  RecordingOptions files;          // backend files: the recording (files: {dir: ...})
};

const OptionTable<ServiceOptions>& ServiceOptionTable();

}  // namespace semvs::imaging
