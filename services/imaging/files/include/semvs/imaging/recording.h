#pragma once
// Recorded data for `semvs-imaging --backend files`: a directory of real
// images (PNG, TIFF, PGM...; 8- or 16-bit grey, colour converted to grey)
// with an optional sidecar giving per frame the working distance, the
// magnification and the stage pose. Grabs are served in order, or by the
// recorded frame nearest the current stage pose or working distance, so dfd,
// autofocus (a focus stack), the tracker (a sequence) and calibration run on
// recordings. DDS-free.
//
// Sidecar (docs/imaging.md): `frames.csv` or `frames.yaml` in the directory,
// or any path given by `sidecar`.
//   CSV : a header row naming the columns; `file` required, then any of
//         wd_mm, magnification, x_um, y_um, z_um, rx_rad, ry_rad, rz_rad
//         (the six pose columns all or none); '#' starts a comment line.
//   YAML: {pixel_size_um: .., frames: [{file: a.png, wd_mm: .., magnification: ..,
//          pose: {x_um: .., y_um: .., z_um: .., rx_rad: .., ry_rad: .., rz_rad: ..}}]}
// Every error (unknown column, short row, a value that is not a number, a
// missing or unreadable image, mixed sizes or depths, an order that needs
// a column the sidecar lacks) refuses the recording with the file and line.
#include <yaml-cpp/yaml.h>

#include <optional>
#include <string>
#include <vector>

#include "semvs/common/frame.h"
#include "semvs/common/option_table.h"
#include "semvs/common/pose.h"
#include "semvs/common/status.h"

namespace semvs::imaging {

enum class RecordingOrder { kSequence, kNearestPose, kNearestWd };

struct RecordingOptions {
  std::string dir;                  // the recording (required)
  std::string sidecar;              // "": dir/frames.csv or dir/frames.yaml when present
  std::string order = "sequence";   // sequence | nearest_pose | nearest_wd
  bool loop = true;                 // sequence: start again after the last frame
  double pixel_size_um = 1.0;       // of the recording (the YAML sidecar may set it)
  double magnification = 1000;      // when the sidecar has none
  double working_distance_mm = 10;  // when the sidecar has none
  // nearest_pose: distance = |dt|_um + rotation_weight_um_per_rad * |dr|_rad
  double rotation_weight_um_per_rad = 1000;
  size_t max_frames = 5000;         // all are decoded at load (refused early)

  bool IsValid(std::string* why) const;
  RecordingOrder Order() const;
};

// Reads the `files:` block of the imaging config (unknown keys refused).
RecordingOptions ReadRecordingOptions(const YAML::Node& node);
// The `files:` block's declared options (docs/imaging.md carries its table).
const OptionTable<RecordingOptions>& RecordingOptionTable();

struct RecordedFrame {
  std::string file;                  // path of the image
  cv::Mat image;                     // CV_8UC1 or CV_16UC1
  std::optional<double> wd_mm;
  std::optional<double> magnification;
  std::optional<Pose6> pose;         // recorded stage pose
};

class Recording {
 public:
  // Lists and decodes the images and reads the sidecar; any error refuses
  // (InvalidInput naming the file and line).
  static Result<Recording> Load(const RecordingOptions& options);

  size_t size() const { return frames_.size(); }
  int width() const { return frames_.front().image.cols; }
  int height() const { return frames_.front().image.rows; }
  const RecordedFrame& at(size_t i) const { return frames_.at(i); }
  const RecordingOptions& options() const { return options_; }

  // Index of the frame to serve next: the next in order (sequence), or the
  // one nearest `pose` / `wd_mm`. kFailed when a sequence without loop is
  // exhausted.
  Result<size_t> Pick(const Pose6& pose, double wd_mm);
  // The frame as the imaging service publishes it (metadata from the
  // sidecar, the options' defaults otherwise).
  Frame ToFrame(size_t index) const;

 private:
  RecordingOptions options_;
  std::vector<RecordedFrame> frames_;
  size_t next_ = 0;
};

}  // namespace semvs::imaging
